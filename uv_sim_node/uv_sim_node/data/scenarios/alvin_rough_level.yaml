# ALVIN over alvin_rough's first 600 m, then level bottom to the end (issue 12): after the
# features the servo must come back to rest (zero switchings, the range inside the dead zone)
# and stay so (tests/uv_control_nodes/core/test_alvin_scenarios.py; docs/alvin_autopilot.md).
name: alvin_rough_level
description: "ALVIN over 600 m of random bottom, then ~700 s over a level one."
vehicle: alvin
terrain: alvin_rough_level
duration: 1800.0              # s: x 10 -> ~975 m; level bottom from t ~1100 s (x 600 m)
dt: 0.01                     # s, physics step
seed: 1
initial: {position: [10.0, 0.0, 48.9], euler_deg: [0.0, 0.0, 0.0], velocity: [0.536, 0, 0, 0, 0, 0]}
control:
  mode: alvin_autopilot
  sample_time: 0.1           # s; both sonars ping at 2 Hz, the servo acts on each track ping
  grazing_deg: 45.0          # the track beam meets the fitted bottom at 45 deg: clearance L sin 45
  sweep: {period: 6.0, amplitude_deg: 70.0, offset_deg: 55.0}   # MOTOR7: -20 .. -90 deg, 12 pings
  predict_stop: true
  setpoints:                 # [t s, wanted track range m, speed m/s]
    - [0.0, 10.5, 0.536]     # 10.5 m (< the 12.19 m trusted range), 7.42 m clearance; 1.2 mph cruise
