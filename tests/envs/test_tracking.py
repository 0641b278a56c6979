"""Tests for envs/tracking.py: people tracker and segmentation detections, in both modes.

The tests of the oracle (``mode: ideal``) come first in each part; the realistic mode's (occlusion by
people, confirmation, coasting and deletion, identity switches, range noise, clutter, velocity
estimates, detection thresholds and false boxes) follow.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import yaml

from usan_gym.envs.layout import Box
from usan_gym.envs.tracking import (
    MAX_TRACK_GAP,
    PeopleTracker,
    WallSight,
    _body_boxes,
    associate,
    clutter_points,
    detection_scores,
    detections_from_segmentation,
    line_of_sight,
    occluded_by_people,
)
from usan_gym.geometry import column_to_bearing, segments_intersect
from usan_gym.scenario import DetectionConfig, TrackerConfig, load_scenario

EXACT = TrackerConfig(mode="ideal", max_people=4, range_max=8.0, fov=270.0, position_noise_std=0.0,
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


@pytest.mark.parametrize("mode", ["ideal", "realistic"])
def test_mask_rows_consistent_with_noise(mode):
    cfg = TrackerConfig(mode=mode, max_people=5, miss_prob=0.3, confirm_hits=1)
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
    cfg = TrackerConfig(mode="ideal", max_people=1, miss_prob=0.25, position_noise_std=0.1, velocity_noise_std=0.2)
    tracker = make_tracker(cfg, seed=5)
    rows = [observe(tracker, ORIGIN, [[3.0, 0.0]], velocities=[[1.0, 0.0]]) for _ in range(2000)]
    mask = np.array([m[0] for _, m in rows])
    people = np.array([p[0] for p, _ in rows])[mask == 1]
    assert 0.70 < mask.mean() < 0.80
    assert abs(people[:, 0].mean() - 3.0) < 0.02 and 0.08 < people[:, 0].std() < 0.12
    assert abs(people[:, 2].mean() - 1.0) < 0.03 and 0.16 < people[:, 2].std() < 0.24


@pytest.mark.parametrize("mode", ["ideal", "realistic"])
def test_tracker_determinism(mode):
    cfg = TrackerConfig(mode=mode, max_people=6, confirm_hits=2)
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

EXACT_DET = DetectionConfig(mode="ideal", max_detections=4, min_pixels=4, box_noise_std=0.0, miss_prob=0.0)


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
    cfg = DetectionConfig(mode="ideal", max_detections=8, min_pixels=13, box_noise_std=0.0, miss_prob=0.0)
    det, mask = detections_from_segmentation(seg, body_class, cfg, np.random.default_rng(0))
    assert mask.sum() == 2  # the 12 px artwork and the 1 px blob are gone
    cfg1 = DetectionConfig(mode="ideal", max_detections=8, min_pixels=1, box_noise_std=0.0, miss_prob=0.0)
    _, mask1 = detections_from_segmentation(seg, body_class, cfg1, np.random.default_rng(0))
    assert mask1.sum() == 4  # min_pixels = 1 keeps the blob


def test_detection_cap():
    seg, body_class = gallery_segmentation()
    cfg = DetectionConfig(mode="ideal", max_detections=2, min_pixels=1, box_noise_std=0.0, miss_prob=0.0)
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
    cfg = DetectionConfig(mode="ideal", max_detections=4, min_pixels=1, box_noise_std=0.3, miss_prob=0.0)
    rng = np.random.default_rng(2)
    for _ in range(50):
        det, mask = detections_from_segmentation(seg, np.array([0, 1]), cfg, rng)
        boxes = det[mask == 1, 1:5]
        assert np.all((boxes >= 0) & (boxes <= 1))
        assert np.all(boxes[:, 0] <= boxes[:, 1]) and np.all(boxes[:, 2] <= boxes[:, 3])
        assert np.all((det[mask == 1, 5] > 0) & (det[mask == 1, 5] <= 1))


def test_detection_misses_and_determinism():
    seg, body_class = gallery_segmentation()
    cfg = DetectionConfig(mode="ideal", max_detections=4, min_pixels=4, box_noise_std=0.01, miss_prob=0.5)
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


# ------------------------------------------------------------------------------ ideal = old behaviour

#: sha256 of the ideal mode's outputs on a fixed input sequence (see ``_tracker_digest``), produced by
#: the tracker and detector of earlier releases (commit 56c8d88, before the realistic mode existed).
IDEAL_TRACKER_DIGEST = "22a826dab5198c4ece9165ead4ae0b1bd8cb97ac58998aef4c96c125de39c3b3"
IDEAL_DETECTION_DIGEST = "a1cdc2e301205695aae8021d15a350f246c3f83db7bafd23baac8d5da82d77c7"


def _tracker_digest() -> str:
    digest = hashlib.sha256()
    walls = np.array([[[2.0, -1.0], [2.0, 1.0]], [[-3.0, 4.0], [3.0, 4.0]]])
    configs = [TrackerConfig(mode="ideal"), TrackerConfig(mode="ideal", max_people=3, miss_prob=0.3, fov=180.0)]
    for seed, cfg in enumerate(configs):
        tracker = PeopleTracker(cfg, laser_fov_deg=270.0)
        tracker.reset(np.random.default_rng(seed))
        data = np.random.default_rng(100 + seed)
        for _ in range(60):
            pos, vel, act = data.uniform(-6, 6, (7, 2)), data.normal(0, 1, (7, 2)), data.random(7) > 0.2
            pose = np.array([data.uniform(-1, 1), data.uniform(-1, 1), data.uniform(-3, 3)])
            people, mask = tracker.observe(pose, pos, vel, act, walls)
            digest.update(people.tobytes())
            digest.update(mask.tobytes())
    return digest.hexdigest()


def _detection_digest() -> str:
    digest = hashlib.sha256()
    data, rng = np.random.default_rng(5), np.random.default_rng(6)
    classes = np.array([-1, 2, 0, 1, 2, -1, 0, 2, 1])
    for t in range(40):
        seg = data.integers(-1, 9, (16, 24))
        seg[:, : t % 20] = 3
        det, mask = detections_from_segmentation(seg, classes, DetectionConfig(mode="ideal", max_detections=5), rng)
        digest.update(det.tobytes())
        digest.update(mask.tobytes())
    return digest.hexdigest()


def test_ideal_mode_is_the_old_tracker_and_detector():
    """Same inputs, same seed: bit-identical outputs to the releases before the realistic mode."""
    assert _tracker_digest() == IDEAL_TRACKER_DIGEST
    assert _detection_digest() == IDEAL_DETECTION_DIGEST


def test_default_modes_are_realistic():
    assert TrackerConfig().mode == "realistic" and DetectionConfig().mode == "realistic"


# ------------------------------------------------------------------------------ realistic tracker

#: Realistic mode without randomness: no noise, misses or clutter, confirmed at the first detection.
REAL = TrackerConfig(max_people=4, position_noise_std=0.0, position_noise_per_m=0.0, miss_prob=0.0,
                     false_positive_prob=0.0, confirm_hits=1, process_noise_std=0.05)


def real_tracker(config: TrackerConfig = REAL, seed: int = 0, clutter=None, radius: float = 0.25) -> PeopleTracker:
    tracker = PeopleTracker(config, people_radius=radius, dt=0.1)
    tracker.reset(np.random.default_rng(seed), clutter)
    return tracker


def test_person_behind_a_person_is_not_seen():
    tracker = real_tracker()
    # B straight behind A from the robot; C off to the side at the same range as B
    people, mask = observe(tracker, ORIGIN, [[2.0, 0.0], [4.0, 0.05], [4.0, 2.0]])
    assert mask.sum() == 2
    np.testing.assert_allclose(people[:2, :2], [[2.0, 0.0], [4.0, 2.0]], atol=1e-9)
    # inactive people hide nobody
    people, mask = observe(real_tracker(), ORIGIN, [[2.0, 0.0], [4.0, 0.05]], active=[False, True])
    assert mask.sum() == 1 and people[0, 0] == pytest.approx(4.0)


def test_occlusion_fraction_of_the_angular_width():
    radius = 0.25
    behind = np.array([[4.0, 0.0]])
    # an occluder at 2 m, moved sideways: its disc covers [b - 7.2 deg, b + 7.2 deg], the target's 3.6 deg half-width
    half_t, half_o = np.arcsin(radius / 4.0), np.arcsin(radius / 2.0)
    for hidden_share in (0.2, 0.5, 0.8):
        # occluder bearing such that the overlap is hidden_share of the target's 2 * half_t
        bearing = half_o + half_t - hidden_share * 2.0 * half_t
        occ = 2.0 * np.array([[np.cos(bearing), np.sin(bearing)]])
        assert occluded_by_people(behind, radius, occ, radius, hidden_share - 0.01)[0]
        assert not occluded_by_people(behind, radius, occ, radius, hidden_share + 0.01)[0]
    # nobody hides a nearer target, or themselves
    assert not occluded_by_people(np.array([[1.0, 0.0]]), radius, np.array([[2.0, 0.0]]), radius, 0.1)[0]
    assert not occluded_by_people(np.array([[2.0, 0.0]]), radius, np.array([[2.0, 0.0]]), radius, 0.1)[0]


def test_confirmation_delay():
    tracker = real_tracker(REAL.model_copy(update={"confirm_hits": 5}))
    masks = [observe(tracker, ORIGIN, [[3.0, 1.0]])[1].sum() for _ in range(6)]
    assert masks == [0, 0, 0, 0, 1, 1]


def test_a_tentative_track_dies_at_its_first_miss():
    tracker = real_tracker(REAL.model_copy(update={"confirm_hits": 3}))
    observe(tracker, ORIGIN, [[3.0, 1.0]])
    observe(tracker, ORIGIN, [[3.0, 1.0]])
    observe(tracker, ORIGIN, [[3.0, 1.0]], active=[False])  # missed before confirmation
    masks = [observe(tracker, ORIGIN, [[3.0, 1.0]])[1].sum() for _ in range(3)]
    assert masks == [0, 0, 1]  # three fresh hits needed


def test_drop_after_misses_with_coasting():
    drop = 4
    tracker = real_tracker(REAL.model_copy(update={"drop_misses": drop}))
    for t in range(10):  # walking at 1 m/s along y
        people, mask = observe(tracker, ORIGIN, [[3.0, 0.1 * t]])
    assert mask.sum() == 1 and people[0, 4] == 1.0
    for k in range(drop):  # hidden: the track coasts on at its estimated velocity
        people, mask = observe(tracker, ORIGIN, [[3.0, 0.0]], active=[False])
        assert mask.sum() == 1
        assert people[0, 1] == pytest.approx(0.9 + 0.1 * (k + 1), abs=0.05)
    _, mask = observe(tracker, ORIGIN, [[3.0, 0.0]], active=[False])
    assert mask.sum() == 0  # one miss too many
    people, mask = observe(tracker, ORIGIN, [[3.0, 0.0]])
    assert people[0, 4] == 2.0  # seen again: a new track, a new id


def test_velocity_comes_from_the_track_not_the_simulator():
    cfg = TrackerConfig(max_people=2, miss_prob=0.0, false_positive_prob=0.0)  # default noise
    tracker = real_tracker(cfg, seed=3)
    estimates = []
    for t in range(40):  # 1.0 m/s along x, 0.5 m/s along y; the velocity argument says otherwise
        people, mask = observe(tracker, ORIGIN, [[1.0 + 0.1 * t, -1.0 + 0.05 * t]], velocities=[[-5.0, 7.0]])
        if mask[0]:
            estimates.append(people[0, 2:4])
    assert len(estimates) >= 30
    np.testing.assert_allclose(np.mean(estimates[-15:], axis=0), [1.0, 0.5], atol=0.2)
    # the robot's heading rotates the reported velocity: R(-yaw) v
    tracker = real_tracker(REAL)
    for t in range(30):
        people, _ = observe(tracker, [0.0, 0.0, np.pi / 2], [[0.1 * t, 3.0]])
    np.testing.assert_allclose(people[0, 2:4], [0.0, -1.0], atol=0.02)


def _encounter_switches(config: TrackerConfig, lateral: float, bounce: bool, seeds: range) -> int:
    """How many of ``seeds`` end with a track id on the other person after two people meet.

    A walks +y along x = 3, B walks -y along x = 3 + lateral, from 1.5 m apart; they pass each other
    (``bounce`` False) or meet at y = 0 and both turn back (True). Ids are matched to people by
    distance at the first and the last scan that shows both (when they are far apart).
    """
    switches = 0
    for seed in seeds:
        tracker = real_tracker(config, seed=seed, radius=0.05)  # thin people: no occlusion in this test
        start = end = None
        for t in range(31):
            y = -1.5 + 0.1 * t
            y = min(y, -y) if bounce else y
            truth = np.array([[3.0, y], [3.0 + lateral, -y]])
            people, mask = observe(tracker, ORIGIN, truth)
            rows = people[mask.astype(bool)]
            if len(rows) == 2:
                near = np.argmin(np.linalg.norm(rows[:, None, :2] - truth[None], axis=2), axis=1)
                owner = {int(r[4]): int(n) for r, n in zip(rows, near, strict=True)}
                start = owner if start is None else start
                end = owner
        assert start is not None and end is not None
        switches += any(end.get(i, p) != p for i, p in start.items())
    return switches


def test_identity_switch_when_two_people_meet_close():
    """Positions alone cannot tell two people who meet and turn back from two who pass each other: the
    tracker's constant-velocity prediction carries each id on through the meeting point, so the ids
    switch people when they come closer than the noise and prediction can separate, never when they
    stay apart, and never with the oracle's ground-truth ids."""
    cfg = TrackerConfig(max_people=4, miss_prob=0.0, false_positive_prob=0.0, confirm_hits=2)  # default noise
    assert _encounter_switches(cfg, lateral=0.1, bounce=True, seeds=range(20)) >= 15
    assert _encounter_switches(cfg, lateral=2.0, bounce=True, seeds=range(10)) == 0
    assert _encounter_switches(cfg, lateral=0.1, bounce=False, seeds=range(10)) <= 1  # a straight pass keeps them
    oracle = cfg.model_copy(update={"mode": "ideal"})
    assert _encounter_switches(oracle, lateral=0.1, bounce=True, seeds=range(10)) == 0


