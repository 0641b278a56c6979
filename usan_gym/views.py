"""What a camera frame shows of its region: content shares and the visible-label rule.

The camera's segmentation buffer names the body behind each pixel; :func:`content_table` maps a built
world's bodies to the content that tells the visual contexts apart (artworks, vending machines, room
furniture) and :func:`frame_shares` counts a frame's pixels of each. The curated image datasets keep only
views that show their class (:func:`shows_class`, ``usan_gym.datasets.image_render``); the drive frames
and the drive measurement tell the frames that show their region from bare views (:func:`shows_region`).
A bare wall is the same picture in every room, as a photo of a kitchen that shows no kitchen would be.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from usan_gym.types import DETECTION_CLASSES, VISUAL_CONTEXTS

#: Class -> the box kind of its landmark (the content a landmark view faces).
LANDMARKS: dict[str, str] = {"art_gallery": "artwork", "vending_machine": "vending_machine"}
#: Class -> column of its defining content in the pixel shares of :func:`frame_shares`:
#: 0 artwork, 1 vending machine (the detection classes), 2 room furniture.
CONTENT_INDEX: dict[str, int] = {**{cls: DETECTION_CLASSES.index(kind) for cls, kind in LANDMARKS.items()},
                                 "other": 2}
CONTENTS = 3
#: Class -> share of the image pixels its own landmark / room furniture must cover. Artworks are flat
#: frames (a facing artwork covers 5-10 % at 1.2-4 m); a machine or room furniture must stand out as well.
MIN_VISIBLE_FRACTION: dict[str, float] = {"art_gallery": 0.05, "vending_machine": 0.08, "other": 0.08}
MAX_FOREIGN_FRACTION = 0.02  # share of the pixels another class's landmark / room furniture may cover
#: Share of a drive frame's pixels its region's own content must cover for the frame to show its region
#: (:func:`shows_region`): 41 pixels of a 64 x 64 frame, an artwork at the edge of the view or across the
#: room. The curated 5-8 % would call 98 % of a USAN gallery drive's frames bare, among them ones the CNN
#: reads surely; below 1 % a frame shows a few pixels of a frame's edge.
DRIVE_MIN_SHARE = 0.01
NOT_ROOM_FURNITURE: tuple[str, ...] = ("frame", "door")  # furniture-kind boxes that belong to any room


def frame_shares(segmentation: np.ndarray, content: np.ndarray) -> np.ndarray:
    """Share of an image's pixels (3,) covered by artworks, vending machines and room furniture.

    ``segmentation`` is the camera's body-id buffer (H, W); ``content`` the world's :func:`content_table`.
    """
    seg = np.asarray(segmentation)
    ids = seg[(seg >= 0) & (seg < len(content))]
    return np.bincount(content[ids] + 1, minlength=CONTENTS + 1)[1:] / seg.size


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


def shows_class(cls: str, content_shares: np.ndarray, min_share: float | None = None) -> np.ndarray:
    """Bool (k,): the visible-label rule for images of ``cls`` with content pixel shares (k, 3).

    An image shows ``cls`` when its own content (none for a hallway) covers at least
    :data:`MIN_VISIBLE_FRACTION` (per class) of the pixels and no other class's content more than
    :data:`MAX_FOREIGN_FRACTION`. The gap between the two keeps out the views whose label a person could
    not tell either (a far machine the size of a cupboard, a chair at the edge of a gallery view).
    ``min_share`` replaces the per-class share a view's own content must cover.
    """
    shares = np.asarray(content_shares, dtype=np.float64).reshape(-1, CONTENTS)
    own = CONTENT_INDEX.get(cls)
    others = [k for k in range(CONTENTS) if k != own]
    ok = ~(shares[:, others] > MAX_FOREIGN_FRACTION).any(axis=1)
    if own is None:
        return ok
    return ok & (shares[:, own] >= (MIN_VISIBLE_FRACTION[cls] if min_share is None else min_share))


def shows_region(labels: np.ndarray, shares: np.ndarray, classes: Sequence[str] | None = None,
                 min_share: float = DRIVE_MIN_SHARE) -> np.ndarray:
    """Bool (N,): the drive frame shows something of the region it was taken in (its label).

    A frame shows its region when it passes the visible-label rule of its label on its content shares
    (:func:`shows_class`), with ``min_share`` for the own content: a room's artwork, machine or furniture
    on ``min_share`` of the pixels and nothing of another class on more than :data:`MAX_FOREIGN_FRACTION`;
    a hallway view, nothing of a room. The other frames are bare views (a wall, a doorway, a person): in
    one room env they look the same whatever the room's context.

    Args:
        labels: Class indices (N,) into ``classes``.
        shares: Content shares (N, 3) (:func:`frame_shares`).
        classes: Class names, index = label (default: the visual contexts, the CNN's classes).
        min_share: Share of the pixels the region's own content must cover.
    """
    names = tuple(c.value for c in VISUAL_CONTEXTS) if classes is None else tuple(classes)
    y = np.asarray(labels, dtype=np.int64)
    shares = np.asarray(shares, dtype=np.float64).reshape(-1, CONTENTS)
    shows = np.zeros(len(y), dtype=bool)
    for k, cls in enumerate(names):  # one rule per class, all its frames at once
        rows = y == k
        shows[rows] = shows_class(cls, shares[rows], min_share)
    return shows


def uninformative_frames(labels: np.ndarray, shares: np.ndarray, episodes: np.ndarray,
                         classes: Sequence[str] | None = None, min_share: float = DRIVE_MIN_SHARE) -> np.ndarray:
    """Bool (N,): bare views (:func:`shows_region` false) of episodes that never leave their region.

    In a one-room env every room has the same walls and proportions, so a view that shows nothing of the
    room's content is the same picture whatever the room's context: its region label cannot be learned and
    only adds label noise. A building's bare view still shows the building (doorways, partitions, the next
    room), so episodes whose region changes keep theirs.

    Args:
        labels: Region indices (N,), frames of an episode contiguous.
        shares: Content shares (N, 3) (:func:`frame_shares`).
        episodes: An episode key per frame (N,), e.g. its reset seed.
        classes: Class names, index = label (default: the visual contexts).
        min_share: As :func:`shows_region`.
    """
    y, key = np.asarray(labels, dtype=np.int64), np.asarray(episodes)
    _, episode = np.unique(key, return_inverse=True)
    lo = np.full(episode.max(initial=-1) + 1, np.iinfo(np.int64).max)
    hi = np.full_like(lo, np.iinfo(np.int64).min)
    np.minimum.at(lo, episode, y)
    np.maximum.at(hi, episode, y)
    one_region = (lo == hi)[episode]
    return one_region & ~shows_region(y, shares, classes, min_share)
