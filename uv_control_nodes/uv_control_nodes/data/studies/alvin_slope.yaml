# The ALVIN autopilot (ch. 7) over one ramp whose slope varies from -20 to +20 deg (the end
# depth of the ramp, files/alvin_slope_terrain.yaml: slope = atan((120 - z) / 200)), with the
# sonars' range quantisation and the attitude sensor's noise varied: how often does the relay
# switch, and how close does the hull come? The batch model has no additive sonar range noise;
# the quantisation (resolution) is the sonar error it has. Results: docs/ensemble.md.
name: alvin_slope
description: ALVIN over a ramp of -20..+20 deg with sonar quantisation and attitude noise.
scenario: files/alvin_slope_scenario.yaml
samples: 40
seed: 1
vary:
  terrain.points[2][1]: {uniform: [47.2, 192.8]}       # m, the ramp's end depth: +20..-20 deg
  vehicle.sonars[*].resolution: {uniform: [0.0, 0.5]}  # m, range quantisation (file: 0.1)
  control.noise.euler_deg: {uniform: [0.0, 1.0]}       # deg, attitude noise per axis
