# Fig. 6.3 of the report: a type 1 climb. The RCV-150 crosses a flat at 30 m toward a 75 then
# 65 deg wall rising 20 m (terrain wall), climbs it with the horizontal thrusters holding the
# distance to the wall (AA') and the vertical ones holding the speed up the wall, and goes over
# the crest onto the top at 10 m. Set: 3 m, 0.3 m/s. Criteria as bottom_follow_slope, and the
# run must pass through type 1.
name: bottom_follow_wall
description: RCV-150 climbs a 75/65 deg wall (type 1, Fig. 6.3), 3 m at 0.3 m/s.
vehicle: rcv150
terrain: wall
duration: 150.0           # s: x 65 -> ~95 m, over the top
dt: 0.01
seed: 1
initial: {position: [65.0, 0.0, 26.435], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
control:
  mode: bottom_follow
  sample_time: 0.1
  distance: 3.0
  speed: 0.3
  yaw_deg: 0.0
