# mixed: all three terrain types of report ch. 6.2 in one 300 m run.
#   x   0..30       flat at 30 m                       type 2
#   x  30..70       +15 deg                            type 2
#   x  70..90       flat at 19.28 m                    type 2
#   x  90..120      -20 deg                            type 2
#   x 120..140      flat at 30.20 m                    type 2
#   x 140..145.359  +75 deg (rises 20 m)               type 1
#   x 145.359..185.359  plateau at 10.20 m             type 2
#   x 185.359       sheer drop, -90 deg (falls 6 m)    type 3
#   x 185.359..192.638  -70 deg (falls 20 m)           type 3
#   x 192.638..222.638  flat at 36.20 m                type 2
#   x 222.638..252.638  +25 deg                        type 2
#   x 252.638..272.638  -10 deg                        type 2
#   x 272.638..300  flat at 25.74 m                    type 2
description: "All three types: ramps, a 75 deg climb to a plateau, a sheer then -70 deg drop."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.000, 30.000]
  - [30.000, 30.000]
  - [70.000, 19.282]
  - [90.000, 19.282]
  - [120.000, 30.201]
  - [140.000, 30.201]
  - [145.359, 10.201]
  - [185.359, 10.201]
  - [185.359, 16.201]
  - [192.638, 36.200]
  - [222.638, 36.200]
  - [252.638, 22.211]
  - [272.638, 25.737]
  - [300.000, 25.737]