def test_position_noise_grows_with_range():
    cfg = TrackerConfig(miss_prob=0.0, false_positive_prob=0.0, position_noise_std=0.05, position_noise_per_m=0.03)
    tracker = real_tracker(cfg, seed=11)
    truth = np.array([[1.0, 0.0], [0.0, 6.0]])
    errors = {0: [], 1: []}
    for _ in range(1500):
        observe(tracker, ORIGIN, truth)
        for source, det in zip(tracker.last_sources, tracker.last_detections, strict=True):
            errors[int(source)].append(det - truth[source])
    for person, distance in ((0, 1.0), (1, 6.0)):
        err = np.array(errors[person])
        assert len(err) == 1500
        expected = 0.05 + 0.03 * distance
        np.testing.assert_allclose(err.std(axis=0), [expected, expected], rtol=0.1)
        np.testing.assert_allclose(err.mean(axis=0), [0.0, 0.0], atol=0.02)


def test_clutter_false_positive_rate_and_bursts():
    p, length = 0.2, 5.0
    cfg = TrackerConfig(false_positive_prob=p, false_positive_duration=length, confirm_hits=3, drop_misses=0)
    tracker = real_tracker(cfg, seed=4, clutter=np.array([[3.0, 0.5]]))
    fired, shown = [], []
    for _ in range(6000):
        _, mask = observe(tracker, ORIGIN, np.zeros((0, 2)))
        fired.append(bool(np.any(tracker.last_sources == -1)))
        shown.append(int(mask.sum()))
    fired = np.array(fired)
    assert abs(fired.mean() - p) < 0.04
    starts = np.count_nonzero(fired[1:] & ~fired[:-1])
    assert 4.0 < fired.sum() / starts < 6.0  # mean burst length
    # a burst longer than confirm_hits shows a phantom person (clutter never passes as one otherwise)
    assert 0 < np.mean(shown) < fired.mean()
    assert set(shown) == {0, 1}


