# alvin_ridge: ALVIN over a single symmetric ridge (report ch. 7), 1220 m (4000 ft).
#   x   0..400   flat at 80 m
#   x 400..460   +15 deg
#   x 460..520   +25 deg
#   x 520..550   +10 deg, crest at 30.66 m
#   x 550..700   the mirror image: -10, -25, -15 deg
#   x 700..1220  flat at 80 m
description: "ALVIN: a 49 m high ridge with 15-25 deg flanks between flats at 80 m, 1220 m."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.000, 80.000]
  - [400.000, 80.000]
  - [460.000, 63.923]
  - [520.000, 35.945]
  - [550.000, 30.655]
  - [580.000, 35.945]
  - [640.000, 63.923]
  - [700.000, 80.000]
  - [1220.000, 80.000]
