# The RCV-150's only actively controlled rotation: a 45 deg heading step from rest. The aft
# thrusters' difference gives the yaw moment; quadratic rotational drag (203 N m/(rad/s)^2) is
# linearised at the measured yaw rate and the controller redesigned as the rate changes.
name: yaw_step
description: RCV-150 heading step of 45 deg from rest under the orientation controller.
vehicle: rcv150
duration: 20.0
dt: 0.01
seed: 1
initial: {position: [0.0, 0.0, 10.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.0, 0.0, 0.0]}
control:
  mode: orientation
  sample_time: 0.05
  poles: {wn: 1.0, zeta: 0.6, p3: 3.0}
  redesign: true
  damping_floor: 5.0      # N m s/rad, the linearised drag at rest
  setpoints:
    - [0.0, 0.0, 0.0, 45.0]
