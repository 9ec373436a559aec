# drop: type 3 terrain (report ch. 6.2, slope -90..-45 deg): the bottom falls away ahead, and
# sonar B (rearward) ends up closest to the bottom behind the vehicle.
#   x  0..80      flat at 20 m
#   x 80          sheer drop, -90 deg (falls 8 m)
#   x 80..86.928  -60 deg (falls 12 m)
#   x 86.928..160 flat at 40 m
description: "Type 3 drop: flat at 20 m, a sheer 8 m drop then -60 deg down to 40 m."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.000, 20.000]
  - [80.000, 20.000]
  - [80.000, 28.000]
  - [86.928, 40.000]
  - [160.000, 40.000]
