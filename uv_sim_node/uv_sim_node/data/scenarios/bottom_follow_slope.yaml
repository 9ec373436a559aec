# Bottom following at constant pitch (report ch. 6) over a flat, then gently sloping bottom:
# type 2 only (slopes between -45 and 45 deg). The RCV-150 starts at rest 3 m above the flat at
# 30 m (hull bottom 0.565 m below the body origin, so z = 30 - 3 - 0.565), holds 3 m between
# hull and bottom and 0.5 m/s (~1 kn) along the path over the flat (x 10..40), the +10 deg
# ramp, the flat top, the -20 deg and +30 deg ramps. Criteria (tests/uv_control_nodes/core/
# test_bottom_follow_scenarios.py, clearance from the true state and the terrain): never below
# 50 % of 3 m, RMS error within 15 % of it, no contact, no stall longer than 10 s; type 2 only.
name: bottom_follow_slope
description: RCV-150 bottom following, 3 m at 0.5 m/s, over a flat and +10/-20/+30 deg ramps.
vehicle: rcv150
terrain: gentle_slope
duration: 360.0           # s: x 10 -> ~190 m
dt: 0.01                  # s
seed: 1
initial: {position: [10.0, 0.0, 26.435], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
control:
  mode: bottom_follow
  sample_time: 0.1        # s: one ping of each 10 Hz sonar per sample
  distance: 3.0           # m, hull to bottom
  speed: 0.5              # m/s along the path
  yaw_deg: 0.0            # north: along the terrain's profile
