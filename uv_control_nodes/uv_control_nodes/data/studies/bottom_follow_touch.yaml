# Bottom following (ch. 6) over the 20 deg ramp into the 10 m vertical step (Fig. 6.4,
# bottom_follow_step_up): where does the hull touch? The ship's fix noise (the speed observer's
# correction), a current along the track and the set speed vary; the least hull clearance is
# measured from the true state against the terrain. Results: docs/ensemble.md.
name: bottom_follow_touch
description: Bottom following into a 10 m step with fix noise, current and set speed varied.
scenario: bottom_follow_step_up
samples: 40
seed: 1
set:
  current.velocity_ned: [0.0, 0.0, 0.0]   # the scenario has none: a place for the draw
vary:
  graph.position_fix_noise: {uniform: [0.0, 1.0]}      # m per axis (the graph's default 0.3)
  current.velocity_ned[0]: {uniform: [-0.15, 0.15]}    # m/s north, along the track
  control.speed: {uniform: [0.2, 0.7]}                 # m/s, the set speed (shipped 0.4)
