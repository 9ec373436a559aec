# Fig. 4.6 of the report: the orientation controller on MDL6 takes the body from level to
# theta = 30, phi = 18, psi = 10 deg. Criteria (tests/uv_control_nodes/core/test_closed_loop.py):
# every axis settles within 2 % of its step, with overshoot and 2 % settling time within 15 % of
# step_response.predicted_step for the designed poles.
name: orientation_step
description: MDL6 attitude step to phi 18, theta 30, psi 10 deg from level (report Fig. 4.6).
vehicle: mdl6
duration: 20.0            # s
dt: 0.01                  # s, physics step
seed: 1
initial: {position: [0.0, 0.0, 10.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.0, 0.0, 0.0]}
control:
  mode: orientation
  sample_time: 0.05       # s (>= 30 ms, the report's rule)
  poles: {wn: 0.7, zeta: 0.6, p3: 1.0}   # rad/s, -, 1/s; observer 5x faster
  redesign: true
  setpoints:              # [t s, phi deg, theta deg, psi deg], held to the next row
    - [0.0, 18.0, 30.0, 10.0]
