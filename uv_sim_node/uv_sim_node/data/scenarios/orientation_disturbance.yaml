# Fig. 4.7 of the report: MDL6 holds a level attitude while a manipulator's reaction torque
# (a 2 s pulse of 10 N m about each axis, body frame) pushes it; the attitude returns within
# 2 % of the set point (here: within 2 % of the peak error, the set point being zero) and the
# peak error is reported by the test.
name: orientation_disturbance
description: MDL6 holding level attitude against a manipulator-reaction torque pulse (Fig. 4.7).
vehicle: mdl6
duration: 25.0
dt: 0.01
seed: 1
initial: {position: [0.0, 0.0, 10.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.0, 0.0, 0.0]}
inputs:
  disturbance:            # rows [t, X, Y, Z, K, M, N], body FRD, N and N m
    - [2.0, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0]
    - [4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
control:
  mode: orientation
  sample_time: 0.05
  poles: {wn: 0.7, zeta: 0.6, p3: 1.0}
  redesign: true
  setpoints:
    - [0.0, 0.0, 0.0, 0.0]
