from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from usan_gym.cli.context import register
from usan_gym.datasets.drive_frames import DRIVE_BLOCK, DRIVE_ENVS, drive_seed
from usan_gym.datasets.image_poses import sample_poses
from usan_gym.datasets.image_render import CAMERA_JITTER, SHIFTED_APPEARANCE, scenario_overrides
from usan_gym.datasets.image_shift import (
    ARTWORK_STYLES,
    MACHINE_LIVERIES,
    SHIFTED_LAYOUTS,
    TRAIN_LANDMARK_STYLES,
    camera_offsets,
    restyle_landmarks,
)
from usan_gym.datasets.image_store import ARRAYS, CLASS_NAMES, ImageDataset, load_dataset, save_dataset
from usan_gym.datasets.images import (
    SOURCE_SCENARIOS,
    SPLITS,
    ImageDatasetConfig,
    generate_images,
    reset_seed,
    source_quotas,
)
from usan_gym.envs.social_nav_env import SocialNavEnv
from usan_gym.envs.textures import OBJECT_STYLES
from usan_gym.scenario import AppearanceConfig, load_scenario
from usan_gym.seeds import DATA
from usan_gym.views import CONTENT_INDEX, MAX_FOREIGN_FRACTION, MIN_VISIBLE_FRACTION, content_table, shows_class

#: SHA-256 of the arrays of ``ImageDatasetConfig("train", 6, size=16, seed=3, poses_per_reset=2)`` (generator
#: version 9): the same arguments give the same bytes. Bump GENERATOR_VERSION when a change is meant.
TINY_SHA256 = "ea333e0585c909fef507b014795337dc7e87df3de8ccd416e172824798e26ed8"


def _digest(ds: ImageDataset) -> str:
    h = hashlib.sha256()
    for key in ARRAYS:
        a = getattr(ds, key)
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def tiny() -> ImageDataset:
    return generate_images(ImageDatasetConfig("train", 6, size=16, seed=3, poses_per_reset=2))


def test_counts_shapes_and_manifest(tiny: ImageDataset) -> None:
    ds = tiny
    assert ds.images.shape == (24, 16, 16, 3) and ds.images.dtype == np.uint8
    assert ds.labels.dtype == np.int64 and np.bincount(ds.labels, minlength=4).tolist() == [6, 6, 6, 6]
    m = ds.manifest
    assert m["counts"] == {c: 6 for c in CLASS_NAMES} and m["classes"] == list(CLASS_NAMES)
    assert m["split"] == "train" and m["size"] == 16 and m["appearance"] == {}
    assert m["seeds"]["min"] <= ds.seeds.min() and ds.seeds.max() <= m["seeds"]["max"]
    # Several worlds per class (variety), and images are not blank.
    assert len(np.unique(ds.seeds)) >= 8
    assert ds.images.reshape(24, -1).std(axis=1).min() > 1.0


