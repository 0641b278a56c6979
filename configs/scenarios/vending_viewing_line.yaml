# usan/VendingViewingLine-v0 (a claim family of the study): a narrow vending corridor whose right-hand
# wall holds the machines; a person uses one across the straight path, so the right half of the corridor
# is their activity zone. The way round is on the left.
# What the choice of objectives changes: keeping right (the hallway's objective, on in `all_objectives`
# and in a shuffled context that reads the corridor as a hallway) pulls the robot into the activity zone,
# while the vending context's objectives send it round on the left.
name: vending_viewing_line
description: A narrow vending corridor; a person uses a machine on the right-hand wall across the straight path.
layout:
  kind: vending
  length: [10.0, 13.0]
  width: [3.6, 4.0]
  machines: [1, 3]
  user_distance: [1.0, 1.3]
  attended_wall: south
  walkers: 0  # no walkers: the family isolates the effect of the objectives (walkers are in the base envs)
  activity_margin: 0.2
task:
  max_episode_steps: 300
