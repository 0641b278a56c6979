import numpy as np
import pytest

from usan_gym.agent import SensorSpec
from usan_gym.agents.localization import (
    ObjectTracker,
    column_to_bearing,
    integrate_odometry,
    laser_range_at,
    localize_objects,
    mask_people_beams,
)
from usan_gym.agents.usan_config import ObjectTracking
from usan_gym.geometry import scan_angles

FOV = np.radians(270.0)
HFOV = np.radians(60.0)
N = 271


def wall_scan(distance: float = 3.0) -> np.ndarray:
    """A flat wall at x = distance in front of the laser; no return elsewhere (10 m)."""
    a = scan_angles(N, FOV)
    with np.errstate(divide="ignore"):
        r = np.where(np.cos(a) > 0.2, distance / np.cos(a), 10.0)
    return np.minimum(r, 10.0)


def detection_at(bearing: float, width: float = 0.06, cls: int = 0) -> np.ndarray:
    f = 0.5 / np.tan(HFOV / 2)
    u = 0.5 - f * np.tan(bearing)
    return np.array([[cls, u - width / 2, u + width / 2, 0.3, 0.5, 0.9]])


def test_column_to_bearing_matches_the_pinhole_formula():
    assert column_to_bearing(0.5, HFOV) == pytest.approx(0.0)
    assert column_to_bearing(0.0, HFOV) == pytest.approx(HFOV / 2)
    assert column_to_bearing(1.0, HFOV) == pytest.approx(-HFOV / 2)
    assert column_to_bearing(0.6, HFOV, principal_u=0.6) == pytest.approx(0.0)


def test_laser_range_is_a_median_that_ignores_max_range():
    scan = np.full(N, 4.0)
    scan[135] = 10.0  # no return on the centre beam
    scan[134] = 1.0  # one outlier
    assert laser_range_at(scan, np.array([0.0]), FOV, 10.0, window=2)[0] == pytest.approx(4.0)
    scan[:] = 10.0
    assert np.isnan(laser_range_at(scan, np.array([0.0]), FOV, 10.0)[0])
    assert np.isnan(laser_range_at(np.full(N, 4.0), np.array([np.radians(170.0)]), FOV, 10.0)[0])


@pytest.mark.parametrize("bearing", [0.0, 0.3, -0.45])
def test_localize_a_flat_wall_point(bearing):
    # With the camera 0.1 m ahead of the laser, the ray from (0.1, 0) at `bearing` meets x = 3.
    objs = localize_objects(detection_at(bearing), np.array([1]), wall_scan(3.0),
                            SensorSpec(scan_fov=FOV, scan_range=10.0, camera_hfov=HFOV), principal_u=0.5)
    assert len(objs) == 1
    name, point, score = objs[0]
    expected = np.array([3.0, (3.0 - 0.1) * np.tan(bearing)])
    assert name == "artwork" and score == pytest.approx(0.9)
    assert np.linalg.norm(point - expected) < 0.02


def test_localize_filters_classes_masks_and_people():
    det = np.vstack([detection_at(0.2, cls=2), detection_at(-0.2, cls=1), detection_at(0.0)])
    objs = localize_objects(det, np.array([1, 1, 0]), wall_scan(3.0), principal_u=0.5)
    assert [o[0] for o in objs] == ["vending_machine"]  # persons skipped, masked row skipped
    # A person standing in front of the object: its returns are masked, the wall behind is found.
    scan = wall_scan(3.0)
    scan[133:138] = 1.5
    blocked = localize_objects(detection_at(0.0, width=0.2), np.array([1]), scan, principal_u=0.5)
    assert blocked[0][1][0] == pytest.approx(1.5, abs=0.05)
    seen = localize_objects(detection_at(0.0, width=0.2), np.array([1]), scan, principal_u=0.5,
                            people=np.array([[1.6, 0.0]]))
    assert seen[0][1][0] == pytest.approx(3.0, abs=0.05)
    masked = mask_people_beams(scan, np.array([[1.6, 0.0]]), FOV)
    assert np.isnan(masked[133:138]).all() and np.isfinite(masked[:133]).all()


def test_localize_rejects_bad_input():
    with pytest.raises(ValueError):
        localize_objects(np.zeros((3, 5)), np.zeros(3), wall_scan())
    with pytest.raises(ValueError):
        localize_objects(np.full((1, 6), np.nan), np.ones(1), wall_scan())
    with pytest.raises(ValueError):
        localize_objects(detection_at(0.0), np.ones(1), wall_scan(), classes=("chair",))
    assert localize_objects(detection_at(0.0), np.ones(1), np.full(N, 10.0)) == []


