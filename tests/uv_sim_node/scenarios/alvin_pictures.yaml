# Test data for the pictures (tests/uv_sim_node/tools/test_two_view_cli.py, test_plot.py): ALVIN
# open loop over the foot of the ridge of alvin_ridge (its flank starts rising at x = 400 m),
# 12 m above the flat bottom at 80 m. Full stern thrust (355.858 N) drives it north at up to
# 0.8 m/s; after 20 s the control props push it up (-300 N). Short and coarse (dt 0.05 s) so
# that a test runs it in a fraction of a second.
name: alvin_pictures
vehicle: alvin
terrain: alvin_ridge
duration: 40.0            # s
dt: 0.05                  # s
seed: 1
initial: {position: [390.0, 0.0, 68.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0.3, 0, 0, 0, 0, 0]}
inputs:
  body_wrench:            # rows [t, X, Y, Z, K, M, N], body FRD, N and N*m
    - [0.0, 355.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    - [20.0, 355.0, 0.0, -300.0, 0.0, 0.0, 0.0]
graph:
  realtime_factor: 1.0