def test_no_clutter_detections_when_disabled_or_hidden():
    clutter = np.array([[3.0, 0.0], [-3.0, 0.0]])  # the second is behind the robot (outside 270 deg)
    cfg = TrackerConfig(false_positive_prob=1.0, confirm_hits=1)
    tracker = real_tracker(cfg, clutter=clutter)
    observe(tracker, ORIGIN, np.zeros((0, 2)))
    assert tracker.last_sources.tolist() == [-1]
    walls = np.array([[[2.0, -1.0], [2.0, 1.0]]])
    observe(tracker, ORIGIN, np.zeros((0, 2)), walls=walls)
    assert len(tracker.last_sources) == 0  # behind the wall
    observe(tracker, ORIGIN, [[1.5, 0.0]])
    assert tracker.last_sources.tolist() == [0]  # behind a person
    quiet = real_tracker(TrackerConfig(false_positive_prob=0.0), clutter=clutter)
    for _ in range(50):
        observe(quiet, ORIGIN, np.zeros((0, 2)))
        assert len(quiet.last_sources) == 0


def test_clutter_points_from_boxes():
    boxes = [
        Box("wall", (0.0, 2.0, 1.0), (10.0, 0.2, 2.0)),
        Box("furniture", (1.0, -1.0, 0.225), (1.2, 0.5, 0.45), name="bench"),  # cuts the scan plane
        Box("furniture", (3.0, 1.885, 1.05), (0.9, 0.03, 2.1), name="door"),  # flush with the wall
        Box("artwork", (5.0, 1.85, 1.5), (1.0, 0.02, 0.8)),  # above the scan plane
        Box("floor", (0.0, 0.0, -0.005), (10.0, 4.0, 0.01)),
    ]
    corners = clutter_points(boxes, scan_height=0.35)
    np.testing.assert_allclose(np.sort(corners, axis=0), np.sort(boxes[1].footprint(), axis=0))
    assert clutter_points(boxes, scan_height=0.5).shape == (0, 2)  # the bench is below 0.5 m
    assert clutter_points([], 0.35).shape == (0, 2)


