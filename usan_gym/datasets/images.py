"""Rendered robot-camera images of the four visual contexts, for the context CNN (DESIGN section 6).

Images come from the simulator itself: :class:`usan_gym.envs.social_nav_env.SocialNavEnv` builds a
randomized world per reset (layout, textures, colours, lighting, people), and the camera is then put
at random poses inside a region of the wanted class, facing into the room:

* ``art_gallery`` / ``vending_machine``: towards one of the region's artworks / machines (the class's
  landmark), from 1.2-4.0 m in front of it, with +-20 deg of yaw jitter (it stays in the 60 deg view);
* ``hallway``: along the corridor, either way, from its central half (across), with at least 3 m of
  corridor ahead, +-10 deg (close to a side wall a corridor view is mostly wall);
* ``other``: towards a random point of the room at least 2.5 m away.

Half of every class's images (:data:`ROUTE_SHARE`) are *route views* instead: a random position of the
region with a uniformly random yaw and at least :data:`ROUTE_FREE_AHEAD` of free floor ahead, which is
what the robot's camera sees while it drives through a room (oblique artworks, machines at the side).
Every view then has to show its class (the visible-label rule, :func:`shows_class`, checked on the
segmentation buffer): a gallery / vending view keeps only when its own landmark covers at least
:data:`MIN_VISIBLE_FRACTION` of the image (5 % for an artwork, 8 % for a machine), an "other" view only
when room furniture (anything of kind ``furniture`` but picture frames and doors: kitchen, living and
dining pieces, lobby benches) covers 8 %, and no view shows a landmark or room furniture of another
class on more than :data:`MAX_FOREIGN_FRACTION` (a hallway shows neither). A bare wall is the same
picture in every room and would be label noise, as a photo of a kitchen that shows no kitchen would be.

Candidate positions keep 0.4 m from every obstacle face and 1 m from every person, and no person
stands within 0.45 m of the line of sight to a landmark (a spectator or a queue must not hide the
artwork or machine that defines the class, else the label is not visible in the image). The camera's
height and pitch are drawn per image (mount height +- 0.15 m, pitch +- 8 deg) and the robot body is
moved to the pose, so the images look like the env's ``image`` observation. The label is
``layout.visual_context_at(camera position)``, the env's own ground truth (groups and queues are
overlays: what a camera sees is the room).

Sources per class (scenario, share): the single-context scenario of the class, the queue task for
variety (queue rooms are vending areas), and the ``multi_context`` building (its corridor, gallery,
lobby, vending area and kitchen), see :data:`SOURCES`. The group task's lobby is no source (its few
benches rarely cover 8 % of a view: 2-6 % of its poses passed); the building's lobby, with its group,
is.

Splits come from disjoint seed ranges: reset seed = ``SPLIT_INDEX * 10**9 + seed * 10**6 +
source * 10**5 + k`` (``seed`` in [0, 999], at most 10**5 resets per source), and the pose generator of
each reset is seeded from ``(reset seed, GENERATOR_VERSION)``, so an image follows from its reset seed
alone and the same arguments give the same dataset. The ``shifted`` split overrides the appearance with
families never used by train / val / test (:data:`SHIFTED_APPEARANCE`); the others keep the scenario
defaults (textures stripes / checker / noise / blobs / gradient, palettes warm / cool / neutral).

On-disk format (a folder):

* ``images.npz`` (``numpy.savez_compressed``): ``images`` uint8 (N, S, S, 3); ``labels`` int64 (N,),
  index into the class names (:data:`usan_gym.types.VISUAL_CONTEXTS` order: art_gallery, hallway,
  other, vending_machine); ``seeds`` int64 (N,), the reset seed of each image; ``poses`` float32 (N, 3),
  camera pose (x [m], y [m], yaw [rad]) in its world; ``sources`` int64 (N,), index into the
  manifest's ``sources``.
* ``manifest.json``: ``format`` ("usan-gym-images"), ``generator_version``, ``split``, ``size``,
  ``seed``, ``per_class``, ``classes``, ``counts`` (class -> images), ``sources`` (scenario names),
  ``source_counts`` (scenario -> class -> images), ``seeds`` ({"min", "max", "resets"}),
  ``poses_per_reset``, ``views`` ({"landmark", "route"}: images of each kind), ``appearance`` (the
  overrides used, {} for the defaults).

Only :func:`generate_images` needs the simulator (imported lazily); :func:`load_dataset` is numpy only.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from usan_gym.envs.social_nav_env import SocialNavEnv
from usan_gym.geometry import point_segment_distance, points_in_polygon, segments_intersect
from usan_gym.types import DETECTION_CLASSES, VISUAL_CONTEXTS, Context

GENERATOR_VERSION = 6
FORMAT = "usan-gym-images"
SPLITS: tuple[str, ...] = ("train", "val", "test", "shifted")
CLASS_NAMES: tuple[str, ...] = tuple(c.value for c in VISUAL_CONTEXTS)
MAX_SEED = 999
RESETS_PER_SOURCE = 10**5

#: Appearance families of the ``shifted`` split, disjoint from the scenario defaults.
SHIFTED_APPEARANCE: dict[str, Any] = {
    "texture_styles": ["marble", "tartan", "dots"],
    "palette": ["pastel", "vivid", "dark"],
    "light_ambient": [0.35, 0.48],
    "light_diffuse": [0.62, 0.8],
}

#: Class -> ((scenario, share of that class's images), ...); the shares of a class sum to 1.
SOURCES: dict[str, tuple[tuple[str, float], ...]] = {
    "art_gallery": (("art_gallery", 0.7), ("multi_context", 0.3)),
    "hallway": (("hallway", 0.7), ("multi_context", 0.3)),
    "other": (("other", 0.7), ("multi_context", 0.3)),
    "vending_machine": (("vending_machine", 0.5), ("join_queue", 0.2), ("multi_context", 0.3)),
}
SOURCE_SCENARIOS: tuple[str, ...] = ("hallway", "art_gallery", "vending_machine", "other", "join_group",
                                     "join_queue", "multi_context")

#: Camera randomization applied to every scenario (pixel size is set per dataset).
CAMERA_JITTER: dict[str, float] = {"mount_height_jitter": 0.15, "pitch_jitter": 8.0}

LANDMARKS: dict[str, str] = {"art_gallery": "artwork", "vending_machine": "vending_machine"}
#: Class -> column of its defining content in the pixel shares of :func:`_render`:
#: 0 artwork, 1 vending machine (the detection classes), 2 room furniture.
CONTENT_INDEX: dict[str, int] = {**{cls: DETECTION_CLASSES.index(kind) for cls, kind in LANDMARKS.items()},
                                 "other": 2}
CONTENTS = 3
OBSTACLE_CLEARANCE = 0.4  # [m] camera position to any obstacle face
PERSON_CLEARANCE = 1.0  # [m] camera position to any person centre (a closer person fills the view)
SIGHT_CLEARANCE = 0.45  # [m] person centre to the line of sight towards a landmark
YAW_JITTER = np.radians(20.0)  # [rad]
LANDMARK_DISTANCE = (1.2, 4.0)  # [m] in front of the landmark
LANDMARK_LATERAL = 2.0  # [m] +- along the landmark's wall
MIN_LOOK_DISTANCE = 2.5  # [m] "other": to the look-at point
LOOK_AHEAD = 3.0  # [m] hallway: free corridor ahead of the camera
CANDIDATES = 96
ROUTE_SHARE = 0.5  # share of the images that are route views
ROUTE_FREE_AHEAD = 2.5  # [m] route views: free floor in front of the camera (no wall filling the view)
#: Class -> share of the image pixels its own landmark / room furniture must cover. Artworks are flat
#: frames (a facing artwork covers 5-10 % at 1.2-4 m); a machine or room furniture must stand out as well.
MIN_VISIBLE_FRACTION: dict[str, float] = {"art_gallery": 0.05, "vending_machine": 0.08, "other": 0.08}
MAX_FOREIGN_FRACTION = 0.02  # share of the pixels another class's landmark / room furniture may cover
NOT_ROOM_FURNITURE: tuple[str, ...] = ("frame", "door")  # furniture-kind boxes that belong to any room
HALLWAY_YAW_JITTER = np.radians(10.0)  # [rad]
# Poses rendered per wanted image (the visible-label rule rejects some, route views more often).
ROUTE_OVERSAMPLE = 4
LANDMARK_OVERSAMPLE = 2
VIEWS: tuple[str, ...] = ("landmark", "route")


@dataclass(frozen=True)
class ImageDataset:
    """Images and labels of one split (see the module docstring for the fields)."""

    images: np.ndarray
    labels: np.ndarray
    seeds: np.ndarray
    poses: np.ndarray
    sources: np.ndarray
    manifest: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(len(self.labels))

    @property
    def classes(self) -> tuple[str, ...]:
        """Class names, index = label."""
        return tuple(self.manifest.get("classes", CLASS_NAMES))


# ----------------------------------------------------------------------------- seeds and quotas
def reset_seed(split: str, seed: int, source: int, k: int) -> int:
    """The env reset seed of the ``k``-th reset of ``source`` in ``split`` (disjoint across splits).

    Formula: ``SPLITS.index(split) * 10**9 + seed * 10**6 + source * 10**5 + k``.
    """
    _check_split_seed(split, seed)
    if not 0 <= k < RESETS_PER_SOURCE:
        raise ValueError(f"reset index must be in [0, {RESETS_PER_SOURCE}), got {k}")
    return SPLITS.index(split) * 10**9 + seed * 10**6 + source * RESETS_PER_SOURCE + k


def _check_split_seed(split: str, seed: int) -> None:
    if split not in SPLITS:
        raise ValueError(f"split must be one of {list(SPLITS)}, got {split!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"seed must be in [0, {MAX_SEED}] (keeps the splits' seed ranges disjoint), got {seed}")


def source_quotas(per_class: int) -> dict[str, dict[str, int]]:
    """Images wanted from each scenario for each class: scenario -> class -> count.

    Each class's ``per_class`` images are split by the shares of :data:`SOURCES` (floor), the
    remainder going to the class's first source.
    """
    if per_class < 1:
        raise ValueError(f"per_class must be at least 1, got {per_class}")
    quotas: dict[str, dict[str, int]] = {s: {} for s in SOURCE_SCENARIOS}
    for cls, shares in SOURCES.items():
        counts = [int(np.floor(per_class * share)) for _, share in shares]
        counts[0] += per_class - sum(counts)
        for (scenario, _), n in zip(shares, counts, strict=True):
            if n > 0:
                quotas[scenario][cls] = n
    return {s: q for s, q in quotas.items() if q}


# ----------------------------------------------------------------------------- pose sampling
def visual_contexts(layout: Any, points: np.ndarray) -> np.ndarray:
    """Visual context value (str) of each point (P, 2): vectorized :meth:`Layout.visual_context_at`.

    The last region containing a point wins; group and queue regions are skipped.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.full(len(pts), layout.default_context.value, dtype=object)
    for region in layout.regions:
        if region.context in (Context.O_FORMATION, Context.QUEUE):
            continue
        out[region.contains(pts)] = region.context.value
    return out


