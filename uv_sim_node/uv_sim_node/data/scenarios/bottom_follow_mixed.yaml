# All three terrain types in one run, against a current: the terrain mixed (ramps of +15, -20,
# +25, -10 deg, a 75 deg climb of 20 m to a plateau, a sheer 6 m then -70 deg drop of 20 m) in a
# 0.15 m/s head current (flowing south while the vehicle heads north). The along-track observer
# estimates the current from the ship's fix (0.3 m at 1 Hz, the graph's default) and the thrust
# model. Set: 3 m, 0.4 m/s. Criteria as bottom_follow_slope, and the run must pass through
# types 1, 2 and 3.
name: bottom_follow_mixed
description: RCV-150 over ramps, a 75 deg climb and a -70 deg drop in a 0.15 m/s head current.
vehicle: rcv150
terrain: mixed
duration: 700.0           # s: x 10 -> ~245 m
dt: 0.01
seed: 1
initial: {position: [10.0, 0.0, 26.435], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [-0.15, 0.0, 0.0]}   # m/s NED: against the motion
control:
  mode: bottom_follow
  sample_time: 0.1
  distance: 3.0
  speed: 0.4
  yaw_deg: 0.0