def test_associate_greedy_nearest_within_gate():
    tracks = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]])
    dets = np.array([[0.9, 0.0], [0.2, 0.0], [9.0, 9.0]])
    t, d = associate(tracks, dets, gate=0.5)
    assert dict(zip(t.tolist(), d.tolist(), strict=True)) == {0: 1, 1: 0}
    # conflict: both tracks want detection 0; the closer pair wins, the other track takes what is left
    t, d = associate(np.array([[0.0, 0.0], [0.3, 0.0]]), np.array([[0.25, 0.0], [-0.3, 0.0]]), gate=1.0)
    assert dict(zip(t.tolist(), d.tolist(), strict=True)) == {1: 0, 0: 1}
    assert len(associate(np.zeros((0, 2)), dets, 1.0)[0]) == 0


def test_wall_sight_matches_line_of_sight():
    rng = np.random.default_rng(8)
    for _ in range(50):
        origin = rng.integers(-8, 8, 2) * 0.5
        targets = rng.integers(-8, 8, (12, 2)) * 0.5
        walls = rng.integers(-8, 8, (10, 2, 2)) * 0.5
        np.testing.assert_array_equal(WallSight(walls).clear(origin, targets), line_of_sight(origin, targets, walls))
    assert WallSight(NO_WALLS).clear(np.zeros(2), np.ones((3, 2))).all()


