# ALVIN over a level bottom at 60 m, 1220 m
# (4000 ft, the report's environment), under the ALVIN autopilot (report ch. 7; Figs. 7.8-7.19
# show such runs, but their profiles are not legible in the report's text:
# uv_control_nodes.core.alvin_autopilot; docs/alvin_autopilot.md).
# The start is at the wanted clearance, so the relay should never need to switch.
# Criteria (tests/uv_control_nodes/core/test_alvin_scenarios.py): no contact of the hull with
# the bottom (true state against the terrain), the track range within the band of the docs,
# the slope estimate within 5 deg of the true slope on straight segments, and the relay's
# switchings per minute below the docs' bound.
# Start: x = 10 m at cruising speed, the sonar 7.42 m (the wanted clearance) above the bottom
# (body origin 51.8 m: the sonars are 0.8 m below it).
name: alvin_flat
description: "ALVIN over a level bottom at 60 m."
vehicle: alvin
terrain: alvin_flat
duration: 2200.0              # s: x 10 -> ~1190 m at 0.536 m/s (the sonar looks ~10 m ahead)
dt: 0.01                     # s, physics step
seed: 1
initial: {position: [10.0, 0.0, 51.8], euler_deg: [0.0, 0.0, 0.0], velocity: [0.536, 0, 0, 0, 0, 0]}
control:
  mode: alvin_autopilot
  sample_time: 0.1           # s; both sonars ping at 2 Hz, the servo acts on each track ping
  grazing_deg: 45.0          # the track beam meets the fitted bottom at 45 deg: clearance L sin 45
  sweep: {period: 6.0, amplitude_deg: 70.0, offset_deg: 55.0}   # MOTOR7: -20 .. -90 deg, 12 pings
  predict_stop: true
  setpoints:                 # [t s, wanted track range m, speed m/s]
    - [0.0, 10.5, 0.536]     # 10.5 m (< the 12.19 m trusted range), 7.42 m clearance; 1.2 mph cruise
