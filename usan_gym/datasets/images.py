"""Rendered robot-camera images of the four visual contexts, for the context CNN (docs/architecture.md, "Perception").

Images come from the simulator itself: :class:`usan_gym.envs.social_nav_env.SocialNavEnv` builds a
randomized world per reset (layout, textures, colours, lighting, people), and the camera is then put
at random poses inside a region of the wanted class (:mod:`usan_gym.datasets.image_poses`): half of
every class's images (:data:`ROUTE_SHARE`) face the class's landmark or down its room (*landmark
views*), the other half are *route views*, what the robot's camera sees while it drives through the
room. Every view has to show its class on the segmentation buffer (the visible-label rule,
:mod:`usan_gym.datasets.image_render`), else it is dropped and another pose is tried. The label is
``layout.visual_context_at(camera position)``, the env's own ground truth (groups and queues are
overlays: what a camera sees is the room).

Sources per class (scenario, share): the single-context scenario of the class, the queue task for
variety (queue rooms are vending areas), and the ``multi_context`` building (its corridor, gallery,
lobby, vending area and kitchen), see :data:`SOURCES`. The group task's lobby is no source (its few
benches rarely cover 8 % of a view: 2-6 % of its poses passed); the building's lobby, with its group,
is.

Splits come from disjoint seed ranges inside the data seed set (:data:`usan_gym.seeds.DATA`, disjoint
from development and evaluation seeds): reset seed = ``DATA.start + SPLIT_INDEX * 10**9 + seed * 10**6 +
source * 10**5 + k`` (``seed`` in [0, 999], at most 10**5 resets per source; every seed is checked by
:func:`usan_gym.seeds.check_not_evaluation`), and the pose generator of each reset is seeded from
``(reset seed, GENERATOR_VERSION)``, so an image follows from its reset seed alone and the same
arguments give the same dataset. The ``shifted_v1`` split overrides the appearance with families never
used by train / val / test (:data:`usan_gym.datasets.image_render.SHIFTED_APPEARANCE`); ``shifted`` adds
unseen artwork styles and machine liveries, room proportions outside the training ranges and camera
heights / pitches outside the training jitter (:mod:`usan_gym.datasets.image_shift`); the others keep
the scenario defaults (textures stripes / checker / noise / blobs / gradient, palettes warm / cool /
neutral).

:func:`generate_images` renders the dataset an :class:`ImageDatasetConfig` describes; the format on
disk (:func:`usan_gym.datasets.image_store.save_dataset` / ``load_dataset``) is numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from usan_gym.datasets.image_poses import VIEWS, sample_poses
from usan_gym.datasets.image_render import SHIFTED_APPEARANCE, SHIFTED_SPLITS, render_poses, scenario_overrides
from usan_gym.datasets.image_shift import SHIFTED_CAMERA, SHIFTED_LAYOUTS, TRAIN_LANDMARK_STYLES, restyle_landmarks
from usan_gym.datasets.image_store import ARRAYS, CLASS_NAMES, FORMAT, ImageDataset
from usan_gym.envs.social_nav_env import SocialNavEnv
from usan_gym.seeds import DATA, check_not_evaluation
from usan_gym.views import content_table, shows_class

#: 8: the scenes of the final round (walkers in every room, people who react, realistic detections) change the renders.
#: 9: every reset of an env renders its own textures (up to 8, a reused env showed an earlier world's textures).
GENERATOR_VERSION = 9
SPLITS: tuple[str, ...] = ("train", "val", "test", "shifted", "shifted_v1")
SPLIT_STRIDE = 10**9  # reset seeds of one split
MAX_SEED = 999
RESETS_PER_SOURCE = 10**5

#: Class -> ((scenario, share of that class's images), ...); the shares of a class sum to 1.
SOURCES: dict[str, tuple[tuple[str, float], ...]] = {
    "art_gallery": (("art_gallery", 0.7), ("multi_context", 0.3)),
    "hallway": (("hallway", 0.7), ("multi_context", 0.3)),
    "other": (("other", 0.7), ("multi_context", 0.3)),
    "vending_machine": (("vending_machine", 0.5), ("join_queue", 0.2), ("multi_context", 0.3)),
}
SOURCE_SCENARIOS: tuple[str, ...] = ("hallway", "art_gallery", "vending_machine", "other", "join_group",
                                     "join_queue", "multi_context")

ROUTE_SHARE = 0.5  # share of the images that are route views
# Poses rendered per wanted image (the visible-label rule rejects some, route views more often).
ROUTE_OVERSAMPLE = 4
LANDMARK_OVERSAMPLE = 2
#: A source that needs more resets than this many per wanted image is an error (it yields too few poses).
MAX_RESETS_PER_IMAGE = 50


# ----------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class ImageDatasetConfig:
    """What to render (the arguments of ``usan-gym dataset images``).

    Attributes:
        split: One of :data:`SPLITS`.
        per_class: Images per class (>= 1).
        size: Square image side [px] (>= 8).
        seed: Dataset seed in [0, 999]; with ``split`` it fixes every reset seed.
        poses_per_reset: Most images of one class taken from one reset (world) of a scenario (>= 1).
        landmark_restyle: Share of a training split's worlds whose artworks and machines are repainted with
            the training wall / floor styles (:data:`usan_gym.datasets.image_shift.TRAIN_LANDMARK_STYLES`,
            never the shifted split's), so that a landmark is learned by its shape; 0 for the other splits.

    Raises:
        ValueError: For a bad split, seed, size, count or share.
    """

    split: str
    per_class: int
    size: int = 64
    seed: int = 0
    poses_per_reset: int = 4
    landmark_restyle: float = 0.0

    def __post_init__(self) -> None:
        _check_split_seed(self.split, self.seed)
        if not 0.0 <= self.landmark_restyle <= 1.0 or (self.landmark_restyle > 0 and self.split != "train"):
            raise ValueError(f"landmark_restyle must be in [0, 1] and only for the train split, got "
                             f"{self.landmark_restyle} for {self.split!r}")
        if self.size < 8 or self.poses_per_reset < 1:
            raise ValueError(f"size must be >= 8 and poses_per_reset >= 1, got {self.size}, {self.poses_per_reset}")
        _check_per_class(self.per_class)


# ----------------------------------------------------------------------------- seeds and quotas
def reset_seed(split: str, seed: int, source: int, k: int) -> int:
    """The env reset seed of the ``k``-th reset of ``source`` in ``split`` (disjoint across splits).

    Formula: ``DATA.start + SPLITS.index(split) * 10**9 + seed * 10**6 + source * 10**5 + k``, a data seed
    (:data:`usan_gym.seeds.DATA`), never a development or evaluation seed.
    """
    _check_split_seed(split, seed)
    if not 0 <= k < RESETS_PER_SOURCE:
        raise ValueError(f"reset index must be in [0, {RESETS_PER_SOURCE}), got {k}")
    value = DATA.seed(SPLITS.index(split) * SPLIT_STRIDE + seed * 10**6 + source * RESETS_PER_SOURCE + k)
    check_not_evaluation(value, f"image dataset split {split!r}")
    return value


def _check_split_seed(split: str, seed: int) -> None:
    if split not in SPLITS:
        raise ValueError(f"split must be one of {list(SPLITS)}, got {split!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"seed must be in [0, {MAX_SEED}] (keeps the splits' seed ranges disjoint), got {seed}")


def _check_per_class(per_class: int) -> None:
    if per_class < 1:
        raise ValueError(f"per_class must be at least 1, got {per_class}")


def source_quotas(per_class: int) -> dict[str, dict[str, int]]:
    """Images wanted from each scenario for each class: scenario -> class -> count.

    Each class's ``per_class`` images are split by the shares of :data:`SOURCES` (floor), the
    remainder going to the class's first source.
    """
    _check_per_class(per_class)
    quotas: dict[str, dict[str, int]] = {s: {} for s in SOURCE_SCENARIOS}
    for cls, shares in SOURCES.items():
        counts = [int(np.floor(per_class * share)) for _, share in shares]
        counts[0] += per_class - sum(counts)
        for (scenario, _), n in zip(shares, counts, strict=True):
            if n > 0:
                quotas[scenario][cls] = n
    return {s: q for s, q in quotas.items() if q}


def _route_start(quota: int) -> int:
    """Index of the first route view in a quota: landmark views first, then floor(ROUTE_SHARE * quota) route views."""
    return quota - int(np.floor(ROUTE_SHARE * quota))


def _view_of(done: int, quota: int) -> str:
    """View kind of the next image of a class quota after ``done`` images."""
    return "route" if done >= _route_start(quota) else "landmark"


# ----------------------------------------------------------------------------- generation
@dataclass
class _Collected:
    """The images rendered so far (one part per class and world) and what the manifest counts."""

    bar: Any
    parts: list[ImageDataset] = field(default_factory=list)
    seeds_used: list[int] = field(default_factory=list)
    views: dict[str, int] = field(default_factory=lambda: dict.fromkeys(VIEWS, 0))

    def add(self, part: ImageDataset, view: str) -> None:
        """Keep one part, count its images as ``view`` views and advance the progress bar."""
        self.parts.append(part)
        self.views[view] += len(part)
        self.bar.update(len(part))


@dataclass(frozen=True)
class _World:
    """One reset world of a source scenario and what every class's views in it share."""

    env: Any
    scenario: str
    source: int
    reset_seed: int
    rng: np.random.Generator
    people: np.ndarray
    content: np.ndarray
    shifted: bool = False

    @classmethod
    def reset(cls, env: Any, scenario: str, source: int, seed: int, shifted: bool = False,
              landmark_restyle: float = 0.0) -> _World:
        """Reset ``env`` with ``seed``; the pose generator is seeded from (seed, GENERATOR_VERSION).

        ``shifted``: repaint the landmarks in unseen styles (:func:`restyle_landmarks`, from the same
        generator) and draw the camera outside the training jitter; ``landmark_restyle``: the share of
        worlds whose landmarks are repainted in training styles (the draw is skipped at 0, so datasets
        without it keep their bytes).
        """
        env.reset(seed=seed)
        rng = np.random.default_rng((seed, GENERATOR_VERSION))
        if shifted:
            restyle_landmarks(env, rng)
        elif landmark_restyle > 0 and rng.random() < landmark_restyle:
            restyle_landmarks(env, rng, styles=TRAIN_LANDMARK_STYLES)
        people = env.crowd.positions[np.asarray(env.crowd.active, dtype=bool)]
        return cls(env, scenario, source, seed, rng, people, content_table(env.layout, env.world), shifted)


def generate_images(config: ImageDatasetConfig, progress: bool = False) -> ImageDataset:
    """Render ``config.per_class`` images of each visual context for ``config.split`` (see module docstring).

    Args:
        config: What to render.
        progress: Show a tqdm bar (stderr).

    Returns:
        The dataset, with its manifest filled in.

    Raises:
        ValueError: When a scenario stops yielding poses.
    """
    quotas = source_quotas(config.per_class)
    with tqdm(total=config.per_class * len(CLASS_NAMES), desc=f"images {config.split}", unit="img",
              disable=not progress) as bar:
        collected = _Collected(bar)
        for scenario, quota in quotas.items():
            _collect_source(config, scenario, quota, scenario_overrides(config.split, config.size, scenario),
                            collected)
    images, labels, seeds, poses, sources = (np.concatenate([getattr(p, k) for p in collected.parts])
                                             for k in ARRAYS)
    return ImageDataset(images, labels, seeds, poses, sources, _manifest(config, labels, quotas, collected))


def _collect_source(config: ImageDatasetConfig, scenario: str, quota: dict[str, int], overrides: dict[str, Any],
                    collected: _Collected) -> None:
    """Render one scenario's quota (class -> images) from its resets k = 0, 1, ... until the quota is met."""
    source = SOURCE_SCENARIOS.index(scenario)
    env = SocialNavEnv(scenario, observe=["velocity"], scenario_overrides=overrides)
    try:
        remaining = dict(quota)
        for k in range(RESETS_PER_SOURCE):
            if not any(remaining.values()):
                break
            if k >= MAX_RESETS_PER_IMAGE * max(1, sum(quota.values())):
                raise ValueError(f"scenario {scenario!r} yields too few poses for {remaining}")
            world = _World.reset(env, scenario, source, reset_seed(config.split, config.seed, source, k),
                                 shifted=config.split == "shifted", landmark_restyle=config.landmark_restyle)
            collected.seeds_used.append(world.reset_seed)
            _collect_world(world, quota, remaining, config.poses_per_reset, collected)
    finally:
        env.close()


def _collect_world(world: _World, quota: dict[str, int], remaining: dict[str, int], poses_per_reset: int,
                   collected: _Collected) -> None:
    """Render up to ``poses_per_reset`` images of each class still wanted (``remaining``, updated) in one world.

    A quota's landmark views come first, then its route views (:func:`_view_of`).
    """
    for cls in CLASS_NAMES:
        want = min(remaining.get(cls, 0), poses_per_reset)
        if want == 0:
            continue
        done = quota[cls] - remaining[cls]
        view = _view_of(done, quota[cls])
        if view == "landmark":  # do not run past the switch to route views
            want = min(want, _route_start(quota[cls]) - done)
        part = _render_class(world, cls, view, want)
        collected.add(part, view)
        remaining[cls] -= len(part)


def _render_class(world: _World, cls: str, view: str, want: int) -> ImageDataset:
    """Up to ``want`` images of ``cls`` (``view`` views) that pass the visible-label rule, from one world.

    Draws an oversampled set of poses, checks that each one's label (the env's own ground truth) is
    ``cls``, renders them all and keeps the first ``want`` that show their class.

    Raises:
        ValueError: When a pose lies outside the class's region (a pose sampler bug).
    """
    env = world.env
    drawn = want * (ROUTE_OVERSAMPLE if view == "route" else LANDMARK_OVERSAMPLE)
    poses = sample_poses(env.layout, cls, world.people, world.rng, drawn, view=view)
    # The label's definition, one point at a time (sample_poses kept them by its vectorized copy).
    labels = np.array([CLASS_NAMES.index(env.layout.visual_context_at(q[:2]).value) for q in poses], dtype=np.int64)
    if np.any(labels != CLASS_NAMES.index(cls)):
        raise ValueError(f"pose sampler left the {cls} region in {world.scenario} (seed {world.reset_seed})")
    images, shares = render_poses(env, poses, world.rng, world.content, shifted_camera=world.shifted)
    keep = np.flatnonzero(shows_class(cls, shares))[:want]
    return ImageDataset(images[keep], labels[keep], np.full(len(keep), world.reset_seed, np.int64),
                        poses[keep].astype(np.float32), np.full(len(keep), world.source, np.int64))


def _manifest(config: ImageDatasetConfig, labels: np.ndarray, quotas: dict[str, dict[str, int]],
              collected: _Collected) -> dict[str, Any]:
    """The manifest of a generated dataset (fields: :mod:`usan_gym.datasets.image_store`)."""
    seeds = collected.seeds_used
    return {
        "format": FORMAT,
        "generator_version": GENERATOR_VERSION,
        "split": config.split,
        "size": int(config.size),
        "seed": int(config.seed),
        "per_class": int(config.per_class),
        "classes": list(CLASS_NAMES),
        "counts": {c: int(np.sum(labels == i)) for i, c in enumerate(CLASS_NAMES)},
        "sources": list(SOURCE_SCENARIOS),
        "source_counts": {scenario: dict(quota) for scenario, quota in quotas.items()},
        "seeds": {"min": int(min(seeds)), "max": int(max(seeds)), "resets": len(seeds)},
        "poses_per_reset": int(config.poses_per_reset),
        "landmark_restyle": float(config.landmark_restyle),
        "views": collected.views,
        "appearance": dict(SHIFTED_APPEARANCE) if config.split in SHIFTED_SPLITS else {},
        "shift": _shift_manifest(config.split),
    }


def _shift_manifest(split: str) -> dict[str, Any]:
    """What the ``shifted`` split changes beyond the appearance ({} for the other splits)."""
    if split != "shifted":
        return {}
    return {"landmarks": "restyled (usan_gym.datasets.image_shift)", "layouts": SHIFTED_LAYOUTS,
            "camera": {k: list(v) for k, v in SHIFTED_CAMERA.items()}}
