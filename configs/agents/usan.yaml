# USAN objective selection (DESIGN section 7): context -> cardinal objectives.
# `always` objectives are on in every context (reaching the goal, following the path, avoiding
# collisions); each context adds its cardinal objectives. Names are checked against the planner's
# objective registry when this file is loaded.
always: [goal, path, obstacle]
contexts:
  art_gallery: [personal_space, activity_space]
  hallway: [personal_space, right_side]
  o_formation: [personal_space, o_space, social_goal]
  queue: [personal_space, social_goal]
  vending_machine: [personal_space, activity_space]
  other: [personal_space]   # the paper's "sub-optimal traditional behaviour": goal, obstacles, personal space
# A sensed activity zone (a tracked person within 3.2 m of a tracked artwork / vending machine) adds
# these, whatever the room's label: like a sensed group, it is geometry the robot sees, and a frame of
# the room read as "other" or "hallway" does not remove the spectator.
activity_zone: [activity_space]
# PaCcET weights: `default` for every context, then per context. With one trajectory picked per
# cycle, PaCcET scores every Pareto-front point as a weighted mean of the weights (the front is mapped
# onto the plane sum = 1), so the choice goes to the front point that gives up the lowest-weighted
# objective: weights order the objectives by priority. The social costs (0 when acceptable) rank
# above reaching the goal; clearance (collisions are excluded outright), personal space and the
# straight path come after it, or the robot would never approach a group to join it.
weights:
  default: {activity_space: 0.9, right_side: 0.9, o_space: 0.9, social_goal: 0.6, goal: 0.5, obstacle: 0.45,
            personal_space: 0.4, path: 0.3}
thresholds:
  visual_confidence: 0.55    # below: the visual context falls back to "other"
  formation_confidence: 0.7  # SVM confidence needed to add a group context
  min_group_size: 3          # tracked people clustered together before the SVM is asked
  group_link_distance: 2.0   # [m] single-linkage distance (agents/formation.py LINK_DISTANCE: 1.6 split 3-person groups)
  join_goal_distance: 2.0    # [m] the goal lies within this of a group/queue: join it (social goal)
  fallback_hold: 20         # control steps (2 s) a room context is kept while perception says "other"
perception:
  cnn_every: 2               # run the CNN every N control steps (context changes slowly)
  smoothing_window: 5        # rolling mean of the CNN's class probabilities [frames]
  label_hold: 1              # CNN frames a new room label must lead before the context switches (1 = off;
                             # 3 cut zone time on seeds 10-12 but timed out once in VendingMachine on 1000-1002)
