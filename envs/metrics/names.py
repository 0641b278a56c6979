"""The metrics' stable names and proxemic thresholds (docs/architecture.md, "Metrics" and "Stable outputs")."""

from __future__ import annotations

#: Hall's intimate distance between body surfaces [m].
INTIMATE_DISTANCE: float = 0.45
#: Hall's personal distance between body surfaces [m].
PERSONAL_DISTANCE: float = 1.2

#: The canonical episode-metric names (docs/architecture.md, "Stable outputs"; a stable interface).
CANONICAL_METRICS: tuple[str, ...] = (
    "success",
    "collision_human",
    "collision_obstacle",
    "timeout",
    "time_to_goal",
    "path_length",
    "spl",
    "min_person_distance",
    "min_obstacle_clearance",
    "intimate_space_time",
    "personal_space_time",
    "activity_zone_time",
    "right_side_ratio",
    "o_space_intrusion_time",
    "join_slot_error",
    "join_heading_error",
    "queue_cut",
    "queue_join_error",
    "mean_abs_jerk",
    "stalled_time",
)

#: Further episode metrics (docs/architecture.md, "Metrics") that ``EpisodeMetrics.finalize`` also reports.
SUPPLEMENTARY_METRICS: tuple[str, ...] = (
    "intimate_space_fraction",
    "personal_space_fraction",
    "mean_abs_acceleration",
    "max_abs_acceleration",
    "passing_margin",
    "passing_margin_ratio",
    "people_disturbance",
)

#: Keys of the per-step dictionary returned by ``EpisodeMetrics.update`` (each 0.0 or 1.0).
STEP_FLAGS: tuple[str, ...] = ("intimate", "personal", "activity_zone", "o_space", "queue_cut", "left_side")
