# step_up: a type 2 ramp running into a type 1 vertical step (report Fig. 6.4, the transition
# from type 2 to type 1 that must not touch the bottom).
#   x  0..50   flat at 35 m
#   x 50..90   +20 deg (rises 14.56 m)
#   x 90       vertical wall, +90 deg (rises 10 m): two vertices with the same x
#   x 90..160  flat top at 10.44 m
description: "Type 2 into type 1 (Fig. 6.4): 20 deg ramp ending in a 10 m vertical step."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.000, 35.000]
  - [50.000, 35.000]
  - [90.000, 20.441]
  - [90.000, 10.441]
  - [160.000, 10.441]
