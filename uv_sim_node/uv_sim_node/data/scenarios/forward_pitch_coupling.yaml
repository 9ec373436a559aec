# Fig. 5.2 / ch. 5.3 of the report: the RCV-150's centre of gravity is Z_g = 3 in (0.0762 m)
# below its centre of buoyancy, which is also where its surge thrust and drag act. Accelerating
# forward, the CG lags behind like a pendulum bob under an accelerating pivot: the vehicle pitches
# nose DOWN (theta < 0) while it speeds up, and nose up while it slows down on arrival. Nothing
# controls pitch (the RCV-150 has no pitch actuator): gravity brings it back, the quadratic
# rotational drag damps it. Criteria (tests/uv_control_nodes/core/test_position_scenarios.py):
# the first pitch peak is negative and comes during the acceleration; over the last 20 % of the
# run the pitch is below 15 % of its peak (settled by itself); with Z_g = 0 there is no pitch.
#
# Why 15 %: the gravity-stabilised pitch is a lightly damped oscillator, w = sqrt(Z_g W / I_y) =
# sqrt(359 N m / 107.9 kg m^2) = 1.82 rad/s (3.4 s period), with quadratic drag only
# (203 N m/(rad/s)^2, no linear term). Quadratic damping decays an amplitude hyperbolically,
# A(t) = A0 / (1 + k A0 t), k = 4 c w / (3 pi I_y) = 1.46 1/(rad s): from a ~4 deg peak that is
# ~10 % after 96 s, the start of the last 20 % of this 120 s run. The arrival re-excites it
# (smaller: the controller's deceleration is gentler than its start): 15 % leaves room for that
# and for the fix noise; an undamped or growing pitch (or a pitch controller fighting the surge)
# would fail it.
name: forward_pitch_coupling
description: RCV-150 forward 5 m position step; transient pitch from Z_g, settling by itself (Fig. 5.2).
vehicle: rcv150
duration: 120.0           # s
dt: 0.01                  # s, physics step
seed: 1
initial: {position: [0.0, 0.0, 10.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.0, 0.0, 0.0]}   # still water: the pitch is the surge's alone
graph:
  position_fix_rate: 1.0  # Hz
  position_fix_noise: 0.05  # m per axis (as position_step: optimistic, see there)
control:
  mode: position
  sample_time: 0.1        # s
  redesign: true
  setpoints:              # [t s, x m, y m, z m] NED: 5 m forward (north, the heading)
    - [0.0, 5.0, 0.0, 10.0]
