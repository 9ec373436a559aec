# Does online redesign keep the overshoot and the settling time where the poles placed them
# when the model is wrong? (report ch. 2, objective 4; ch. 4.7-4.8.) The orientation step of
# Fig. 4.6 on MDL6 (phi 18, theta 30, psi 10 deg from level) with the true inertia, rotational
# damping and moment-actuator lag each anywhere within +-30 % of the vehicle file, while the
# controller designs on the file (controller_model: nominal): with and without online
# redesign at every draw. Results: docs/ensemble.md.
name: redesign_mdl6
description: MDL6 attitude step (Fig. 4.6), inertia, damping and actuator lag +-30 %, redesign on/off.
scenario: orientation_step
samples: 100            # draws per redesign setting: 200 rows
seed: 1
controller_model: nominal
vary:
  vehicle.inertia: {relative: 0.3}                     # kg m^2, one factor for the three axes
  vehicle.drag_linear: {relative: 0.3}                 # MDL6's damping is linear (DRXX = 24)
  vehicle.thrusters[*].time_constant: {relative: 0.3}  # the moments' 2 s lag (TAU)
  control.redesign: {grid: [true, false]}