def test_realistic_tracker_in_the_env_is_seeded():
    import gymnasium as gym

    import usan_gym  # noqa: F401  (registers the env ids)

    def run(seed: int) -> list[np.ndarray]:
        env = gym.make("usan/JoinQueue-v0", observe=["people", "people_mask", "goal", "velocity"])
        out = [env.reset(seed=seed)[0]["people"]]
        for _ in range(15):
            out.append(env.step(np.array([0.3, 0.0], dtype=np.float32))[0]["people"])
        env.close()
        return out

    a, b = run(3), run(3)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert np.count_nonzero(a[-1][:, 4]) >= 3  # the queue is tracked after the confirmation delay
    assert np.count_nonzero(a[0][:, 4]) == 0  # nobody confirmed at the first scan


# --------------------------------------------------------------------------- realistic detections

REAL_DET = DetectionConfig(max_detections=4, min_pixels=4, box_noise_std=0.0, box_noise_rel=0.0, miss_prob=0.0,
                           false_positive_rate=0.0)


def test_realistic_scores_rank_size_and_occlusion():
    seg = np.full((40, 40), -1)
    seg[0:20, 0:10] = 1        # big, fills its box (200 px)
    seg[30:35, 0:5] = 2        # small, fills its box (25 px)
    seg[0:20, 20:30] = 3       # as big as 1, but a person stands in front of most of it:
    seg[0:20, 21:29] = 4       # 3 keeps two slivers (40 px of its 200 px box, fill 0.2)
    body_class = np.array([-1, 0, 0, 0, 2])
    every = REAL_DET.model_copy(update={"min_fill": 0.0, "score_threshold": 0.0})
    det, mask = detections_from_segmentation(seg, body_class, every, np.random.default_rng(0))
    rows = det[mask == 1]
    assert len(rows) == 4

    def score(u_min: float, v_min: float) -> float:
        return float(rows[np.isclose(rows[:, 1], u_min) & np.isclose(rows[:, 3], v_min), 5][0])

    big, small, occluded = score(0.0, 0.0), score(0.0, 30 / 40), score(0.5, 0.0)
    assert big > small > occluded
    # with the default thresholds the mostly hidden artwork loses its box; its occluder keeps one
    det, mask = detections_from_segmentation(seg, body_class, REAL_DET, np.random.default_rng(0))
    rows = det[mask == 1]
    assert len(rows) == 3 and not np.any(np.isclose(rows[:, 1], 0.5))
    assert np.any(rows[:, 0] == 2)


