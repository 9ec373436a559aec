# The same question on the RCV-150: its 45 deg heading step (yaw_step) with the true inertia,
# quadratic drag and thruster lag each within +-30 % of the vehicle file, the controller
# designing on the file, online redesign on and off. Results: docs/ensemble.md.
name: redesign_rcv150
description: RCV-150 heading step of 45 deg, inertia, drag and thruster lag +-30 %, redesign on/off.
scenario: yaw_step
samples: 100
seed: 1
controller_model: nominal
vary:
  vehicle.inertia: {relative: 0.3}
  vehicle.drag_quadratic: {relative: 0.3}
  vehicle.thrusters[*].time_constant: {relative: 0.3}
  control.redesign: {grid: [true, false]}
