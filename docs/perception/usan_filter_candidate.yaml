# A candidate usan.yaml, measured and not shipped (agents/models/context_cnn.md, "A filter fitted on USAN's
# own drives too"): configs/agents/usan.yaml as of 2026-12-25 with only `context_filter` refitted on drive frames
# seed 1 pooled with USAN's drives of data seed 8. Drive with it: usan-gym eval-context --drive --drivers usan
# --config docs/perception/usan_filter_candidate.yaml
# The USAN agent's configuration (docs/architecture.md, "Objectives, selection and social goals"):
# objective selection (context -> cardinal objectives), then one section of tuning constants per stage.
# Validated by usan_gym.agents.usan_config (strict: unknown keys and wrong types name the field and this file).
# Only `contexts` is required; a tuning section or key left out takes the value written here.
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
# A sensed activity zone (a tracked person within `zones.attending_distance` of a tracked artwork or vending
# machine) adds these, whatever the room's label: like a sensed group, it is geometry the robot sees, and
# a frame of the room read as "other" or "hallway" does not remove the spectator.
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
  group_link_distance: 2.0   # [m] single-linkage distance (agents/formation.py LINK_DISTANCE: 1.6 split 3-person groups; 2.5 merged standing walkers into groups, JoinGroup dev seeds 3-5)
  group_keep_distance: 3.0  # [m] the last perceived group's members (track ids) stay linked within this: an O-formation widening to make room (3 members 2.3-2.8 m apart) stays one group
  group_max_speed: 0.6       # [m/s] faster tracks are passers-by, not group or queue members (standing people: 99th percentile 0.73, median 0.08 with the realistic tracker; walkers: median 0.65)
  join_goal_distance: 2.0    # [m] the goal lies within this of a group/queue: join it (social goal)
  queue_outliers: 1          # people a queue's cluster may hold beyond the queue (a passer-by, a leaver): agents/formation.py queue_core
perception:
  cnn_every: 2               # run the CNN every N control steps (context changes slowly)
# The context filter (agents/context_filter.py): a discrete Bayes filter between the CNN and the selector,
# one CNN frame per `perception.cnn_every` control steps. It replaces the rolling mean, the label hold and
# the selector's fallback hold; `thresholds.visual_confidence` applies to its posterior.
context_filter:
  # chosen by usan-gym eval-context --data DRIVE_VAL DRIVE_USAN8 --tune-filter (2-fold by episode, 6,049 frames,
  # docs/perception/context_filter_tuning_val_usan8.json); the hazards and the confusion are counts on all of them
  dwell_time: 1119.8         # [s] away from doorways: switch probability 0.2 s / 1119.8 s per frame
  doorway:
    max_gap: 1.6             # [m] doorway gap below this: a doorway frame
    hold: 1.0                # [s] the doorway hazard holds this long after the last doorway frame
    dwell_time: 2.93         # [s] near a doorway: 0.2 s / 2.93 s per frame
  floor: 0.01
  evidence_weight: 0.2       # each frame counts 0.2 of an independent look
  confidence_edges: [0.9]    # observation: the CNN's label and whether its top probability is >= 0.9
  # usan-gym eval-context --data DRIVE_VAL DRIVE_USAN8 --json --confidence-edges 0.9 (rows true art_gallery,
  # hallway, other, vending_machine; columns label x bin, label-major)
  confusion: [[278, 849, 45, 2, 112, 1, 135, 3],
              [18, 0, 114, 1174, 57, 0, 32, 0],
              [40, 0, 24, 1, 775, 327, 151, 9],
              [86, 8, 69, 4, 450, 12, 735, 538]]
zones:                       # activity zones (perception)
  attending_distance: 3.2    # [m] a person within this of a tracked artwork / vending machine attends to it
  object_half_width: 0.7     # [m] half width of the zone's trapezoid at the object
  person_half_width: 0.45    # [m] half width of the zone's trapezoid at the person