def _clear(layout: Any, points: np.ndarray, people_xy: np.ndarray) -> np.ndarray:
    """Bool (P,): points at least the clearances away from obstacle faces and people."""
    ok = np.ones(len(points), dtype=bool)
    segments = layout.obstacle_segments()
    if len(segments):
        ok &= point_segment_distance(points, segments).min(axis=1) >= OBSTACLE_CLEARANCE
    if len(people_xy):
        ok &= np.linalg.norm(points[:, None, :] - people_xy[None], axis=-1).min(axis=1) >= PERSON_CLEARANCE
    return ok


def _sight_clear(positions: np.ndarray, targets: np.ndarray, people_xy: np.ndarray) -> np.ndarray:
    """Bool (P,): no person within :data:`SIGHT_CLEARANCE` of the segment position -> target."""
    segments = np.stack([positions, targets], axis=1)  # (P, 2, 2)
    d = point_segment_distance(people_xy, segments)  # (people, P)
    return d.min(axis=0) >= SIGHT_CLEARANCE


def _points_in_regions(polygons: list[np.ndarray], rng: np.random.Generator, m: int,
                       across: float = 1.0) -> np.ndarray:
    """(m, 2) points drawn uniformly in the bounding boxes of randomly chosen region polygons [m].

    ``across`` < 1 keeps to the central ``across`` share of each box's shorter side (corridors).
    """
    lo = np.array([p.min(axis=0) for p in polygons])
    hi = np.array([p.max(axis=0) for p in polygons])
    if across < 1.0:
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        short = half == half.min(axis=1, keepdims=True)
        half = np.where(short, across * half, half)
        lo, hi = mid - half, mid + half
    pick = rng.integers(len(polygons), size=m)
    return rng.uniform(lo[pick], hi[pick])