def test_odometry_integration_is_exact_for_arcs():
    pose = np.zeros(3)
    for _ in range(10):
        pose = integrate_odometry(pose, 0.5, np.pi / 2, 0.1)  # quarter circle of radius 1/pi over 1 s
    r = 0.5 / (np.pi / 2)
    assert pose == pytest.approx([r, r, np.pi / 2], abs=1e-9)


def test_tracker_keeps_a_static_object_while_driving_and_forgets_it():
    tracker = ObjectTracker(config=ObjectTracking(forget_steps=5))
    world_obj = np.array([4.0, 1.0])
    pose = np.zeros(3)
    rng = np.random.default_rng(0)
    for step in range(30):
        v, w = 0.4, 0.2
        pose = integrate_odometry(pose, v, w, 0.1)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        d = world_obj - pose[:2]
        local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]]) + rng.normal(0, 0.05, 2)
        objects = [("artwork", local, 0.8)] if step % 3 else []
        tracker.update(np.array([v, w]), objects)
    est = tracker.objects_in_robot_frame()
    assert len(est) == 1 and est[0].class_name == "artwork" and est[0].sightings == 20
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = world_obj - pose[:2]
    truth = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    assert np.linalg.norm(est[0].point - truth) < 0.05
    # A second class and a far point start new estimates; the first survives 5 unseen steps.
    tracker.update(np.zeros(2), [("vending_machine", truth, 0.5), ("artwork", truth + 3.0, 0.5)])
    assert len(tracker) == 3
    for _ in range(6):
        tracker.update(np.zeros(2), [])
    assert len(tracker) == 0
    tracker.update(np.zeros(2), [("artwork", np.array([1.0, 0.0]), 0.5)])
    tracker.reset()
    assert len(tracker) == 0 and np.array_equal(tracker.pose, np.zeros(3))
    with pytest.raises(ValueError):
        tracker.update(np.array([np.nan, 0.0]), [])


def test_tracker_reports_an_object_only_once_confirmed():
    tracker = ObjectTracker(config=ObjectTracking(confirm_sightings=3, tentative_forget_steps=2, forget_steps=10))
    point = np.array([3.0, 0.5])
    tracker.update(np.zeros(2), [("artwork", point, 0.4)])
    assert len(tracker) == 1 and tracker.objects_in_robot_frame() == []
    for _ in range(3):
        tracker.update(np.zeros(2), [])
    assert len(tracker) == 0  # a lone sighting (a false box) is forgotten after tentative_forget_steps
    for _ in range(3):
        tracker.update(np.zeros(2), [("artwork", point, 0.8)])
    estimates = tracker.objects_in_robot_frame()
    assert len(estimates) == 1 and estimates[0].sightings == 3
    for _ in range(3):
        tracker.update(np.zeros(2), [])
    assert len(tracker.objects_in_robot_frame()) == 1  # confirmed: kept for forget_steps, not 2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_false_boxes_never_become_objects_in_a_room_without_any(seed):
    import gymnasium as gym

    import usan_gym  # noqa: F401

    env = gym.make("usan/Other-v0",
                   observe=["scan", "detections", "detections_mask", "velocity", "people", "people_mask"])
    tracker = ObjectTracker()
    false_boxes = 0
    try:
        obs, _ = env.reset(seed=seed)
        for _ in range(150):  # turn on the spot: the whole room passes through the camera
            false_boxes += int(np.isin(obs["detections"][obs["detections_mask"].astype(bool), 0], (0, 1)).sum())
            assert tracker.update_from_observation(obs) == []
            obs, *_ = env.step(np.array([-1.0, 0.5], dtype=np.float32))
    finally:
        env.close()
    assert false_boxes >= 3  # the detector did produce false artworks / machines to reject


def test_artwork_localized_within_tolerance_in_the_gallery():
    import gymnasium as gym

    import usan_gym  # noqa: F401
    from usan_gym.experiments.perception import _steer
    from usan_gym.geometry import world_to_frame

    env = gym.make("usan/ArtGallery-v0",
                   observe=["scan", "detections", "detections_mask", "velocity", "people", "people_mask"])
    try:
        obs, _ = env.reset(seed=0)
        base = env.unwrapped
        target = np.asarray(base.layout.boxes[base.layout.activity_zones[0].box].center[:2])
        tracker = ObjectTracker()
        errors = []
        for _ in range(30):
            pose = base.state.robot_pose
            local_target = world_to_frame(target, pose)
            estimates = [e.point for e in tracker.update_from_observation(obs) if e.class_name == "artwork"]
            if estimates and abs(np.arctan2(local_target[1], local_target[0])) < 0.2:
                errors.append(min(np.linalg.norm(p - local_target) for p in estimates))
            obs, *_ = env.step(_steer(local_target, base))
    finally:
        env.close()
    assert len(errors) >= 5
    assert np.median(errors) < 0.3
