"""Tests for envs/tracking.py: people tracker and segmentation detections."""

from __future__ import annotations

import numpy as np
import pytest

from usan_gym.envs.tracking import (
    MAX_TRACK_GAP,
    PeopleTracker,
    detection_scores,
    detections_from_segmentation,
    line_of_sight,
)
from usan_gym.geometry import column_to_bearing, segments_intersect
from usan_gym.scenario import DetectionConfig, TrackerConfig

EXACT = TrackerConfig(max_people=4, range_max=8.0, fov=270.0, position_noise_std=0.0,
                      velocity_noise_std=0.0, miss_prob=0.0)
NO_WALLS = np.zeros((0, 2, 2))
ORIGIN = np.array([0.0, 0.0, 0.0])


def make_tracker(
    config: TrackerConfig = EXACT, seed: int = 0, laser_fov_deg: float | None = None
) -> PeopleTracker:
    tracker = PeopleTracker(config, laser_fov_deg=laser_fov_deg)
    tracker.reset(np.random.default_rng(seed))
    return tracker


def observe(tracker, pose, positions, velocities=None, active=None, walls=NO_WALLS):
    positions = np.asarray(positions, dtype=float).reshape(-1, 2)
    if velocities is None:
        velocities = np.zeros_like(positions)
    if active is None:
        active = np.ones(len(positions), dtype=bool)
    return tracker.observe(np.asarray(pose, dtype=float), positions, np.asarray(velocities, dtype=float),
                           np.asarray(active, dtype=bool), walls)


# ----------------------------------------------------------------------------------- tracker


def test_robot_frame_exact():
    tracker = make_tracker()
    people, mask = observe(tracker, [1.0, 2.0, np.pi / 2], [[1.0, 4.0]], velocities=[[0.0, 1.0]])
    assert mask.tolist() == [1, 0, 0, 0]
    np.testing.assert_allclose(people[0], [2.0, 0.0, 1.0, 0.0, 1.0], atol=1e-6)
    assert np.all(people[1:] == 0)


def test_velocity_rotation_sideways():
    tracker = make_tracker()
    # robot faces +y; a person ahead walking in world +x moves to the robot's right (-y)
    people, _ = observe(tracker, [0.0, 0.0, np.pi / 2], [[0.0, 3.0]], velocities=[[0.5, 0.0]])
    np.testing.assert_allclose(people[0, :4], [3.0, 0.0, 0.0, -0.5], atol=1e-6)


def test_dtypes_and_shapes():
    people, mask = observe(make_tracker(), ORIGIN, [[1.0, 0.0]])
    assert people.shape == (4, 5) and people.dtype == np.float32
    assert mask.shape == (4,) and mask.dtype == np.int8


def test_field_of_view():
    tracker = make_tracker(TrackerConfig(**{**EXACT.__dict__, "fov": 90.0}))
    # bearings: 0, 40 deg (in), 50 deg (out), 180 deg (behind)
    pos = [[2.0, 0.0], [3 * np.cos(np.radians(40)), 3 * np.sin(np.radians(40))],
           [2 * np.cos(np.radians(50)), 2 * np.sin(np.radians(50))], [-2.0, 0.0]]
    people, mask = observe(tracker, ORIGIN, pos)
    assert mask.sum() == 2
    np.testing.assert_allclose(people[:2, :2], np.asarray(pos[:2]), atol=1e-6)


def test_laser_fov_limits_tracker_fov():
    tracker = make_tracker(laser_fov_deg=60.0)  # config says 270, the laser only 60
    _, mask = observe(tracker, ORIGIN, [[2.0, 0.0], [2.0, 2.0]])  # 0 deg in, 45 deg out
    assert mask.sum() == 1


def test_range_and_inactive():
    people, mask = observe(make_tracker(), ORIGIN, [[7.9, 0.0], [8.1, 0.0], [1.0, 0.0]],
                           active=[True, True, False])
    assert mask.sum() == 1
    assert people[0, 0] == pytest.approx(7.9)


def test_wall_occludes():
    walls = np.array([[[2.0, -1.0], [2.0, 1.0]]])  # wall across x = 2 for |y| <= 1
    people, mask = observe(make_tracker(), ORIGIN, [[3.0, 0.0], [1.5, 0.0], [3.0, 3.0]], walls=walls)
    assert mask.sum() == 2
    np.testing.assert_allclose(people[:2, :2], [[1.5, 0.0], [3.0, 3.0]], atol=1e-6)


