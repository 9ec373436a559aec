# flat: a level bottom at 30 m depth, 200 m long. The reference case: a down-looking beam reads
# the altitude, a forward beam reads nothing. Format: docs/terrain_file.md.
description: "Level bottom at 30 m depth, x 0..200 m."
points:  # [x m north, z m depth (NED, positive down)]
  - [0.0, 30.0]
  - [200.0, 30.0]
