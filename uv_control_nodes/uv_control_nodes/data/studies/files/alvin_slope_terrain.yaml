# One ramp for the alvin_slope study: flat at 120 m, a 200 m ramp from x = 100 m whose end
# depth the study varies (the shipped end depth 120 m is level), then flat.
description: "ALVIN slope study: flat, a 200 m ramp of the study's slope, flat; 420 m."
points:
  - [0.0, 120.0]
  - [100.0, 120.0]
  - [300.0, 120.0]
  - [420.0, 120.0]
