# alvin_ramps: ALVIN over several ramps (report ch. 7, Figs. 7.8-7.19), 1220 m (4000 ft).
# All slopes within +-25 deg: ALVIN's weak vertical thrust (ch. 7.1) cannot follow steeper ones.
#   x    0..150   flat at 60 m
#   x  150..270   +10 deg
#   x  270..350   flat at 38.84 m
#   x  350..500   -15 deg
#   x  500..600   flat at 79.03 m
#   x  600..700   +20 deg
#   x  700..760   flat at 42.64 m
#   x  760..900   -25 deg
#   x  900..1020  +5 deg
#   x 1020..1120  -8 deg
#   x 1120..1220  flat at 111.48 m
description: "ALVIN: ramps of +10, -15, +20, -25, +5, -8 deg between flats, 1220 m."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.000, 60.000]
  - [150.000, 60.000]
  - [270.000, 38.841]
  - [350.000, 38.841]
  - [500.000, 79.033]
  - [600.000, 79.033]
  - [700.000, 42.636]
  - [760.000, 42.636]
  - [900.000, 107.919]
  - [1020.000, 97.421]
  - [1120.000, 111.475]
  - [1220.000, 111.475]
