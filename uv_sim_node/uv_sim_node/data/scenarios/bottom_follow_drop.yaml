# A type 3 descent: a flat at 20 m ends in a sheer 8 m drop and a -60 deg face down to 40 m
# (terrain drop). Past the edge the rearward sonar B reads least: the horizontal thrusters hold
# the distance to the face behind (BB') and the vertical ones the speed down it. Set: 3 m,
# 0.3 m/s. Criteria as bottom_follow_slope, and the run must pass through type 3.
name: bottom_follow_drop
description: RCV-150 down a sheer drop and a -60 deg face (type 3), 3 m at 0.3 m/s.
vehicle: rcv150
terrain: drop
duration: 160.0           # s: x 65 -> ~99 m, down to the 40 m flat
dt: 0.01
seed: 1
initial: {position: [65.0, 0.0, 16.435], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
control:
  mode: bottom_follow
  sample_time: 0.1
  distance: 3.0
  speed: 0.3
  yaw_deg: 0.0
