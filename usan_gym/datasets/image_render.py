"""Rendering the image dataset's views and the visible-label rule (docs/architecture.md, "Perception").

The envs of a split get the camera size and jitter and, for the shifted splits, appearance families
never used by train / val / test and (``shifted`` only) room proportions outside the training ranges
(:func:`scenario_overrides`, :mod:`usan_gym.datasets.image_shift`). Each view is rendered with its own
camera height and pitch (training: mount height +- 0.15 m, pitch +- 8 deg; ``shifted``: outside that)
after the robot body is moved to the pose, so the images look like the env's ``image`` observation
(:func:`render_poses`).

Every view then has to show its class (the visible-label rule, :func:`shows_class`, checked on the
segmentation buffer): a gallery / vending view keeps only when its own landmark covers at least
:data:`MIN_VISIBLE_FRACTION` of the image (5 % for an artwork, 8 % for a machine), an "other" view only
when room furniture (anything of kind ``furniture`` but picture frames and doors: kitchen, living and
dining pieces, lobby benches) covers 8 %, and no view shows a landmark or room furniture of another
class on more than :data:`MAX_FOREIGN_FRACTION` (a hallway shows neither). A bare wall is the same
picture in every room and would be label noise, as a photo of a kitchen that shows no kitchen would be.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usan_gym.datasets.image_poses import LANDMARKS
from usan_gym.datasets.image_shift import SHIFTED_LAYOUTS, SHIFTED_V1_APPEARANCE, camera_offsets
from usan_gym.types import DETECTION_CLASSES

#: Appearance families of both shifted splits, disjoint from the scenario defaults.
SHIFTED_APPEARANCE: dict[str, Any] = SHIFTED_V1_APPEARANCE
#: The splits rendered under the unseen appearance.
SHIFTED_SPLITS: tuple[str, ...] = ("shifted", "shifted_v1")
#: Camera randomization applied to every scenario (pixel size is set per dataset).
CAMERA_JITTER: dict[str, float] = {"mount_height_jitter": 0.15, "pitch_jitter": 8.0}

#: Class -> column of its defining content in the pixel shares of :func:`render_poses`:
#: 0 artwork, 1 vending machine (the detection classes), 2 room furniture.
CONTENT_INDEX: dict[str, int] = {**{cls: DETECTION_CLASSES.index(kind) for cls, kind in LANDMARKS.items()},
                                 "other": 2}
CONTENTS = 3
#: Class -> share of the image pixels its own landmark / room furniture must cover. Artworks are flat
#: frames (a facing artwork covers 5-10 % at 1.2-4 m); a machine or room furniture must stand out as well.
MIN_VISIBLE_FRACTION: dict[str, float] = {"art_gallery": 0.05, "vending_machine": 0.08, "other": 0.08}
MAX_FOREIGN_FRACTION = 0.02  # share of the pixels another class's landmark / room furniture may cover
NOT_ROOM_FURNITURE: tuple[str, ...] = ("frame", "door")  # furniture-kind boxes that belong to any room


def scenario_overrides(split: str, size: int, scenario: str | None = None) -> dict[str, Any]:
    """The ``scenario_overrides`` of a split's env of ``scenario``: camera size and jitter, shifted appearance.

    The ``shifted`` split also replaces the layout ranges of ``scenario`` by :data:`SHIFTED_LAYOUTS`'.
    """
    overrides: dict[str, Any] = {"sensors": {"camera": {"width": int(size), "height": int(size), **CAMERA_JITTER}}}
    if split in SHIFTED_SPLITS:
        overrides["appearance"] = dict(SHIFTED_APPEARANCE)
    if split == "shifted" and scenario in SHIFTED_LAYOUTS:
        overrides["layout"] = dict(SHIFTED_LAYOUTS[scenario])
    return overrides


def render_poses(env: Any, poses: np.ndarray, rng: np.random.Generator,
                 content: np.ndarray, shifted_camera: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Render ``poses`` (k, 3) in a reset env, each with its own camera height and pitch.

    ``content`` is the world's :func:`content_table` (body id -> content column); ``shifted_camera``
    draws the camera offsets outside the training jitter
    (:func:`usan_gym.datasets.image_shift.camera_offsets`).

    Returns:
        Images (k, S, S, 3) uint8 and the share of each image's pixels (k, 3) covered by artworks,
        vending machines and room furniture (columns as :data:`CONTENT_INDEX`).
    """
    world, cam = env.world, env.scenario.sensors.camera
    images, shares = [], []
    heights, pitches = camera_offsets(rng, len(poses), shifted_camera, cam.mount_height_jitter, cam.pitch_jitter)
    for pose, dh, dp in zip(poses, heights, pitches, strict=True):  # PyBullet renders one view at a time
        world.camera_height = cam.mount_height + dh
        world.camera_pitch = np.radians(cam.pitch + dp)
        world.set_robot_pose(pose)
        rgb, seg = world.camera_image(pose, segmentation=True)
        ids = seg[(seg >= 0) & (seg < len(content))]
        shares.append(np.bincount(content[ids] + 1, minlength=CONTENTS + 1)[1:] / seg.size)
        images.append(rgb)
    if not images:
        return np.zeros((0, cam.height, cam.width, 3), np.uint8), np.zeros((0, CONTENTS))
    return np.stack(images), np.asarray(shares, dtype=np.float64)


def content_table(layout: Any, world: Any) -> np.ndarray:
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
