"""Social-navigation metrics (docs/architecture.md, "Metrics" and "Stable outputs").

Conventions: world frame, metres, seconds, radians. Every proxemic quantity (``min_person_distance``,
the intimate zone of 0.45 m and the personal zone of 1.2 m) is measured between BODY SURFACES, i.e.
centre distance minus the robot's and the person's radius (the scenario's ``robot.radius`` and
``people.radius``), so a value can be negative when the discs overlap. Zone, O-space and corridor
tests use the robot's CENTRE point.

Modules: :mod:`.names` (the stable metric names and thresholds), :mod:`.measures` (pure measures:
surface distances, zones, path length, jerk), :mod:`.social_geometry` (queue lines, O-space, the
corridor's sides) and :mod:`.episode` (the accumulator :class:`EpisodeMetrics`). A metric that does
not apply to the layout is absent from the returned dictionaries (never 0 or NaN), and every value
present is a finite Python float.
"""

from __future__ import annotations

from .episode import EpisodeMetrics
from .measures import (
    PolygonSet,
    SegmentDistance,
    accelerations,
    in_any_polygon,
    jerks,
    reference_path_length,
    surface_distances,
)
from .names import CANONICAL_METRICS, INTIMATE_DISTANCE, PERSONAL_DISTANCE, STEP_FLAGS, SUPPLEMENTARY_METRICS
from .social_geometry import (
    CorridorSides,
    crosses_queue_line,
    inside_o_space,
    lateral_offset,
    queue_tail_goal,
    step_crosses_queue,
    travel_axis,
)

__all__ = [
    "CANONICAL_METRICS", "INTIMATE_DISTANCE", "PERSONAL_DISTANCE", "STEP_FLAGS", "SUPPLEMENTARY_METRICS",
    "CorridorSides", "EpisodeMetrics", "PolygonSet", "SegmentDistance", "accelerations", "crosses_queue_line",
    "in_any_polygon", "inside_o_space", "jerks", "lateral_offset", "queue_tail_goal", "reference_path_length",
    "step_crosses_queue", "surface_distances", "travel_axis",
]