def test_realistic_threshold_drops_small_bodies():
    seg = np.full((64, 64), -1)
    seg[0:2, 0:3] = 1  # 6 px: score ~ 0.23 < 0.25
    seg[10:40, 10:30] = 2
    det, mask = detections_from_segmentation(seg, np.array([-1, 0, 1]), REAL_DET, np.random.default_rng(0))
    assert mask.sum() == 1 and det[0, 0] == 1.0
    low = REAL_DET.model_copy(update={"score_threshold": 0.0})
    _, mask = detections_from_segmentation(seg, np.array([-1, 0, 1]), low, np.random.default_rng(0))
    assert mask.sum() == 2


def test_realistic_misses_and_false_boxes_at_their_rates():
    seg, body_class = gallery_segmentation()
    cfg = DetectionConfig(max_detections=8, miss_prob=0.3, false_positive_rate=0.4)
    rng = np.random.default_rng(12)
    seg[0, 0] = -1
    real, false = [], []
    for _ in range(3000):
        det, mask = detections_from_segmentation(seg, body_class, cfg, rng)
        rows = det[mask == 1]
        # the 60 px artwork near its box (u_min, v_min) = (0.1, 0.1); false boxes are anywhere
        hit = (np.abs(rows[:, 1] - 0.1) < 0.1) & (np.abs(rows[:, 3] - 0.1) < 0.1)
        real.append(np.count_nonzero(hit & (rows[:, 0] == 0)))
        false.append(len(rows))
    assert abs(np.mean(real) - 0.7) < 0.04
    # three bodies pass the thresholds, each kept with 0.7; the rest are false boxes (Poisson 0.4, capped)
    assert abs(np.mean(false) - (3 * 0.7 + 0.4)) < 0.08
    boxes_ok = True
    for _ in range(200):
        det, mask = detections_from_segmentation(seg, body_class, cfg, rng)
        b = det[mask == 1, 1:5]
        boxes_ok &= bool(np.all((b >= 0) & (b <= 1)) and np.all(b[:, 0] <= b[:, 1]) and np.all(b[:, 2] <= b[:, 3]))
    assert boxes_ok


