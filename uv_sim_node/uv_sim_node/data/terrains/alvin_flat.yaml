# alvin_flat: ALVIN's simulated environment (report ch. 7: "four-thousand foot environment",
# 4000 ft = 1219.2 m) as a level bottom at 60 m depth. The depth is a convenient simulation
# value, not ALVIN's working depth: only the distance to the bottom matters to the autopilot.
description: "ALVIN, level bottom at 60 m depth, x 0..1220 m (4000 ft)."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.0, 60.0]
  - [1220.0, 60.0]
