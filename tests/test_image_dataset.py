from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from usan_gym.datasets.images import (
    CLASS_NAMES,
    MAX_FOREIGN_FRACTION,
    MIN_VISIBLE_FRACTION,
    SHIFTED_APPEARANCE,
    SOURCE_SCENARIOS,
    SPLITS,
    generate_images,
    load_dataset,
    reset_seed,
    save_dataset,
    scenario_overrides,
    shows_class,
    source_quotas,
)


@pytest.fixture(scope="module")
def tiny() -> object:
    return generate_images("train", 6, size=16, seed=3, poses_per_reset=2)


def test_counts_shapes_and_manifest(tiny: object) -> None:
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


def test_half_the_images_are_route_views(tiny: object) -> None:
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


def test_every_image_shows_its_class(tiny: object) -> None:
    """Re-render each pose's segmentation: each image shows its class's content and no other class's."""
    from usan_gym.datasets.images import CONTENT_INDEX, _content_table, scenario_overrides
    from usan_gym.envs.social_nav_env import SocialNavEnv

    ds = tiny
    for i in np.linspace(0, len(ds) - 1, 12).astype(int):
        env = SocialNavEnv(SOURCE_SCENARIOS[ds.sources[i]], observe=["velocity"],
                           scenario_overrides=scenario_overrides("train", 16))
        try:
            env.reset(seed=int(ds.seeds[i]))
            pose = ds.poses[i].astype(np.float64)
            env.world.set_robot_pose(pose)
            _, seg = env.world.camera_image(pose, segmentation=True)
            content = _content_table(env.layout, env.world)
            share = np.bincount(content[seg[(seg >= 0) & (seg < len(content))]] + 1, minlength=4)[1:] / seg.size
        finally:
            env.close()
        cls = CLASS_NAMES[ds.labels[i]]
        own = CONTENT_INDEX.get(cls)
        # Camera height / pitch were jittered at generation, so allow a margin around the threshold.
        if own is not None:
            assert share[own] > 0.3 * MIN_VISIBLE_FRACTION[cls], (i, cls, share)
        assert np.delete(share, [] if own is None else [own]).max() < 3 * MAX_FOREIGN_FRACTION, (i, cls, share)


def test_generation_is_deterministic(tiny: object) -> None:
    again = generate_images("train", 6, size=16, seed=3, poses_per_reset=2)
    np.testing.assert_array_equal(again.images, tiny.images)
    np.testing.assert_array_equal(again.labels, tiny.labels)
    np.testing.assert_array_equal(again.poses, tiny.poses)
    other = generate_images("train", 6, size=16, seed=4, poses_per_reset=2)
    assert not np.array_equal(other.images, tiny.images)


def test_labels_match_the_region_of_a_rebuilt_world(tiny: object) -> None:
    from usan_gym.envs.social_nav_env import SocialNavEnv

    ds = tiny
    for i in np.linspace(0, len(ds) - 1, 8).astype(int):
        env = SocialNavEnv(SOURCE_SCENARIOS[ds.sources[i]], observe=["velocity"])
        try:
            env.reset(seed=int(ds.seeds[i]))
            label = env.layout.visual_context_at(ds.poses[i, :2]).value
        finally:
            env.close()
        assert label == CLASS_NAMES[ds.labels[i]]


def test_split_seed_ranges_are_disjoint() -> None:
    lows = [reset_seed(s, 0, 0, 0) for s in SPLITS]
    highs = [reset_seed(s, 999, len(SOURCE_SCENARIOS) - 1, 10**5 - 1) for s in SPLITS]
    assert all(hi < lo for hi, lo in zip(highs[:-1], lows[1:], strict=True))
    with pytest.raises(ValueError, match="seed"):
        reset_seed("train", 1000, 0, 0)
    with pytest.raises(ValueError, match="split"):
        generate_images("holdout", 2)


def test_quotas_sum_to_per_class() -> None:
    q = source_quotas(101)
    for cls in CLASS_NAMES:
        assert sum(v.get(cls, 0) for v in q.values()) == 101
    assert set(q["multi_context"]) == set(CLASS_NAMES)
    with pytest.raises(ValueError):
        source_quotas(0)


def test_shifted_split_uses_unseen_appearance() -> None:
    from usan_gym.scenario import AppearanceConfig, load_scenario

    default = AppearanceConfig()
    shifted = load_scenario("hallway", scenario_overrides("shifted", 32)).appearance
    assert set(shifted.texture_styles) == set(SHIFTED_APPEARANCE["texture_styles"])
    assert not set(shifted.texture_styles) & set(default.texture_styles)
    assert not set(shifted.palette) & set(default.palette)
    assert shifted.light_ambient.hi < default.light_ambient.lo and shifted.light_diffuse.lo > default.light_diffuse.hi
    assert scenario_overrides("val", 32).get("appearance") is None
    ds = generate_images("shifted", 2, size=16, seed=0, poses_per_reset=2)
    assert ds.manifest["appearance"] == SHIFTED_APPEARANCE and ds.seeds.min() >= 3 * 10**9


def test_save_load_round_trip_and_corrupt_files(tiny: object, tmp_path: Path) -> None:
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
    from usan_gym.cli.context import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["dataset", "images", "--per-class", "2", "--size", "16", "--split", "val",
                              "--seed", "1", "--out", str(tmp_path / "val")])
    assert args.func(args) == 0
    ds = load_dataset(tmp_path / "val")
    assert len(ds) == 8 and ds.manifest["split"] == "val" and ds.seeds.min() >= 10**9
    assert "wrote 8 images" in capsys.readouterr().out


@pytest.mark.parametrize("scenario", ["art_gallery", "other"])
def test_content_table_maps_boxes_to_their_class_content(scenario: str) -> None:
    from usan_gym.datasets.images import _content_table
    from usan_gym.envs.social_nav_env import SocialNavEnv

    env = SocialNavEnv(scenario, observe=["velocity"])
    try:
        env.reset(seed=0)
        table = _content_table(env.layout, env.world)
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