def test_realistic_detections_seeded():
    seg, body_class = gallery_segmentation()
    cfg = DetectionConfig(false_positive_rate=1.0)
    a = [detections_from_segmentation(seg, body_class, cfg, np.random.default_rng(s)) for s in range(20)]
    b = [detections_from_segmentation(seg, body_class, cfg, np.random.default_rng(s)) for s in range(20)]
    for (d1, m1), (d2, m2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(d1, d2)
        np.testing.assert_array_equal(m1, m2)


# ----------------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("patch", "field", "words"),
    [
        ({"tracker": {"mode": "oracle"}}, "sensors.tracker.mode", "'realistic' or 'ideal'"),
        ({"tracker": {"confirm_hits": 0}}, "sensors.tracker.confirm_hits", "greater than 0"),
        ({"tracker": {"confirm_hits": 2.5}}, "sensors.tracker.confirm_hits", "integer"),
        ({"tracker": {"drop_misses": -1}}, "sensors.tracker.drop_misses", "greater than or equal to 0"),
        ({"tracker": {"occlusion_fraction": 0.0}}, "sensors.tracker.occlusion_fraction", "greater than 0"),
        ({"tracker": {"false_positive_prob": 1.2}}, "sensors.tracker.false_positive_prob", "less than or equal"),
        ({"tracker": {"false_positive_duration": 0.5}}, "sensors.tracker.false_positive_duration", "greater than"),
        ({"tracker": {"association_gate": "far"}}, "sensors.tracker.association_gate", "number"),
        ({"tracker": {"position_noise_per_m": -0.1}}, "sensors.tracker.position_noise_per_m", "greater than"),
        ({"tracker": {"confirm": 3}}, "sensors.tracker.confirm", "unknown key"),
        ({"detections": {"mode": "perfect"}}, "sensors.detections.mode", "'realistic' or 'ideal'"),
        ({"detections": {"score_threshold": 2.0}}, "sensors.detections.score_threshold", "less than or equal"),
        ({"detections": {"min_fill": -0.1}}, "sensors.detections.min_fill", "greater than or equal"),
        ({"detections": {"false_positive_rate": -1.0}}, "sensors.detections.false_positive_rate", "greater than"),
        ({"detections": {"box_noise_rel": True}}, "sensors.detections.box_noise_rel", "number"),
    ],
)
def test_bad_sensor_values_name_field_and_file(tmp_path, patch, field, words):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"name": "t", "description": "d", "layout": {"kind": "hallway"}, "sensors": patch}))
    with pytest.raises(ValueError) as err:
        load_scenario(path)
    message = str(err.value)
    assert f"'{field}'" in message and str(path) in message and words in message


def test_body_boxes_match_a_per_body_reference() -> None:
    rng = np.random.default_rng(3)
    for trial in range(40):
        n = int(rng.integers(1, 80))
        body_class = rng.integers(-1, 3, n)
        seg = rng.integers(-1, n + 4, (48, 64))  # ids beyond the table and -1 are not detectable
        if trial % 2:
            seg = np.where(rng.random(seg.shape) < 0.8, -1, seg)
        classes, counts, bounds, bodies = _body_boxes(seg, body_class)
        expected = [b for b in range(n) if body_class[b] >= 0 and np.any(seg == b)]
        assert bodies.tolist() == expected
        for k, b in enumerate(expected):
            rows, cols = np.nonzero(seg == b)
            assert classes[k] == body_class[b] and counts[k] == len(rows)
            assert bounds[k].tolist() == [cols.min(), cols.max(), rows.min(), rows.max()]
    empty = _body_boxes(np.full((8, 8), -1), np.array([0, 1]))
    assert all(len(x) == 0 for x in empty)
