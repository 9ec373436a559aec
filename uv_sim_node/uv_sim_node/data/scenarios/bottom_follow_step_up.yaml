# Fig. 6.4 of the report: the transition from type 2 to type 1. A 20 deg ramp (type 2, the
# vertical thrusters hold CC'/DD') runs into a 10 m vertical step (type 1, the horizontal
# thrusters hold AA'); the transition must not touch the bottom. Set: 3 m, 0.4 m/s. Criteria
# as bottom_follow_slope, and the run must pass from type 2 into type 1.
name: bottom_follow_step_up
description: RCV-150 over a 20 deg ramp into a 10 m vertical step (type 2 to 1, Fig. 6.4).
vehicle: rcv150
terrain: step_up
duration: 240.0           # s: x 30 -> ~112 m, over the step
dt: 0.01
seed: 1
initial: {position: [30.0, 0.0, 31.435], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
control:
  mode: bottom_follow
  sample_time: 0.1
  distance: 3.0
  speed: 0.4
  yaw_deg: 0.0
