"""Rendering the image dataset's views and the visible-label rule (docs/architecture.md, "Perception").

The envs of a split get the camera size and jitter and, for the shifted splits, appearance families
never used by train / val / test and (``shifted`` only) room proportions outside the training ranges
(:func:`scenario_overrides`, :mod:`usan_gym.datasets.image_shift`). Each view is rendered with its own
camera height and pitch (training: mount height +- 0.15 m, pitch +- 8 deg; ``shifted``: outside that)
after the robot body is moved to the pose, so the images look like the env's ``image`` observation
(:func:`render_poses`).

Every view then has to show its class (the visible-label rule, :func:`usan_gym.views.shows_class`, checked on the
segmentation buffer): a gallery / vending view keeps only when its own landmark covers at least
:data:`usan_gym.views.MIN_VISIBLE_FRACTION` of the image (5 % for an artwork, 8 % for a machine), an "other" view only
when room furniture (anything of kind ``furniture`` but picture frames and doors: kitchen, living and
dining pieces, lobby benches) covers 8 %, and no view shows a landmark or room furniture of another
class on more than :data:`usan_gym.views.MAX_FOREIGN_FRACTION` (a hallway shows neither). A bare wall is the same
picture in every room and would be label noise, as a photo of a kitchen that shows no kitchen would be.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usan_gym.datasets.image_shift import SHIFTED_LAYOUTS, SHIFTED_V1_APPEARANCE, camera_offsets
from usan_gym.views import CONTENTS, frame_shares

#: Appearance families of both shifted splits, disjoint from the scenario defaults.
SHIFTED_APPEARANCE: dict[str, Any] = SHIFTED_V1_APPEARANCE
#: The splits rendered under the unseen appearance.
SHIFTED_SPLITS: tuple[str, ...] = ("shifted", "shifted_v1")
#: Camera randomization applied to every scenario (pixel size is set per dataset).
CAMERA_JITTER: dict[str, float] = {"mount_height_jitter": 0.15, "pitch_jitter": 8.0}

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

    ``content`` is the world's :func:`usan_gym.views.content_table` (body id -> content column); ``shifted_camera``
    draws the camera offsets outside the training jitter
    (:func:`usan_gym.datasets.image_shift.camera_offsets`).

    Returns:
        Images (k, S, S, 3) uint8 and the share of each image's pixels (k, 3) covered by artworks,
        vending machines and room furniture (columns as :data:`usan_gym.views.CONTENT_INDEX`).
    """
    world, cam = env.world, env.scenario.sensors.camera
    images, shares = [], []
    heights, pitches = camera_offsets(rng, len(poses), shifted_camera, cam.mount_height_jitter, cam.pitch_jitter)
    for pose, dh, dp in zip(poses, heights, pitches, strict=True):  # PyBullet renders one view at a time
        world.camera_height = cam.mount_height + dh
        world.camera_pitch = np.radians(cam.pitch + dp)
        world.set_robot_pose(pose)
        rgb, seg = world.camera_image(pose, segmentation=True)
        shares.append(frame_shares(seg, content))
        images.append(rgb)
    if not images:
        return np.zeros((0, cam.height, cam.width, 3), np.uint8), np.zeros((0, CONTENTS))
    return np.stack(images), np.asarray(shares, dtype=np.float64)
