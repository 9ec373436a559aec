# RCV-150 position step of (3, -2, 2) m NED from rest at 10 m depth in still water, then held
# (issue 12): over the last 100 s the thrusters settle against the net buoyancy, the fix noise
# being what is left to work against (tests/uv_control_nodes/core/test_hold_scenarios.py).
name: position_hold
description: RCV-150 position step of (3, -2, 2) m from rest in still water, then held.
vehicle: rcv150
duration: 200.0           # s: arrives by ~60 s; the last 100 s are judged
dt: 0.01                  # s, physics step
seed: 1
initial: {position: [0.0, 0.0, 10.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.0, 0.0, 0.0]}   # still water
graph:
  position_fix_rate: 1.0  # Hz, the ship's tracking fix (ch. 5.4)
  position_fix_noise: 0.05  # m per axis: optimistic, see above (the graph's default is 0.3)
control:
  mode: position
  sample_time: 0.1        # s (>= 30 ms, the report's rule); the fix comes every 10 samples
  poles:
    horizontal: {wn: 0.4, zeta: 0.9, p3: 0.8}   # rad/s, -, 1/s: slow, the fix is noisy
    vertical: {wn: 0.6, zeta: 0.9, p3: 0.8}     # depth is measured every sample
  redesign: true
  fix_rate: 0.2           # 1/s, the horizontal observers' error decay between fixes
  setpoints:              # [t s, x m, y m, z m] NED, held to the next row
    - [0.0, 3.0, -2.0, 12.0]
