# usan/GalleryViewingLine-v0 (a claim family of the study): a narrow gallery whose right-hand wall holds
# the attended artwork, so the right half of the room is the spectator's viewing line. The straight path
# crosses the viewing line; the way round is on the left.
# What the choice of objectives changes: keeping right (the hallway's objective, on in `all_objectives`
# and in a shuffled context that reads the room as a hallway) pulls the robot into the activity zone,
# while the gallery's own objectives (activity space, personal space) send it round on the left.
name: gallery_viewing_line
description: A narrow gallery; a spectator views an artwork on the right-hand wall across the straight path.
layout:
  kind: gallery
  length: [10.0, 13.0]
  width: [3.4, 3.9]
  artworks: [3, 6]
  spectator_distance: [1.2, 1.5]
  attended_wall: south
  walkers: 0  # no walkers: the family isolates the effect of the objectives (walkers are in the base envs)
  activity_margin: 0.2
task:
  max_episode_steps: 300
