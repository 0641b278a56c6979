"""The USAN agent's configuration, ``usan_gym/configs/agents/usan.yaml``, as strict pydantic models.

One model per section: the objective table (``always``, ``contexts``, ``activity_zone``, ``weights``) and
``thresholds`` drive the selection (:mod:`usan_gym.agents.selector`, which also loads the file); the other
sections hold the tuning constants of one stage each: ``perception``, ``context_filter`` and ``zones`` (perception),
``object_tracker`` (object localization), ``social_goal_filter`` (social goals), ``route`` and
``approach`` (the route stage and the approach to a social goal), ``planner`` (the local planner's safety
distances). Every field states its unit; the
defaults are the shipped values. Validation is :mod:`usan_gym.config`'s (unknown keys, wrong types and
out-of-range values name the dotted field and the file).
"""

from __future__ import annotations

from typing import Annotated

import pydantic
from pydantic import (
    AfterValidator,
    BeforeValidator,
    Field,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    ValidationInfo,
    field_validator,
)

from usan_gym.agents.context_filter import check_confidence_edges
from usan_gym.config import Items, StrictModel
from usan_gym.types import VISUAL_CONTEXTS, Context


class AgentModel(StrictModel):
    """Base of the agent's config models: :class:`~usan_gym.config.StrictModel`, every float finite."""

    model_config = pydantic.ConfigDict(allow_inf_nan=False)

class Thresholds(AgentModel):
    """Confidence thresholds and geometry of the selector."""

    visual_confidence: PositiveFloat = 0.55
    """Smoothed CNN probability needed to trust the visual context."""
    formation_confidence: PositiveFloat = 0.7
    """SVM confidence needed to add a group context."""
    min_group_size: PositiveInt = 3
    """Tracked people clustered together before the SVM is asked."""
    group_link_distance: PositiveFloat = 2.0
    """Single-linkage distance for grouping tracked people [m]."""
    group_keep_distance: PositiveFloat = 3.0
    """Members of the last perceived group stay linked within this distance (a circle widening to make room) [m]."""
    group_max_speed: PositiveFloat = 0.6
    """Tracked people faster than this are walkers, left out of groups [m/s]."""
    join_goal_distance: PositiveFloat = 2.0
    """A group / queue whose centre / nearest member lies within this of the goal is joined [m]."""
    queue_outliers: NonNegativeInt = 1
    """People a queue's cluster may hold beyond the queue (a passer-by, a served person walking off): 0 classifies
    the whole cluster only (:func:`usan_gym.agents.formation.queue_core`)."""


class PerceptionRates(AgentModel):
    """How often perception runs."""

    cnn_every: PositiveInt = 2
    """Run the CNN every N control steps (the context changes slowly)."""


def _matrix_to_tuples(value: object) -> object:
    """YAML's list of lists -> a tuple of tuples of floats (counts may be written as integers)."""
    if isinstance(value, list | tuple) and all(isinstance(r, list | tuple) for r in value):
        return tuple(tuple(float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in r)
                     for r in value)
    return value


def _check_confusion(rows: tuple[tuple[float, ...], ...]) -> tuple[tuple[float, ...], ...]:
    """K rows (K = the visual contexts) of K x B numbers, non-negative, every row with a positive sum.

    B (the confidence bins) is checked against ``confidence_edges`` by the section's ``confusion`` validator.
    """
    k = len(VISUAL_CONTEXTS)
    if len(rows) != k or any(len(r) != len(rows[0]) for r in rows) or len(rows[0]) % k:
        raise ValueError(f"must be {k} rows of {k} numbers, or of {k} x B with B confidence bins (rows: true "
                         f"{[c.value for c in VISUAL_CONTEXTS]}, columns: the CNN's label [and bin, label-major]), "
                         f"got {[len(r) for r in rows]}")
    if any(v < 0 for r in rows for v in r) or any(sum(r) <= 0 for r in rows):
        raise ValueError("entries must be non-negative and every row must have a positive sum")
    return rows


class DoorwayConfig(AgentModel):
    """The context filter's doorway transition model (:class:`usan_gym.agents.context_filter.Doorway`)."""

    max_gap: PositiveFloat
    """The robot is in a doorway where its doorway gap (nearest return 45-135 deg off the heading on the left
    plus the same on the right) is below this [m]."""
    hold: PositiveFloat
    """The doorway hazard holds this long after the last doorway frame [s]."""
    dwell_time: PositiveFloat
    """Expected time to a region change while near a doorway [s]: the hazard there is
    ``cnn_every * dt / dwell_time``."""


