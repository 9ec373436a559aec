# Fig. 5.3 of the report: the RCV-150 moves R = 30 I - 40 J + 50 K ft = (9.144, -12.192, 15.24) m
# NED from rest at 10 m depth, in a 0.14 m/s current (0.1 m/s north + 0.1 m/s east), under the
# position controller (uv_control_nodes.core.position). Criteria
# (tests/uv_control_nodes/core/test_position_scenarios.py): the true position reaches within
# 0.1 m of the target and stays there over the last 20 % of the run.
#
# The fix quality is what makes 0.1 m possible. The graph's default fix (0.3 m standard deviation
# at 1 Hz) holds only ~0.2-0.3 m: the slow fix observer still passes that much of the noise to
# the vehicle (measured in the test). This scenario therefore ships a 0.05 m fix at 1 Hz, which
# holds 0.1 m. A 5 cm surface tracking fix is OPTIMISTIC: the report's ship-based acoustic
# tracking is much coarser (a few tenths of a metre at best at these ranges); read 0.05 m as
# "what the fix must be for the 0.1 m criterion", not as what a ship delivers.
name: position_step
description: RCV-150 position step R = 30 I - 40 J + 50 K ft from rest in a current (Fig. 5.3).
vehicle: rcv150
duration: 300.0           # s (the sway is tilt-limited to 109 N: it arrives at ~190 s)
dt: 0.01                  # s, physics step
seed: 1
initial: {position: [0.0, 0.0, 10.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.1, 0.1, 0.0]}   # m/s NED, 0.14 m/s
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
    - [0.0, 9.144, -12.192, 25.24]