def test_half_the_images_are_route_views(tiny: ImageDataset) -> None:
    route = sum(n // 2 for quota in source_quotas(6).values() for n in quota.values())
    assert tiny.manifest["views"] == {"landmark": 24 - route, "route": route} and route >= 8


def test_visible_label_rule() -> None:
    seen, faint = max(MIN_VISIBLE_FRACTION.values()), MAX_FOREIGN_FRACTION
    # too little to label, too much to ignore
    between = 0.5 * (min(MIN_VISIBLE_FRACTION.values()) + MAX_FOREIGN_FRACTION)
    # columns: artwork, vending machine, room furniture
    shares = np.array([[seen, 0, 0], [faint, 0, 0], [0, seen, 0], [0, 0, 0], [seen, seen, 0], [0, 0, seen],
                       [faint, faint, faint], [between, 0, 0], [seen, 0, between]])
    np.testing.assert_array_equal(shows_class("art_gallery", shares), [1, 0, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(shows_class("vending_machine", shares), [0, 0, 1, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(shows_class("hallway", shares), [0, 1, 0, 1, 0, 0, 1, 0, 0])
    np.testing.assert_array_equal(shows_class("other", shares), [0, 0, 0, 0, 0, 1, 0, 0, 0])


def test_every_image_shows_its_class(tiny: ImageDataset) -> None:
    """Re-render each pose's segmentation: each image shows its class's content and no other class's."""
    ds = tiny
    for i in np.linspace(0, len(ds) - 1, 12).astype(int):
        env = SocialNavEnv(SOURCE_SCENARIOS[ds.sources[i]], observe=["velocity"],
                           scenario_overrides=scenario_overrides("train", 16))
        try:
            env.reset(seed=int(ds.seeds[i]))
            pose = ds.poses[i].astype(np.float64)
            env.world.set_robot_pose(pose)
            _, seg = env.world.camera_image(pose, segmentation=True)
            content = content_table(env.layout, env.world)
            share = np.bincount(content[seg[(seg >= 0) & (seg < len(content))]] + 1, minlength=4)[1:] / seg.size
        finally:
            env.close()
        cls = CLASS_NAMES[ds.labels[i]]
        own = CONTENT_INDEX.get(cls)
        # Camera height / pitch were jittered at generation, so allow a margin around the threshold.
        if own is not None:
            assert share[own] > 0.3 * MIN_VISIBLE_FRACTION[cls], (i, cls, share)
        assert np.delete(share, [] if own is None else [own]).max() < 3 * MAX_FOREIGN_FRACTION, (i, cls, share)


def test_generation_is_deterministic(tiny: ImageDataset) -> None:
    assert _digest(tiny) == TINY_SHA256
    again = generate_images(ImageDatasetConfig("train", 6, size=16, seed=3, poses_per_reset=2))
    assert _digest(again) == _digest(tiny) and again.manifest == tiny.manifest
    other = generate_images(ImageDatasetConfig("train", 6, size=16, seed=4, poses_per_reset=2))
    assert not np.array_equal(other.images, tiny.images)


def test_labels_match_the_region_of_a_rebuilt_world(tiny: ImageDataset) -> None:
    ds = tiny
    for i in np.linspace(0, len(ds) - 1, 8).astype(int):
        env = SocialNavEnv(SOURCE_SCENARIOS[ds.sources[i]], observe=["velocity"])
        try:
            env.reset(seed=int(ds.seeds[i]))
            label = env.layout.visual_context_at(ds.poses[i, :2]).value
        finally:
            env.close()
        assert label == CLASS_NAMES[ds.labels[i]]


def test_split_seed_ranges_are_disjoint_data_seeds() -> None:
    lows = [reset_seed(s, 0, 0, 0) for s in SPLITS]
    highs = [reset_seed(s, 999, len(SOURCE_SCENARIOS) - 1, 10**5 - 1) for s in SPLITS]
    assert all(hi < lo for hi, lo in zip(highs[:-1], lows[1:], strict=True))
    # Every split's worlds are data seeds, below the drive frames' block: none is a development or evaluation world.
    assert all(lo in DATA and hi in DATA for lo, hi in zip(lows, highs, strict=True))
    assert max(highs) < DATA.start + DRIVE_BLOCK <= drive_seed(0, "goal_seeker", DRIVE_ENVS[0], 0)
    with pytest.raises(ValueError, match="seed"):
        reset_seed("train", 1000, 0, 0)
    with pytest.raises(ValueError, match="split"):
        ImageDatasetConfig("holdout", 2)


@pytest.mark.parametrize("kwargs,match", [
    (dict(split="holdout", per_class=2), "split must be one of"),
    (dict(split="train", per_class=2, seed=1000), "seed must be in"),
    (dict(split="train", per_class=2, size=4), "size must be >= 8"),
    (dict(split="train", per_class=2, poses_per_reset=0), "poses_per_reset >= 1"),
    (dict(split="train", per_class=0), "per_class must be at least 1"),
    (dict(split="val", per_class=2, landmark_restyle=0.5), "only for the train split"),
    (dict(split="train", per_class=2, landmark_restyle=1.5), "landmark_restyle must be in"),
])
def test_bad_dataset_configs_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ImageDatasetConfig(**kwargs)


def test_quotas_sum_to_per_class() -> None:
    q = source_quotas(101)
    for cls in CLASS_NAMES:
        assert sum(v.get(cls, 0) for v in q.values()) == 101
    assert set(q["multi_context"]) == set(CLASS_NAMES)
    with pytest.raises(ValueError):
        source_quotas(0)


def test_shifted_split_uses_unseen_appearance() -> None:
    default = AppearanceConfig()
    shifted = load_scenario("hallway", scenario_overrides("shifted", 32)).appearance
    assert set(shifted.texture_styles) == set(SHIFTED_APPEARANCE["texture_styles"])
    assert not set(shifted.texture_styles) & set(default.texture_styles)
    assert not set(shifted.palette) & set(default.palette)
    assert shifted.light_ambient.hi < default.light_ambient.lo and shifted.light_diffuse.lo > default.light_diffuse.hi
    assert scenario_overrides("val", 32).get("appearance") is None
    ds = generate_images(ImageDatasetConfig("shifted", 2, size=16, seed=0, poses_per_reset=2))
    assert ds.manifest["appearance"] == SHIFTED_APPEARANCE and ds.seeds.min() >= DATA.start + 3 * 10**9
    assert ds.manifest["shift"]["layouts"] == SHIFTED_LAYOUTS


def test_the_new_shift_leaves_the_training_ranges() -> None:
    """``shifted``: room proportions outside every training range, the camera outside the training jitter."""
    for scenario, ranges in SHIFTED_LAYOUTS.items():
        train = load_scenario(scenario).layout
        shifted = load_scenario(scenario, scenario_overrides("shifted", 32, scenario)).layout
        for key, (lo, hi) in ranges.items():
            t = getattr(train, key)
            assert (lo > t.hi or hi < t.lo) and getattr(shifted, key).lo == lo, (scenario, key)
        assert "layout" not in scenario_overrides("shifted_v1", 32, scenario)
    rng = np.random.default_rng(0)
    dh, dp = camera_offsets(rng, 500, True, CAMERA_JITTER["mount_height_jitter"], CAMERA_JITTER["pitch_jitter"])
    assert np.abs(dh).min() > CAMERA_JITTER["mount_height_jitter"] and np.abs(dp).min() > CAMERA_JITTER["pitch_jitter"]
    assert (dh > 0).any() and (dh < 0).any()
    th, tp = camera_offsets(rng, 500, False, CAMERA_JITTER["mount_height_jitter"], CAMERA_JITTER["pitch_jitter"])
    assert np.abs(th).max() <= CAMERA_JITTER["mount_height_jitter"]
    assert np.abs(tp).max() <= CAMERA_JITTER["pitch_jitter"]


def test_the_new_shift_repaints_the_landmarks() -> None:
    """Artworks and machines get styles never drawn in training; the rendered view changes, the labels do not."""
    env = SocialNavEnv("art_gallery", observe=["image"], scenario_overrides={"sensors": {"camera": {"width": 32,
                                                                                                  "height": 32}}})
    try:
        env.reset(seed=DATA.start)
        box = next(b for b in env.layout.boxes if b.kind == "artwork")
        pose = np.array([*(np.asarray(box.center[:2]) + 2.0 * np.array([np.cos(box.yaw - np.pi / 2),
                                                                          np.sin(box.yaw - np.pi / 2)])), 0.0])
        pose[2] = np.arctan2(*(np.asarray(box.center[:2]) - pose[:2])[::-1])
        env.world.set_robot_pose(pose)
        before, seg_before = env.world.camera_image(pose, segmentation=True)
        n = restyle_landmarks(env, np.random.default_rng(0))
        after, seg_after = env.world.camera_image(pose, segmentation=True)
    finally:
        env.close()
    assert n == sum(b.kind == "artwork" for b in env.layout.boxes) and n > 0
    assert not np.array_equal(before, after)
    np.testing.assert_array_equal(seg_before, seg_after)
    assert not set(ARTWORK_STYLES + MACHINE_LIVERIES) & set(OBJECT_STYLES)
    # Training's landmark randomization uses only styles training already shows, never the shifted ones.
    train_styles = {s for styles in TRAIN_LANDMARK_STYLES.values() for s in styles}
    assert train_styles <= set(AppearanceConfig().texture_styles)
    assert not train_styles & (set(ARTWORK_STYLES + MACHINE_LIVERIES) | set(SHIFTED_APPEARANCE["texture_styles"]))


def test_landmark_restyle_repaints_training_worlds_only_when_asked(tiny: ImageDataset) -> None:
    plain = generate_images(ImageDatasetConfig("train", 6, size=16, seed=3, poses_per_reset=2, landmark_restyle=0.0))
    assert _digest(plain) == _digest(tiny) and tiny.manifest["landmark_restyle"] == 0.0
    restyled = generate_images(ImageDatasetConfig("train", 6, size=16, seed=3, poses_per_reset=2,
                                                  landmark_restyle=1.0))
    assert restyled.manifest["landmark_restyle"] == 1.0 and not np.array_equal(restyled.images, tiny.images)


def test_save_load_round_trip_and_corrupt_files(tiny: ImageDataset, tmp_path: Path) -> None:
    save_dataset(tiny, tmp_path / "d")
    back = load_dataset(tmp_path / "d")
    np.testing.assert_array_equal(back.images, tiny.images)
    np.testing.assert_array_equal(back.labels, tiny.labels)
    assert back.manifest == json.loads(json.dumps(tiny.manifest))
    (tmp_path / "d" / "images.npz").write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="cannot read"):
        load_dataset(tmp_path / "d")
    with pytest.raises(FileNotFoundError):
        load_dataset(tmp_path / "missing")


def test_dataset_images_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["dataset", "images", "--per-class", "2", "--size", "16", "--split", "val",
                              "--seed", "1", "--out", str(tmp_path / "val")])
    assert args.func(args) == 0
    ds = load_dataset(tmp_path / "val")
    assert len(ds) == 8 and ds.manifest["split"] == "val" and ds.seeds.min() >= DATA.start + 10**9
    assert "wrote 8 images" in capsys.readouterr().out


@pytest.mark.parametrize("scenario", ["art_gallery", "other"])
def test_content_table_maps_boxes_to_their_class_content(scenario: str) -> None:
    env = SocialNavEnv(scenario, observe=["velocity"])
    try:
        env.reset(seed=0)
        table = content_table(env.layout, env.world)
        expected = {"artwork": 0, "vending_machine": 1, "wall": -1, "floor": -1}
        seen = set()
        for body, box in zip(env.world.box_body_ids, env.layout.boxes, strict=True):
            want = expected.get(box.kind, -1 if box.name in ("frame", "door") else 2)
            assert table[body] == want, (box.kind, box.name)
            seen.add(int(want))
        assert table[env.world.robot_id] == -1 and all(table[i] == -1 for i in env.world.person_ids if i < len(table))
    finally:
        env.close()
    assert {0, 2} & seen == ({0} if scenario == "art_gallery" else {2})


@pytest.mark.parametrize("view", ["landmark", "route"])
def test_sampled_poses_stand_in_the_class_region_clear_of_people(view: str) -> None:
    env = SocialNavEnv("vending_machine", observe=["velocity"])
    try:
        env.reset(seed=1)
        people = env.crowd.positions[np.asarray(env.crowd.active, dtype=bool)]
        poses = sample_poses(env.layout, "vending_machine", people, np.random.default_rng(0), 6, view=view)
        labels = [env.layout.visual_context_at(p[:2]).value for p in poses]
    finally:
        env.close()
    assert 0 < len(poses) <= 6 and set(labels) == {"vending_machine"}
    assert np.all(np.abs(poses[:, 2]) <= np.pi)
    if len(people):
        assert np.linalg.norm(poses[:, None, :2] - people[None], axis=-1).min() >= 1.0
    with pytest.raises(ValueError, match="view must be one of"):
        sample_poses(env.layout, "hallway", people, np.random.default_rng(0), 2, view="aerial")