def _landmark_candidates(layout: Any, cls: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Candidate positions (m, 2) in front of the class's landmarks and the points they look at (m, 2)."""
    kind = LANDMARKS[cls]
    boxes = [b for b in layout.boxes if b.kind == kind]
    if not boxes:
        return None
    centers = np.array([b.center[:2] for b in boxes], dtype=np.float64)
    boxes = [b for b, here in zip(boxes, visual_contexts(layout, centers) == cls, strict=True) if here]
    if not boxes:
        return None
    centers = np.array([b.center[:2] for b in boxes], dtype=np.float64)
    yaws = np.array([b.yaw for b in boxes])
    depth = np.array([b.size[1] / 2 for b in boxes])
    pick = rng.integers(len(boxes), size=CANDIDATES)
    # Objects face yaw - pi/2 (their width runs along yaw): the normal points into the room.
    normal = np.stack([np.cos(yaws[pick] - np.pi / 2), np.sin(yaws[pick] - np.pi / 2)], axis=1)
    tangent = np.stack([np.cos(yaws[pick]), np.sin(yaws[pick])], axis=1)
    distance = depth[pick] + rng.uniform(*LANDMARK_DISTANCE, CANDIDATES)
    lateral = rng.uniform(-LANDMARK_LATERAL, LANDMARK_LATERAL, CANDIDATES)
    positions = centers[pick] + normal * distance[:, None] + tangent * lateral[:, None]
    return positions, centers[pick]


def _room_candidates(layout: Any, cls: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Candidate positions (m, 2) in the class's regions and look-at points (m, 2).

    Hallways look along the region's long axis (either way); other rooms at a random point of the
    region at least :data:`MIN_LOOK_DISTANCE` away.
    """
    polygons = [r.polygon for r in layout.regions if r.context.value == cls]
    if not polygons:
        return None
    hallway = cls == Context.HALLWAY.value
    positions = _points_in_regions(polygons, rng, CANDIDATES, across=0.5 if hallway else 1.0)
    if hallway:
        ext = np.array([p.max(axis=0) - p.min(axis=0) for p in polygons])
        along_x = ext[:, 0] >= ext[:, 1]
        # Axis of the region each candidate falls in (the first hallway polygon containing it).
        inside = np.stack([points_in_polygon(positions, p) for p in polygons], axis=1)
        owner = np.argmax(inside, axis=1)
        axis = np.where(along_x[owner][:, None], [[1.0, 0.0]], [[0.0, 1.0]])
        sign = np.where(rng.random(CANDIDATES) < 0.5, -1.0, 1.0)[:, None]
        # Keep views down the corridor: the point LOOK_AHEAD metres ahead must still be in a hallway.
        ahead = positions + LOOK_AHEAD * sign * axis
        down = visual_contexts(layout, ahead) == cls
        return positions[down], (positions + 5.0 * sign * axis)[down]
    targets = _points_in_regions(polygons, rng, CANDIDATES)
    far = np.linalg.norm(targets - positions, axis=1) >= MIN_LOOK_DISTANCE
    return positions[far], targets[far]


def _route_candidates(layout: Any, cls: str, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Candidate positions (m, 2) anywhere in the class's regions, each looking a random way (look-at (m, 2)).

    Only candidates with :data:`ROUTE_FREE_AHEAD` of free floor ahead (no obstacle face crossed) are kept.
    """
    polygons = [r.polygon for r in layout.regions if r.context.value == cls]
    if not polygons:
        return None
    positions = _points_in_regions(polygons, rng, CANDIDATES)
    heading = rng.uniform(-np.pi, np.pi, CANDIDATES)
    direction = np.stack([np.cos(heading), np.sin(heading)], axis=1)
    ahead = positions + ROUTE_FREE_AHEAD * direction
    segments = np.asarray(layout.obstacle_segments(), dtype=np.float64).reshape(-1, 2, 2)
    free = ~np.any(segments_intersect(positions[:, None], ahead[:, None], segments[None, :, 0], segments[None, :, 1]),
                   axis=1) if len(segments) else np.ones(CANDIDATES, dtype=bool)
    return positions[free], (positions + 5.0 * direction)[free]


def sample_poses(layout: Any, cls: str, people_xy: np.ndarray, rng: np.random.Generator, n: int,
                 view: str = "landmark") -> np.ndarray:
    """Up to ``n`` camera poses (k, 3) = (x [m], y [m], yaw [rad]) of class ``cls`` in ``layout``.

    ``view="landmark"``: candidates from :func:`_landmark_candidates` (galleries, vending areas) or
    :func:`_room_candidates` (hallways, other rooms); ``view="route"``: from :func:`_route_candidates`.
    Those whose visual context is ``cls`` and that keep the clearances are kept; yaw = bearing to the
    look-at point + U(-20, 20) deg.
    """
    if view not in VIEWS:
        raise ValueError(f"view must be one of {list(VIEWS)}, got {view!r}")
    if view == "route":
        make = _route_candidates
    else:
        make = _landmark_candidates if cls in LANDMARKS else _room_candidates
    found = make(layout, cls, rng)
    if found is None:
        return np.zeros((0, 3))
    positions, targets = found
    ok = (visual_contexts(layout, positions) == cls) & _clear(layout, positions, people_xy)
    if cls in LANDMARKS and view == "landmark" and len(people_xy):
        ok &= _sight_clear(positions, targets, people_xy)
    positions, targets = positions[ok][:n], targets[ok][:n]
    d = targets - positions
    jitter = HALLWAY_YAW_JITTER if view == "landmark" and cls == Context.HALLWAY.value else YAW_JITTER
    yaw = np.arctan2(d[:, 1], d[:, 0]) + rng.uniform(-jitter, jitter, len(positions))
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
    return np.concatenate([positions, yaw[:, None]], axis=1)


# ----------------------------------------------------------------------------- generation
def scenario_overrides(split: str, size: int) -> dict[str, Any]:
    """The ``scenario_overrides`` of every env of a split: camera size and jitter, shifted appearance."""
    overrides: dict[str, Any] = {"sensors": {"camera": {"width": int(size), "height": int(size), **CAMERA_JITTER}}}
    if split == "shifted":
        overrides["appearance"] = dict(SHIFTED_APPEARANCE)
    return overrides


def _render(env: Any, poses: np.ndarray, rng: np.random.Generator,
            content: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Render ``poses``, each with its own camera height and pitch.

    ``content`` is the world's :func:`_content_table` (body id -> content column).

    Returns:
        Images (k, S, S, 3) uint8 and the share of each image's pixels (k, 3) covered by artworks,
        vending machines and room furniture (columns as :data:`CONTENT_INDEX`).
    """
    world, cam = env.world, env.scenario.sensors.camera
    images, shares = [], []
    for pose in poses:  # one render call per pose: PyBullet renders one view at a time
        world.camera_height = cam.mount_height + rng.uniform(-1, 1) * cam.mount_height_jitter
        world.camera_pitch = np.radians(cam.pitch + rng.uniform(-1, 1) * cam.pitch_jitter)
        world.set_robot_pose(pose)
        rgb, seg = world.camera_image(pose, segmentation=True)
        ids = seg[(seg >= 0) & (seg < len(content))]
        shares.append(np.bincount(content[ids] + 1, minlength=CONTENTS + 1)[1:] / seg.size)
        images.append(rgb)
    if not images:
        return np.zeros((0, cam.height, cam.width, 3), np.uint8), np.zeros((0, CONTENTS))
    return np.stack(images), np.asarray(shares, dtype=np.float64)


def _content_table(layout: Any, world: Any) -> np.ndarray:
    """Body id -> content column (0 artwork, 1 vending machine, 2 room furniture, -1 none) of a built world."""
    n = int(max(len(world.body_class), world.box_body_ids.max(initial=-1) + 1))
    table = np.full(n, -1, dtype=np.int64)
    for body, box in zip(world.box_body_ids, layout.boxes, strict=True):
        if box.kind in LANDMARKS.values():
            table[body] = DETECTION_CLASSES.index(box.kind)
        elif box.kind == "furniture" and box.name not in NOT_ROOM_FURNITURE:
            table[body] = CONTENT_INDEX["other"]
    return table


def shows_class(cls: str, content_shares: np.ndarray) -> np.ndarray:
    """Bool (k,): the visible-label rule for images of ``cls`` with content pixel shares (k, 3).

    An image shows ``cls`` when its own content (none for a hallway) covers at least
    :data:`MIN_VISIBLE_FRACTION` (per class) of the pixels and no other class's content more than
    :data:`MAX_FOREIGN_FRACTION`. The gap between the two keeps out the views whose label a person could
    not tell either (a far machine the size of a cupboard, a chair at the edge of a gallery view).
    """
    shares = np.asarray(content_shares, dtype=np.float64).reshape(-1, CONTENTS)
    own = CONTENT_INDEX.get(cls)
    others = [k for k in range(CONTENTS) if k != own]
    ok = ~(shares[:, others] > MAX_FOREIGN_FRACTION).any(axis=1)
    return ok & (shares[:, own] >= MIN_VISIBLE_FRACTION[cls]) if own is not None else ok


def _route_start(quota: int) -> int:
    """Index of the first route view in a quota: landmark views first, then floor(ROUTE_SHARE * quota) route views."""
    return quota - int(np.floor(ROUTE_SHARE * quota))


def _view_of(done: int, quota: int) -> str:
    """View kind of the next image of a class quota after ``done`` images."""
    return "route" if done >= _route_start(quota) else "landmark"


def generate_images(split: str, per_class: int, size: int = 64, seed: int = 0, poses_per_reset: int = 4,
                    progress: bool = False) -> ImageDataset:
    """Render ``per_class`` images of each visual context for ``split`` (see module docstring).

    Args:
        split: One of :data:`SPLITS`.
        per_class: Images per class (>= 1).
        size: Square image side [px] (>= 8).
        seed: Dataset seed in [0, 999]; with ``split`` it fixes every reset seed.
        poses_per_reset: Most images of one class taken from one reset (world) of a scenario.
        progress: Show a tqdm bar (stderr).

    Returns:
        The dataset, with its manifest filled in.

    Raises:
        ValueError: For a bad split, seed, size or count, or when a scenario stops yielding poses.
    """
    _check_split_seed(split, seed)
    if size < 8 or poses_per_reset < 1:
        raise ValueError(f"size must be >= 8 and poses_per_reset >= 1, got {size}, {poses_per_reset}")
    quotas = source_quotas(per_class)
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    source_counts: dict[str, dict[str, int]] = {}
    seeds_used: list[int] = []
    views = dict.fromkeys(VIEWS, 0)
    bar = tqdm(total=per_class * len(CLASS_NAMES), desc=f"images {split}", unit="img", disable=not progress)
    overrides = scenario_overrides(split, size)
    for scenario, quota in quotas.items():
        src = SOURCE_SCENARIOS.index(scenario)
        env = SocialNavEnv(scenario, observe=["velocity"], scenario_overrides=overrides)
        try:
            remaining = dict(quota)
            for k in range(RESETS_PER_SOURCE):
                if not any(remaining.values()):
                    break
                if k >= 50 * max(1, sum(quota.values())):
                    raise ValueError(f"scenario {scenario!r} yields too few poses for {remaining}")
                rs = reset_seed(split, seed, src, k)
                env.reset(seed=rs)
                seeds_used.append(rs)
                rng = np.random.default_rng((rs, GENERATOR_VERSION))
                people = env.crowd.positions[np.asarray(env.crowd.active, dtype=bool)]
                content = _content_table(env.layout, env.world)  # once per world, for every class
                for cls in CLASS_NAMES:
                    want = min(remaining.get(cls, 0), poses_per_reset)
                    if want == 0:
                        continue
                    done = quota[cls] - remaining[cls]
                    view = _view_of(done, quota[cls])
                    if view == "landmark":  # do not run past the switch to route views
                        want = min(want, _route_start(quota[cls]) - done)
                    drawn = want * (ROUTE_OVERSAMPLE if view == "route" else LANDMARK_OVERSAMPLE)
                    poses = sample_poses(env.layout, cls, people, rng, drawn, view=view)
                    labels = np.array([CLASS_NAMES.index(env.layout.visual_context_at(q[:2]).value)
                                       for q in poses], dtype=np.int64)
                    if np.any(labels != CLASS_NAMES.index(cls)):
                        raise ValueError(f"pose sampler left the {cls} region in {scenario} (seed {rs})")
                    images, shares = _render(env, poses, rng, content)
                    keep = np.flatnonzero(shows_class(cls, shares))[:want]
                    parts.append((images[keep], labels[keep], np.full(len(keep), rs, np.int64),
                                  poses[keep].astype(np.float32), np.full(len(keep), src, np.int64)))
                    views[view] += len(keep)
                    remaining[cls] -= len(keep)
                    bar.update(len(keep))
        finally:
            env.close()
        source_counts[scenario] = dict(quota)
    bar.close()
    images, labels, seeds, poses, sources = (np.concatenate(x) for x in zip(*parts, strict=True))
    manifest = {
        "format": FORMAT,
        "generator_version": GENERATOR_VERSION,
        "split": split,
        "size": int(size),
        "seed": int(seed),
        "per_class": int(per_class),
        "classes": list(CLASS_NAMES),
        "counts": {c: int(np.sum(labels == i)) for i, c in enumerate(CLASS_NAMES)},
        "sources": list(SOURCE_SCENARIOS),
        "source_counts": source_counts,
        "seeds": {"min": int(min(seeds_used)), "max": int(max(seeds_used)), "resets": len(seeds_used)},
        "poses_per_reset": int(poses_per_reset),
        "views": views,
        "appearance": dict(SHIFTED_APPEARANCE) if split == "shifted" else {},
    }
    return ImageDataset(images, labels, seeds, poses, sources, manifest)


# ----------------------------------------------------------------------------- storage
def save_dataset(dataset: ImageDataset, folder: str | Path) -> Path:
    """Write ``images.npz`` and ``manifest.json`` into ``folder`` (created); returns the folder."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "images.npz", images=dataset.images, labels=dataset.labels, seeds=dataset.seeds,
                        poses=dataset.poses, sources=dataset.sources)
    (out / "manifest.json").write_text(json.dumps(dataset.manifest, indent=2) + "\n")
    return out


def load_dataset(folder: str | Path) -> ImageDataset:
    """Read a dataset folder written by :func:`save_dataset` and check it.

    Raises:
        FileNotFoundError: When the folder or its files are missing.
        ValueError: For a corrupt or inconsistent file (shapes, dtypes, labels out of range).
    """
    root = Path(folder)
    npz_path, manifest_path = root / "images.npz", root / "manifest.json"
    for path in (npz_path, manifest_path):
        if not path.is_file():
            raise FileNotFoundError(f"image dataset: {path} not found")
    try:
        manifest = json.loads(manifest_path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"image dataset: {manifest_path} is not valid JSON ({err})") from err
    if not isinstance(manifest, Mapping) or manifest.get("format") != FORMAT:
        raise ValueError(f"image dataset: {manifest_path} is not a {FORMAT!r} manifest")
    try:
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in ("images", "labels", "seeds", "poses", "sources")}
    except (OSError, ValueError, KeyError) as err:
        raise ValueError(f"image dataset: cannot read {npz_path} ({err})") from err
    return _validated(arrays, dict(manifest), npz_path)


def _validated(arrays: dict[str, np.ndarray], manifest: dict[str, Any], path: Path) -> ImageDataset:
    images, labels = arrays["images"], arrays["labels"]
    n = len(labels)
    if images.dtype != np.uint8 or images.ndim != 4 or images.shape[-1] != 3 or len(images) != n:
        raise ValueError(f"image dataset {path}: images must be uint8 (N, S, S, 3) with N = {n} labels, "
                         f"got {images.dtype} {images.shape}")
    if any(len(arrays[k]) != n for k in ("seeds", "poses", "sources")):
        raise ValueError(f"image dataset {path}: seeds / poses / sources must have {n} rows")
    classes = manifest.get("classes", list(CLASS_NAMES))
    if n and (labels.min() < 0 or labels.max() >= len(classes)):
        raise ValueError(f"image dataset {path}: labels must be in [0, {len(classes)}), "
                         f"got [{labels.min()}, {labels.max()}]")
    return ImageDataset(images, labels.astype(np.int64), arrays["seeds"].astype(np.int64),
                        arrays["poses"].astype(np.float32), arrays["sources"].astype(np.int64), manifest)
