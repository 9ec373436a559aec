# The alvin_slope study's scenario: ALVIN at cruise over files/alvin_slope_terrain.yaml, the
# sonar 7.42 m above the bottom as in alvin_ramps (body origin 8.2 m above it), 700 s: x 10 ->
# ~385 m at 0.536 m/s.
name: alvin_slope
description: "ALVIN over one ramp (the alvin_slope study)."
vehicle: alvin
terrain: ./alvin_slope_terrain.yaml
duration: 700.0
dt: 0.01
seed: 1
initial: {position: [10.0, 0.0, 111.8], euler_deg: [0.0, 0.0, 0.0], velocity: [0.536, 0, 0, 0, 0, 0]}
control:
  mode: alvin_autopilot
  sample_time: 0.1
  grazing_deg: 45.0
  sweep: {period: 6.0, amplitude_deg: 70.0, offset_deg: 55.0}
  predict_stop: true
  noise: {euler_deg: 0.0, rates_deg_s: 0.0}
  setpoints:
    - [0.0, 10.5, 0.536]
