# MDL6 attitude step (as orientation_step), then held for 100 s in still water (issue 12): over
# the last 100 s the moment actuators must settle, no reversal limit cycle and the effort rate
# within the stated bound of what holding the attitude against the restoring moments needs
# (tests/uv_control_nodes/core/test_hold_scenarios.py).
name: orientation_hold
description: MDL6 attitude step to phi 18, theta 30, psi 10 deg, then held for 100 s.
vehicle: mdl6
duration: 120.0           # s: the step settles in ~10 s; the last 100 s are judged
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