def test_line_of_sight_broadcast():
    walls = np.array([[[1.0, -1.0], [1.0, 1.0]], [[-1.0, 5.0], [1.0, 5.0]]])
    clear = line_of_sight(np.zeros(2), np.array([[2.0, 0.0], [0.0, 6.0], [-2.0, 0.0], [0.5, 0.5]]), walls)
    assert clear.tolist() == [False, False, True, True]
    assert line_of_sight(np.zeros(2), np.zeros((0, 2)), walls).shape == (0,)


def test_line_of_sight_matches_the_generic_segment_test():
    """The matrix-product form agrees with segments_intersect on random scenes (walls on a 0.5 m grid
    make collinear and touching cases common)."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        origin = rng.integers(-8, 8, 2) * 0.5
        targets = rng.integers(-8, 8, (12, 2)) * 0.5
        walls = rng.integers(-8, 8, (10, 2, 2)) * 0.5
        hidden = segments_intersect(origin[None, None], targets[:, None], walls[None, :, 0], walls[None, :, 1])
        np.testing.assert_array_equal(line_of_sight(origin, targets, walls), ~hidden.any(axis=1))


def test_sorted_by_distance_and_k_cap():
    tracker = make_tracker()
    pos = [[6.0, 0.0], [1.0, 0.0], [5.0, 0.0], [2.0, 1.0], [0.0, 3.0], [4.0, 0.0]]
    people, mask = observe(tracker, ORIGIN, pos)
    assert mask.tolist() == [1, 1, 1, 1]
    dist = np.hypot(people[:, 0], people[:, 1])
    np.testing.assert_allclose(dist, [1.0, np.sqrt(5.0), 3.0, 4.0], atol=1e-6)
    # ids are handed out in person-index order among the detected: person i -> i + 1
    assert people[:, 4].tolist() == [2.0, 4.0, 5.0, 6.0]


def test_mask_rows_consistent_with_noise():
    cfg = TrackerConfig(max_people=5, miss_prob=0.3)
    tracker = make_tracker(cfg, seed=3)
    rng = np.random.default_rng(1)
    for _ in range(20):
        pos = rng.uniform(-6, 6, (8, 2))
        people, mask = observe(tracker, [0.0, 0.0, 0.3], pos)
        n = int(mask.sum())
        assert mask[:n].all() and not mask[n:].any()
        assert np.all(people[n:] == 0)
        assert np.all(people[:n, 4] >= 1)
        assert len(set(people[:n, 4].tolist())) == n
        dist = np.hypot(people[:n, 0], people[:n, 1])
        assert np.all(np.diff(dist) >= 0)


def test_ids_stable_over_steps():
    tracker = make_tracker()
    ids = []
    for t in range(5):
        people, _ = observe(tracker, ORIGIN, [[2.0 + 0.1 * t, 1.0], [1.0 + 0.5 * t, -1.0]])
        ids.append(sorted(people[:2, 4].tolist()))
    assert all(step == [1.0, 2.0] for step in ids)


def id_of_person(people, mask, x):
    rows = np.flatnonzero(mask.astype(bool) & np.isclose(people[:, 0], x))
    return float(people[rows[0], 4]) if len(rows) else None


def test_id_survives_short_gap_changes_after_long():
    tracker = make_tracker()
    pos = [[2.0, 0.0], [3.0, 1.0]]
    people, mask = observe(tracker, ORIGIN, pos)
    first = id_of_person(people, mask, 3.0)
    assert first == 2.0
    for _ in range(MAX_TRACK_GAP):  # person 2 hidden (inactive) for exactly the allowed gap
        people, mask = observe(tracker, ORIGIN, pos, active=[True, False])
        assert mask.sum() == 1
    people, mask = observe(tracker, ORIGIN, pos)
    assert id_of_person(people, mask, 3.0) == first
    assert id_of_person(people, mask, 2.0) == 1.0
    for _ in range(MAX_TRACK_GAP + 1):  # one step too long
        observe(tracker, ORIGIN, pos, active=[True, False])
    people, mask = observe(tracker, ORIGIN, pos)
    assert id_of_person(people, mask, 3.0) == 3.0  # new id, never reused
    assert id_of_person(people, mask, 2.0) == 1.0


def test_reset_restarts_ids():
    tracker = make_tracker()
    observe(tracker, ORIGIN, [[1.0, 0.0], [2.0, 0.0]])
    tracker.reset(np.random.default_rng(0))
    people, _ = observe(tracker, ORIGIN, [[2.0, 0.0]])
    assert people[0, 4] == 1.0


def test_misses_and_noise_statistics():
    cfg = TrackerConfig(max_people=1, miss_prob=0.25, position_noise_std=0.1, velocity_noise_std=0.2)
    tracker = make_tracker(cfg, seed=5)
    rows = [observe(tracker, ORIGIN, [[3.0, 0.0]], velocities=[[1.0, 0.0]]) for _ in range(2000)]
    mask = np.array([m[0] for _, m in rows])
    people = np.array([p[0] for p, _ in rows])[mask == 1]
    assert 0.70 < mask.mean() < 0.80
    assert abs(people[:, 0].mean() - 3.0) < 0.02 and 0.08 < people[:, 0].std() < 0.12
    assert abs(people[:, 2].mean() - 1.0) < 0.03 and 0.16 < people[:, 2].std() < 0.24


def test_tracker_determinism():
    cfg = TrackerConfig(max_people=6)
    rng = np.random.default_rng(9)
    pos_seq = rng.uniform(-5, 5, (10, 7, 2))
    out = []
    for _ in range(2):
        tracker = make_tracker(cfg, seed=42)
        out.append([observe(tracker, [0.5, -0.5, 1.0], p) for p in pos_seq])
    for (p1, m1), (p2, m2) in zip(*out, strict=True):
        np.testing.assert_array_equal(p1, p2)
        np.testing.assert_array_equal(m1, m2)
    tracker = make_tracker(cfg, seed=43)
    other = [observe(tracker, [0.5, -0.5, 1.0], p) for p in pos_seq]
    assert any(not np.array_equal(a[0], b[0]) for a, b in zip(out[0], other, strict=True))


def test_no_people():
    people, mask = observe(make_tracker(), ORIGIN, np.zeros((0, 2)))
    assert people.shape == (4, 5) and mask.sum() == 0


# -------------------------------------------------------------------------------- detections

EXACT_DET = DetectionConfig(max_detections=4, min_pixels=4, box_noise_std=0.0, miss_prob=0.0)


def gallery_segmentation() -> tuple[np.ndarray, np.ndarray]:
    """20 x 40 image: artworks 3 (big) and 5 (small), person 1, wall 0, tiny person blob 4."""
    seg = np.full((20, 40), -1, dtype=np.int32)
    seg[15:20, :] = 0               # floor/wall, class -1
    seg[2:8, 4:14] = 3              # artwork, 6 x 10 = 60 px
    seg[3:6, 30:34] = 5             # artwork, 3 x 4 = 12 px
    seg[5:17, 20:24] = 1            # person, 12 x 4 = 48 px (drawn over the floor)
    seg[10, 35] = 4                 # tiny person blob, 1 px
    seg[0, 0] = 99                  # id outside the table
    body_class = np.array([-1, 2, -1, 0, 2, 0])
    return seg, body_class


def test_detections_classes_boxes_order():
    seg, body_class = gallery_segmentation()
    det, mask = detections_from_segmentation(seg, body_class, EXACT_DET, np.random.default_rng(0))
    assert det.shape == (4, 6) and det.dtype == np.float32
    assert mask.shape == (4,) and mask.dtype == np.int8
    assert mask.tolist() == [1, 1, 1, 0]
    assert det[:3, 0].tolist() == [0.0, 2.0, 0.0]
    np.testing.assert_allclose(det[0, 1:5], [4 / 40, 14 / 40, 2 / 20, 8 / 20], atol=1e-6)
    np.testing.assert_allclose(det[1, 1:5], [20 / 40, 24 / 40, 5 / 20, 17 / 20], atol=1e-6)
    np.testing.assert_allclose(det[2, 1:5], [30 / 40, 34 / 40, 3 / 20, 6 / 20], atol=1e-6)
    assert np.all(det[3] == 0)
    scores = det[:3, 5]
    assert np.all((scores > 0) & (scores <= 1))


def test_same_class_bodies_stay_separate():
    seg = np.full((10, 10), -1)
    seg[0:3, 0:3] = 2
    seg[0:3, 3:6] = 7  # adjacent, same class
    det, mask = detections_from_segmentation(seg, np.array([-1, -1, 0, -1, -1, -1, -1, 0]), EXACT_DET,
                                             np.random.default_rng(0))
    assert mask.sum() == 2
    np.testing.assert_allclose(det[:2, 1:3], [[0.0, 0.3], [0.3, 0.6]], atol=1e-6)


def test_tiny_blobs_dropped():
    seg, body_class = gallery_segmentation()
    cfg = DetectionConfig(max_detections=8, min_pixels=13, box_noise_std=0.0, miss_prob=0.0)
    det, mask = detections_from_segmentation(seg, body_class, cfg, np.random.default_rng(0))
    assert mask.sum() == 2  # the 12 px artwork and the 1 px blob are gone
    cfg1 = DetectionConfig(max_detections=8, min_pixels=1, box_noise_std=0.0, miss_prob=0.0)
    _, mask1 = detections_from_segmentation(seg, body_class, cfg1, np.random.default_rng(0))
    assert mask1.sum() == 4  # min_pixels = 1 keeps the blob


def test_detection_cap():
    seg, body_class = gallery_segmentation()
    cfg = DetectionConfig(max_detections=2, min_pixels=1, box_noise_std=0.0, miss_prob=0.0)
    det, mask = detections_from_segmentation(seg, body_class, cfg, np.random.default_rng(0))
    assert det.shape == (2, 6) and mask.tolist() == [1, 1]
    assert det[:, 0].tolist() == [0.0, 2.0]


def test_score_formula_monotone():
    s = detection_scores(np.array([1, 10, 100, 1000]), 4096)
    assert np.all(np.diff(s) > 0) and np.all((s > 0) & (s < 1))
    assert detection_scores(np.array([0.005 * 4096]), 4096)[0] == pytest.approx(0.5)


def test_detection_noise_clipped_and_ordered():
    seg = np.full((16, 16), -1)
    seg[0:16, 0:3] = 0   # touches the left, top and bottom edges
    seg[4:8, 10:16] = 1
    cfg = DetectionConfig(max_detections=4, min_pixels=1, box_noise_std=0.3, miss_prob=0.0)
    rng = np.random.default_rng(2)
    for _ in range(50):
        det, mask = detections_from_segmentation(seg, np.array([0, 1]), cfg, rng)
        boxes = det[mask == 1, 1:5]
        assert np.all((boxes >= 0) & (boxes <= 1))
        assert np.all(boxes[:, 0] <= boxes[:, 1]) and np.all(boxes[:, 2] <= boxes[:, 3])
        assert np.all((det[mask == 1, 5] > 0) & (det[mask == 1, 5] <= 1))


def test_detection_misses_and_determinism():
    seg, body_class = gallery_segmentation()
    cfg = DetectionConfig(max_detections=4, min_pixels=4, box_noise_std=0.01, miss_prob=0.5)
    a = [detections_from_segmentation(seg, body_class, cfg, np.random.default_rng(s)) for s in range(200)]
    b = [detections_from_segmentation(seg, body_class, cfg, np.random.default_rng(s)) for s in range(200)]
    for (d1, m1), (d2, m2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(d1, d2)
        np.testing.assert_array_equal(m1, m2)
    rate = np.mean([m.sum() for _, m in a]) / 3
    assert 0.4 < rate < 0.6


def test_empty_segmentation():
    det, mask = detections_from_segmentation(np.full((8, 8), -1), np.array([0]), EXACT_DET,
                                             np.random.default_rng(0))
    assert mask.sum() == 0 and np.all(det == 0)
    with pytest.raises(ValueError):
        detections_from_segmentation(np.zeros(8), np.array([0]), EXACT_DET, np.random.default_rng(0))


def test_column_to_bearing():
    hfov = np.radians(60.0)
    np.testing.assert_allclose(column_to_bearing(np.array([0.5, 0.0, 1.0]), hfov), [0.0, hfov / 2, -hfov / 2],
                               atol=1e-12)
    # u = 0.25 on a 90 deg camera: f = 0.5, bearing = atan(0.5) (left of centre)
    assert column_to_bearing(np.array(0.25), np.pi / 2) == pytest.approx(np.arctan(0.5))
