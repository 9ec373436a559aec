# gentle_slope: type 2 terrain only (report ch. 6.2, slopes between -45 and +45 deg), 250 m.
# Slope is positive where the bottom rises (gets shallower) towards +x.
#   x   0..40   flat at 30 m
#   x  40..100  +10 deg (rises 10.58 m)
#   x 100..120  flat at 19.42 m
#   x 120..160  -20 deg (falls 14.56 m)
#   x 160..180  +30 deg (rises 11.55 m)
#   x 180..210  flat at 22.43 m
#   x 210..250  -15 deg (falls 10.72 m)
# Vertices rounded to mm, so the slopes are the nominal ones to ~0.01 deg.
description: "Type 2 terrain: ramps of +10, -20, +30 and -15 deg between flats, 250 m."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.000, 30.000]
  - [40.000, 30.000]
  - [100.000, 19.420]
  - [120.000, 19.420]
  - [160.000, 33.979]
  - [180.000, 22.432]
  - [210.000, 22.432]
  - [250.000, 33.150]