class ContextFilterConfig(AgentModel):
    """The discrete Bayes filter over the visual contexts (:mod:`usan_gym.agents.context_filter`)."""

    dwell_time: PositiveFloat = 14.0
    """Expected time the robot stays in one region [s] (with ``doorway``: away from doorways); the per-frame
    switch probability is ``cnn_every * dt / dwell_time``."""
    doorway: DoorwayConfig | None = None
    """Regions change at doorways: the hazard follows the laser's doorway gap (None: one hazard everywhere)."""
    evidence_weight: Annotated[float, Field(gt=0, le=1)] = 1.0
    """Weight of one CNN frame's evidence in (0, 1]: 1 / (frames per independent look), since consecutive
    drive frames repeat the same view (1 = every frame an independent observation)."""
    confidence_edges: Annotated[Items[float], AfterValidator(check_confidence_edges)] = ()
    """Edges of the CNN's top-probability bins, strictly increasing in (0, 1): the observation is the label
    and the bin of its probability (empty: the label alone). A probability equal to an edge is in the bin
    above it."""
    # validate_default: a default confusion or floor is checked against the edges given (4 columns need none)
    confusion: Annotated[tuple[tuple[NonNegativeFloat, ...], ...], Field(validate_default=True),
                         BeforeValidator(_matrix_to_tuples), AfterValidator(_check_confusion)] = (
        (1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    """The CNN's confusion on drive frames, rows the true context, columns the CNN's label (both in
    ``usan_gym.types.VISUAL_CONTEXTS`` order: art_gallery, hallway, other, vending_machine); counts or
    rates (rows are normalized). With ``confidence_edges`` e_0 < ... < e_{B-2} each row has 4 x B columns,
    label-major: column label x B + bin, bin 0 holding top probabilities in [0, e_0), bin b in
    [e_{b-1}, e_b) and the last bin [e_{B-2}, 1] (``usan-gym eval-context --data DIR --json
    --confidence-edges ...`` prints it). The default (a perfect CNN) is no measurement: the shipped file
    sets it."""
    floor: Annotated[float, Field(gt=0, lt=0.25, validate_default=True)] = 0.01
    """Smallest likelihood of an observation (a CNN label, or a label and confidence bin) given a context, in
    (0, 1/4), and below 1 / (the confusion's columns) with confidence bins."""

    @field_validator("confusion")
    @classmethod
    def _columns_match_the_bins(cls, rows: tuple[tuple[float, ...], ...],
                                info: ValidationInfo) -> tuple[tuple[float, ...], ...]:
        edges = info.data.get("confidence_edges")
        if edges is None:  # the edges failed their own check; that error is reported
            return rows
        columns = len(VISUAL_CONTEXTS) * (len(edges) + 1)
        if len(rows[0]) != columns:
            raise ValueError(f"has {len(rows[0])} columns; {len(edges)} confidence edge(s) need {columns} "
                             f"(4 labels x {len(edges) + 1} bins)")
        return rows

    @field_validator("floor")
    @classmethod
    def _below_one_per_column(cls, floor: float, info: ValidationInfo) -> float:
        rows = info.data.get("confusion")
        if rows is not None and not floor < 1.0 / len(rows[0]):
            raise ValueError(f"must be below 1 / {len(rows[0])} (one per observation column of the confusion)")
        return floor


class ZoneGeometry(AgentModel):
    """Activity zones: who attends an object, and the zone's shape."""

    attending_distance: PositiveFloat = 3.2
    """A person within this distance of a tracked object attends to it [m]."""
    object_half_width: PositiveFloat = 0.7
    """Half width of the zone's trapezoid at the attended object [m]."""
    person_half_width: PositiveFloat = 0.45
    """Half width of the zone's trapezoid at the person [m]."""


class ObjectTracking(AgentModel):
    """The object tracker (artworks, vending machines) in the odometry frame."""

    association_distance: PositiveFloat = 0.7
    """Gate for matching a sighting to an estimate of the same class [m]."""
    forget_steps: NonNegativeInt = 50
    """Control steps an estimate survives without a sighting."""
    max_sightings: PositiveInt = 30
    """Cap of the running mean's count (an average of about the last N sightings)."""
    confirm_sightings: PositiveInt = 3
    """Sightings before an estimate is reported (a track is confirmed after a few consistent detections,
    as leg_tracker's are): the detector's false boxes are independent per frame and land at scattered
    points, so they rarely gather this many within the gate before being forgotten."""
    tentative_forget_steps: NonNegativeInt = 5
    """Control steps an estimate with fewer than ``confirm_sightings`` sightings survives unseen."""


class SocialGoalFilterConfig(AgentModel):
    """Holding a social goal steady against tracker flicker."""

    alpha: Annotated[float, Field(gt=0, le=1)] = 0.3
    """Rate of the exponential average that blends a nearby estimate in (0, 1]."""
    jump: PositiveFloat = 0.8
    """An estimate farther than this from the held goal is a jump [m]."""
    confirm: PositiveInt = 5
    """Consecutive agreeing estimates (within jump / 2 of each other) that accept a jump or the first goal."""
    missing: PositiveInt = 50
    """Control steps in a row without an estimate after which the goal is forgotten."""
    tail_gate: NonNegativeFloat = 0.6
    """A held queue goal follows a tracked person within this of where its tail person stands [m] while the
    queue itself is not perceived (0: off). Right behind the tail, the tail person hides the rest of the
    queue from the laser, and the queue moves on as its head is served."""
    tail_range: PositiveFloat = 1.5
    """... and only while the held goal is this near the robot [m]: the case of a robot right behind the
    tail. Farther out, a "queue" that is no longer seen may have been walkers passing, and following one
    of them would lead the robot round the room."""


class RouteConfig(AgentModel):
    """Route-level detours round social spaces, standing people and boxes the scan shows."""

    detour_clearance: PositiveFloat = 1.2
    """Detours pass this far beyond a person / a group's circle / a queue's end [m]."""
    detour_samples: PositiveInt = 50
    """Points sampled along the straight route to test it against an activity zone."""
    detour_reached: PositiveFloat = 0.5
    """A detour point this close to the robot is reached and the route goes on [m]."""
    standing_speed: PositiveFloat = 0.2
    """A tracked person slower than this stands [m/s]."""
    standing_pass: PositiveFloat = 0.9
    """A route passing a standing person's centre closer than this goes round them [m]."""
    standing_goal: PositiveFloat = 1.0
    """... unless the goal lies within this of them [m]."""
    half_width: PositiveFloat = 0.4
    """Half width of the corridor along the route that scan points block [m]."""
    lookahead: PositiveFloat = 2.0
    """Length of the route checked against the scan [m]."""
    gap_free: PositiveFloat = 1.5
    """Free length a heading needs to be a way round a blocked route; the waypoint's distance [m]."""
    gap_headings: PositiveInt = 72
    """Headings tried round the robot (72: 5 degrees apart)."""
    leg_radius: PositiveFloat = 0.45
    """Scan points this close to a tracked person are that person's legs [m]."""
    goal_pass_radius: PositiveFloat = 0.2
    """Without a social goal the route's waypoint counts as reached within this: the planner drives through
    it instead of braking to stop on it (pass tasks end, and tour waypoints advance, on entering the goal
    radius, 0.3 m by default) [m]."""
    goal_pass_clearance: PositiveFloat = 2.0
    """A waypoint with a tracked person within this is stopped on, not passed through: a goal among people may
    be theirs to join (JoinGroup's goal is the group's centre until the group is perceived) [m]."""


class ApproachConfig(AgentModel):
    """The approach to a social goal: staging point, final turn, stall escape."""

    stage_distance: PositiveFloat = 1.0
    """The staging point lies this far out along the social goal's facing direction [m]."""
    stage_radius: PositiveFloat = 0.45
    """The staging point is reached within this distance [m]."""
    arrival_radius: PositiveFloat = 0.3
    """Within this distance of the social goal the robot stops and turns to its heading [m]."""
    arrival_turn_gain: PositiveFloat = 2.0
    """Turn rate per heading error of the final turn [1/s]."""
    stall_speed: PositiveFloat = 0.05
    """A planned step slower than this towards a social goal is a stalled one [m/s]."""
    stall_steps: PositiveInt = 20
    """Stalled control steps in a row that start an escape."""
    escape_steps: PositiveInt = 20
    """Control steps of an escape: the social goal's final heading is dropped."""


class PlannerSafety(AgentModel):
    """The local planner's model of a person's body and its collision margin."""

    person_radius: PositiveFloat = 0.25
    """Body radius of a tracked person for the planner's collision check [m]: a person's body (shoulders,
    arms), not the legs the laser sees; with a smaller radius the robot plans to within its margin of the
    legs while its side brushes the body."""
    person_margin: NonNegativeFloat = 0.1
    """Gap the planner keeps to a tracked person's body [m], wider than ``margin`` because a track carries
    the tracker's error (a scan point does not)."""
    margin: NonNegativeFloat = 0.05
    """Gap the planner keeps beyond the footprint to scan points [m]."""


class UsanConfig(AgentModel):
    """The validated ``usan.yaml``: the objective table and the agent's tuning sections."""

    contexts: dict[str, Items[str]]
    """Context name -> the cardinal objectives it adds (every context named)."""
    always: Items[str] = ()
    """Objectives on in every context."""
    activity_zone: Items[str] = ()
    """Objectives added while an activity zone is sensed, whatever the room."""
    weights: dict[str, dict[str, PositiveFloat]] = Field(default_factory=dict)
    """PaCcET weights: ``default`` and per context name, objective name -> weight."""
    thresholds: Thresholds = Thresholds()
    perception: PerceptionRates = PerceptionRates()
    context_filter: ContextFilterConfig = ContextFilterConfig()
    zones: ZoneGeometry = ZoneGeometry()
    object_tracker: ObjectTracking = ObjectTracking()
    social_goal_filter: SocialGoalFilterConfig = SocialGoalFilterConfig()
    route: RouteConfig = RouteConfig()
    approach: ApproachConfig = ApproachConfig()
    planner: PlannerSafety = PlannerSafety()

    def context_objectives(self, context: Context) -> tuple[str, ...]:
        """The objectives a context adds."""
        return self.contexts[context.value]

    def context_weights(self, context: Context | None) -> dict[str, float]:
        """The weights of a context's row (None: the ``default`` row); {} when the table has none."""
        return self.weights.get("default" if context is None else context.value, {})
