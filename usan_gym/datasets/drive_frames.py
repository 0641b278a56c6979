"""Drive frames: what the robot's camera sees while agents drive, labelled with the region's context.

The curated image splits (:mod:`usan_gym.datasets.images`) keep only views that show their class's
landmark; on a real drive most frames show a bare wall, a doorway or a room from its side. This source
records those frames (docs/architecture.md, "Perception"): every ``frame_every`` control steps of an
episode driven by one of :data:`DRIVERS` (the fast goal-seeker, which drives blind at the goal; the DWA
planner; the USAN agent) in one of :data:`DRIVE_ENVS`, the camera ``image`` and its label
``info["visual_context"]`` (the region the robot stands in, the env's own ground truth).

Worlds come from the data seed set: reset seed = ``DATA.start + DRIVE_BLOCK + seed * 10**6 + driver *
10**5 + env * 10**4 + episode`` (:data:`usan_gym.seeds.DATA`; every seed is checked by
:func:`usan_gym.seeds.check_not_evaluation`), so the image splits (below ``DATA.start + 5 * 10**9``)
and the drive frames never share a world, and two dataset seeds (e.g. 0 for training, 1 for the filter's
confusion) never do either. The dataset is an :class:`usan_gym.datasets.image_store.ImageDataset`
(``split`` "drive"; ``poses`` the robot's pose, ``sources`` an index into the manifest's
``"driver@env"`` names; ``shares`` what each frame shows of artworks, vending machines and room
furniture; ``gaps`` each frame's doorway gap, which the context filter's transitions follow), so
``train-context`` reads it beside the curated splits. Frames keep their order within an
episode (a filter can be replayed on them).

A drive frame's label is the region it was taken in, whatever the view shows: most frames of a room show
a bare wall, the same picture in every room env. The shares tell those frames apart
(:func:`usan_gym.views.shows_region`), and the drive measurement scores the CNN and the
filter on each kind.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import usan_gym  # noqa: F401 - registers the envs
from usan_gym.datasets.image_store import CLASS_NAMES, FORMAT, ImageDataset
from usan_gym.experiments.perception import DRIVERS, drive_episode, make_driver
from usan_gym.seeds import DATA, check_not_evaluation

#: 2: every episode renders its own textures (version 1 showed the first episode's on later ones).
#: 3: each frame's content shares (what it shows of its region) are stored beside its label.
#: 4: each frame's doorway gap (the laser's, what the context filter's transitions follow) is stored too.
DRIVE_VERSION = 4
DRIVE_ENVS: tuple[str, ...] = ("usan/Hallway-v0", "usan/ArtGallery-v0", "usan/VendingMachine-v0", "usan/Other-v0",
                               "usan/MultiContext-v0", "usan/JoinQueue-v0")
DRIVE_BLOCK = 9 * 10**9  # offset of the drive worlds inside DATA (the image splits use [0, 5 * 10**9))
MAX_SEED = 999
MAX_EPISODES = 10**4  # per driver and env


@dataclass(frozen=True)
class DriveFramesConfig:
    """What to record (the arguments of ``usan-gym dataset drive-frames``).

    Attributes:
        episodes: Episodes per (driver, env) pair, a dict driver -> count (>= 0 each).
        envs: Env ids driven (each in :data:`DRIVE_ENVS`).
        seed: Dataset seed in [0, 999]; it fixes every reset seed.
        frame_every: Record one frame every N control steps (>= 1; the agent runs its CNN every 2).
        max_steps: Most control steps per episode (>= 1; an episode that runs longer is cut).
        size: Camera side [px] (>= 8).

    Raises:
        ValueError: For an unknown driver or env, a bad seed or count.
    """

    episodes: dict[str, int]
    envs: tuple[str, ...] = DRIVE_ENVS
    seed: int = 0
    frame_every: int = 2
    max_steps: int = 400
    size: int = 64

    def __post_init__(self) -> None:
        bad = [d for d in self.episodes if d not in DRIVERS]
        if bad or any(int(n) < 0 or int(n) >= MAX_EPISODES for n in self.episodes.values()):
            raise ValueError(f"episodes must map drivers in {list(DRIVERS)} to counts in [0, {MAX_EPISODES}), "
                             f"got {self.episodes}")
        unknown = [e for e in self.envs if e not in DRIVE_ENVS]
        if unknown or not self.envs:
            raise ValueError(f"envs must be some of {list(DRIVE_ENVS)}, got {list(self.envs)}")
        if not 0 <= int(self.seed) <= MAX_SEED:
            raise ValueError(f"seed must be in [0, {MAX_SEED}], got {self.seed}")
        if self.frame_every < 1 or self.max_steps < 1 or self.size < 8:
            raise ValueError(f"frame_every and max_steps must be >= 1 and size >= 8, got {self.frame_every}, "
                             f"{self.max_steps}, {self.size}")


def drive_seed(seed: int, driver: str, env_id: str, episode: int) -> int:
    """The reset seed of one drive episode, a data seed (see the module docstring).

    Raises:
        ValueError: For an unknown driver or env, or an index out of its range.
    """
    if driver not in DRIVERS or env_id not in DRIVE_ENVS:
        raise ValueError(f"unknown driver {driver!r} or env {env_id!r}")
    if not 0 <= int(seed) <= MAX_SEED or not 0 <= int(episode) < MAX_EPISODES:
        raise ValueError(f"seed must be in [0, {MAX_SEED}] and episode in [0, {MAX_EPISODES}), got {seed}, {episode}")
    value = DATA.seed(DRIVE_BLOCK + int(seed) * 10**6 + DRIVERS.index(driver) * 10**5
                      + DRIVE_ENVS.index(env_id) * MAX_EPISODES + int(episode))
    check_not_evaluation(value, "drive frames")
    return value


def generate_drive_frames(config: DriveFramesConfig, progress: bool = False) -> ImageDataset:
    """Record the frames ``config`` describes (see the module docstring); the manifest lists every episode."""
    sources = [f"{d}@{e}" for d in DRIVERS for e in config.envs]
    parts: list[tuple[np.ndarray, ...]] = []
    episodes: list[dict[str, Any]] = []
    total = sum(config.episodes.values()) * len(config.envs)
    overrides = {"sensors": {"camera": {"width": int(config.size), "height": int(config.size)}}}
    with tqdm(total=total, desc="drive frames", unit="episode", disable=not progress) as bar:
        for env_id in config.envs:
            env = gym.make(env_id, scenario_overrides=overrides)
            try:
                for driver in DRIVERS:
                    for k in range(int(config.episodes.get(driver, 0))):
                        seed = drive_seed(config.seed, driver, env_id, k)
                        agent = make_driver(driver, env, seed)
                        drive = drive_episode(env, agent, seed, config.frame_every, config.max_steps)
                        n, source = len(drive.labels), sources.index(f"{driver}@{env_id}")
                        parts.append((drive.images, drive.labels, np.full(n, seed, np.int64), drive.poses,
                                      np.full(n, source, np.int64), drive.shares, drive.gaps))
                        episodes.append({"driver": driver, "env": env_id, "seed": seed, "frames": n})
                        bar.update(1)
            finally:
                env.close()
    if not parts:
        raise ValueError("no episodes to drive (every driver's count is 0)")
    images, labels, seeds, poses, src, shares, gaps = (np.concatenate([part[i] for part in parts]) for i in range(7))
    return ImageDataset(images, labels, seeds, poses, src, _manifest(config, labels, src, sources, episodes), shares,
                        gaps)


def _manifest(config: DriveFramesConfig, labels: np.ndarray, src: np.ndarray, sources: list[str],
              episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """The manifest of a drive-frame dataset (the image format's fields plus the drives)."""
    seeds = [e["seed"] for e in episodes]
    return {
        "format": FORMAT, "generator_version": f"drive-{DRIVE_VERSION}", "split": "drive",
        "size": int(config.size), "seed": int(config.seed), "classes": list(CLASS_NAMES),
        "counts": {c: int(np.sum(labels == i)) for i, c in enumerate(CLASS_NAMES)},
        "sources": sources, "source_counts": {s: int(np.sum(src == i)) for i, s in enumerate(sources)
                                              if np.any(src == i)},
        "seeds": {"min": int(min(seeds)), "max": int(max(seeds)), "resets": len(seeds)},
        "drivers": {d: int(n) for d, n in config.episodes.items()}, "envs": list(config.envs),
        "frame_every": int(config.frame_every), "max_steps": int(config.max_steps), "episodes": episodes,
        "appearance": {},
    }
