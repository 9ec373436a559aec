# wall: type 1 terrain (report ch. 6.2, slope 45..90 deg) as in Fig. 6.3: a flat approach, then
# a steep climb the bottom follower must take with the horizontal thrusters holding AA'.
#   x  0..80      flat at 30 m
#   x 80..84.019  +75 deg (rises 15 m)
#   x 84.019..86.351  +65 deg (rises 5 m)
#   x 86.351..150 flat top at 10 m
description: "Type 1 wall (Fig. 6.3): flat at 30 m, a 75 then 65 deg climb of 20 m, top at 10 m."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.000, 30.000]
  - [80.000, 30.000]
  - [84.019, 15.001]
  - [86.351, 10.000]
  - [150.000, 10.000]