object_tracker:              # artworks / vending machines kept in the odometry frame (perception)
  association_distance: 0.7  # [m] gate for matching a sighting to an estimate of the same class
  forget_steps: 50           # control steps an estimate survives unseen
  max_sightings: 30          # cap of the running mean's count (about the last N sightings count)
  confirm_sightings: 3       # sightings before an estimate is reported (false boxes rarely gather them)
  tentative_forget_steps: 5  # control steps an unconfirmed estimate survives unseen
social_goal_filter:          # holds the social goal steady in the odometry frame against tracker flicker
  alpha: 0.3                 # exponential-average rate of an estimate within `jump` of the held goal, (0, 1]
  jump: 0.8                  # [m] farther than this from the held goal, an estimate is a jump
  confirm: 5                 # consecutive agreeing estimates (within jump / 2) that accept a jump or the first goal (a group seen in one frame is not joined)
  missing: 50                # control steps without an estimate before the goal is forgotten (a dissolved queue)
  tail_gate: 0.6             # [m] unseen queue: the held goal follows a tracked person this near its tail person's place (0: off)
  tail_range: 1.5            # [m] ... only while the held goal is this near the robot (right behind the tail)
route:                       # route-level detours, checked before the local planner (it sees 1.7 s ahead)
  detour_clearance: 1.2      # [m] detours pass this far beyond a person / a group's circle / a queue's end
  detour_samples: 50         # points along the straight route tested against an activity zone
  detour_reached: 0.5        # [m] a detour point this close is reached: the route goes on to the goal
  standing_speed: 0.2        # [m/s] a tracked person slower than this stands
  standing_pass: 0.9         # [m] a route passing a standing person closer than this goes round them,
  standing_goal: 1.0         # [m] unless the goal lies within this of them
  half_width: 0.4            # [m] half width of the route's corridor that scan points (legs left out) block
  lookahead: 2.0             # [m] length of the route checked against the scan
  gap_free: 1.5              # [m] free length a heading needs to be the way round; the waypoint's distance
  gap_headings: 72           # headings tried round the robot (72: 5 degrees apart)
  leg_radius: 0.45           # [m] scan points this close to a tracked person are that person's legs
  goal_pass_radius: 0.2      # [m] no social goal: the waypoint is reached within this and driven through, not stopped on (tasks' goal_radius: 0.3)
  goal_pass_clearance: 2.0   # [m] a waypoint with a tracked person this close is stopped on (a goal among people may be a group to join)
approach:                    # the approach to a social goal (a group's free slot, a queue's tail)
  stage_distance: 1.0        # [m] staging point this far out along the goal's facing direction, reached first
  stage_radius: 0.45         # [m] the staging point is reached within this distance
  arrival_radius: 0.3        # [m] within this of the social goal: stop and turn to its heading
  arrival_turn_gain: 2.0     # [1/s] turn rate per radian of heading error in that final turn
  stall_speed: 0.05          # [m/s] a control step slower than this towards a social goal is stalled
  stall_steps: 20            # stalled steps in a row that start an escape
  escape_steps: 20           # escape steps: the social goal's final heading is dropped (a plain point)
planner:                     # the local planner's safety distances (agents/planner.py collision check)
  person_radius: 0.25        # [m] a tracked person's body (shoulders, arms; the env's body model), not the legs
  person_margin: 0.1         # [m] gap kept to a tracked person's body: a track carries the tracker's error
                             # (3 cm + 2 % of the range per axis). Development seeds 700000-700011 (tour 8, JoinGroup
                             # 10, JoinQueue 12 episodes): body 0.2 m + 5 cm, 15/30 succeed (10 side contacts);
                             # 0.25 m + 5 cm, 20/30; 0.25 m + 10 cm, 23/30 (1 contact)
  margin: 0.05               # [m] gap kept beyond the footprint to scan points
