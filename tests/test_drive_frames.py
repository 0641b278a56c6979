"""Drive frames (usan_gym.datasets.drive_frames) and the drive measurement of the context filter."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from usan_gym.agent import SensorSpec
from usan_gym.agents.context_cnn import default_model_path, load_checkpoint, predict_probabilities
from usan_gym.agents.context_filter import filter_sequences
from usan_gym.agents.selector import load_selector_config
from usan_gym.agents.usan_agent import build_context_filter
from usan_gym.cli.context import register
from usan_gym.datasets.drive_frames import DRIVE_ENVS, DriveFramesConfig, drive_seed, generate_drive_frames
from usan_gym.datasets.image_store import CLASS_NAMES, ImageDataset, concat_datasets, load_dataset, save_dataset
from usan_gym.envs.social_nav_env import SocialNavEnv
from usan_gym.experiments.perception import (
    changes_per_minute,
    drive_episode,
    dwell_time,
    make_driver,
    measure_drive_context,
    replay_context_filter,
)
from usan_gym.seeds import DATA, DEVELOPMENT, EVALUATION
from usan_gym.views import DRIVE_MIN_SHARE, MAX_FOREIGN_FRACTION, shows_region, uninformative_frames


@pytest.fixture(scope="module")
def frames():
    config = DriveFramesConfig({"goal_seeker": 1, "dwa": 1}, envs=("usan/ArtGallery-v0", "usan/MultiContext-v0"),
                               seed=2, frame_every=2, max_steps=30, size=16)
    return generate_drive_frames(config)


def test_frames_are_labelled_with_the_region_of_the_robot(frames) -> None:
    ds = frames
    assert ds.images.shape[1:] == (16, 16, 3) and ds.images.dtype == np.uint8
    m = ds.manifest
    assert m["split"] == "drive" and len(m["episodes"]) == 4 and sum(e["frames"] for e in m["episodes"]) == len(ds)
    assert sum(m["counts"].values()) == len(ds) and m["drivers"] == {"goal_seeker": 1, "dwa": 1}
    assert all(e["frames"] <= 15 for e in m["episodes"])  # 30 steps, one frame every 2
    env = SocialNavEnv("multi_context", observe=["velocity"])
    try:
        for i in np.linspace(0, len(ds) - 1, 6).astype(int):
            if not m["sources"][ds.sources[i]].endswith("MultiContext-v0"):
                continue
            env.reset(seed=int(ds.seeds[i]))
            assert env.layout.visual_context_at(ds.poses[i, :2]).value == CLASS_NAMES[ds.labels[i]]
    finally:
        env.close()


def test_frames_record_what_they_show_of_their_region(frames, tmp_path: Path) -> None:
    """Each frame's content shares come from its own segmentation buffer and survive a save and load."""
    ds = frames
    assert ds.shares.shape == (len(ds), 3) and np.all((ds.shares >= 0) & (ds.shares <= 1))
    assert ds.manifest["generator_version"] == "drive-4"
    gallery = np.array([n.endswith("ArtGallery-v0") for n in ds.manifest["sources"]])[ds.sources]
    assert ds.shares[gallery, 0].max() > DRIVE_MIN_SHARE  # an artwork is in view at some point
    assert np.all(ds.shares[gallery, 1] == 0)  # and never a vending machine (the gallery has none)
    back = load_dataset(save_dataset(ds, tmp_path / "d"))
    assert np.array_equal(back.shares, ds.shares)
    bad = ImageDataset(ds.images, ds.labels, ds.seeds, ds.poses, ds.sources, ds.manifest, ds.shares[:, :2])
    with pytest.raises(ValueError, match="shares must be"):
        load_dataset(save_dataset(bad, tmp_path / "bad"))


def test_frames_record_the_doorway_gap_the_filter_sees(frames, tmp_path: Path) -> None:
    """Each frame stores its doorway gap; in the tour's corridor (2-3 m wide, no door near the start) it reads
    about the corridor's width; the gaps survive a save and load, and bad ones are refused."""
    ds = frames
    assert ds.gaps.shape == (len(ds),) and np.all(ds.gaps > 0)
    tour = np.array([n.endswith("MultiContext-v0") for n in ds.manifest["sources"]])[ds.sources]
    assert np.all((ds.gaps[tour] > 1.9) & (ds.gaps[tour] < 3.2)), ds.gaps[tour]
    back = load_dataset(save_dataset(ds, tmp_path / "d"))
    assert np.array_equal(back.gaps, ds.gaps)
    bad = ImageDataset(ds.images, ds.labels, ds.seeds, ds.poses, ds.sources, ds.manifest, ds.shares, -ds.gaps)
    with pytest.raises(ValueError, match="gaps must be"):
        load_dataset(save_dataset(bad, tmp_path / "bad"))


def test_shows_region_tells_bare_views_from_views_of_the_region() -> None:
    """A gallery frame without an artwork, or with a machine in view, is bare; a hallway frame with a room's
    furniture in it too; a frame of the room's own content on DRIVE_MIN_SHARE of the pixels shows it."""
    k = {c: i for i, c in enumerate(CLASS_NAMES)}
    labels = np.array([k["art_gallery"], k["art_gallery"], k["art_gallery"], k["hallway"], k["hallway"],
                       k["other"], k["vending_machine"]])
    shares = np.array([[0.03, 0, 0], [0.0, 0, 0], [0.05, 0.03, 0], [0, 0, 0], [0, 0, 0.05],
                       [0, 0, DRIVE_MIN_SHARE], [0, DRIVE_MIN_SHARE / 2, MAX_FOREIGN_FRACTION]])
    assert shows_region(labels, shares).tolist() == [True, False, False, True, False, True, False]
    assert not shows_region(labels[:1], shares[:1], min_share=0.05).any()  # the curated 5 % would call it bare


def test_uninformative_frames_are_bare_views_of_episodes_that_stay_in_one_region() -> None:
    """Bare views of a one-room episode are uninformative; a tour's bare views and any view of content are not."""
    k = {c: i for i, c in enumerate(CLASS_NAMES)}
    room, tour = k["vending_machine"], [k["hallway"], k["art_gallery"], k["art_gallery"]]
    labels = np.array([room, room, room, *tour])
    shares = np.array([[0, 0.2, 0], [0, 0, 0], [0, 0.004, 0], [0, 0, 0], [0, 0, 0], [0.03, 0, 0]])
    seeds = np.array([7, 7, 7, 9, 9, 9])
    assert uninformative_frames(labels, shares, seeds).tolist() == [False, True, True, False, False, False]
    # the same frames as three one-region episodes: the tour's bare gallery frame becomes uninformative
    assert uninformative_frames(labels, shares, np.array([7, 7, 7, 8, 9, 9])).tolist()[4] is True


def test_drive_worlds_are_data_seeds_never_evaluation_seeds(frames) -> None:
    seeds = np.unique(frames.seeds)
    assert all(int(s) in DATA for s in seeds) and not any(int(s) in EVALUATION for s in seeds)
    lo = drive_seed(0, "goal_seeker", DRIVE_ENVS[0], 0)
    hi = drive_seed(999, "usan", DRIVE_ENVS[-1], 10**4 - 1)
    assert lo in DATA and hi in DATA and lo < hi
    assert drive_seed(0, "dwa", DRIVE_ENVS[0], 0) != drive_seed(1, "dwa", DRIVE_ENVS[0], 0)
    with pytest.raises(ValueError, match="seed must be"):
        drive_seed(1000, "dwa", DRIVE_ENVS[0], 0)
    with pytest.raises(ValueError, match="unknown driver"):
        drive_seed(0, "teleop", DRIVE_ENVS[0], 0)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(episodes={"teleop": 1}), "episodes must map"),
    (dict(episodes={"dwa": -1}), "episodes must map"),
    (dict(episodes={"dwa": 1}, envs=("usan/Moon-v0",)), "envs must be"),
    (dict(episodes={"dwa": 1}, seed=1000), "seed must be"),
    (dict(episodes={"dwa": 1}, frame_every=0), "frame_every"),
])
def test_bad_drive_configs_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DriveFramesConfig(**kwargs)


def test_drive_frames_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["dataset", "drive-frames", "--goal-seeker", "1", "--envs", "usan/Hallway-v0",
                              "--max-steps", "10", "--seed", "3", "--out", str(tmp_path / "d")])
    assert args.func(args) == 0
    ds = load_dataset(tmp_path / "d")
    assert len(ds) == 5 and set(ds.labels.tolist()) == {CLASS_NAMES.index("hallway")}
    assert "wrote 5 drive frames" in capsys.readouterr().out
    out = tmp_path / "replay.json"  # the shipped CNN and filter replayed on the recorded frames
    args = parser.parse_args(["eval-context", "--data", str(tmp_path / "d"), "--replay-filter", "--out", str(out)])
    assert args.func(args) == 0
    assert "filter replayed on 5 recorded frames of 1 episodes" in capsys.readouterr().out
    replay = json.loads(out.read_text())
    assert replay["all"]["frames"] == 5 and list(replay["per_driver"]) == ["goal_seeker"]
    assert replay["filter"]["confidence_edges"] == list(load_selector_config().context_filter.confidence_edges)
    with pytest.raises(ValueError, match="neither --tune-filter"):
        args = parser.parse_args(["eval-context", "--data", str(tmp_path / "d"), "--replay-filter", "--tune-filter"])
        args.func(args)


def test_dwell_time_counts_runs_within_episodes() -> None:
    labels = np.array([0, 0, 0, 1, 1, 1, 1, 1, 2, 2])
    assert dwell_time(labels, np.array([0]), 0.5) == pytest.approx(10 * 0.5 / 3)
    assert dwell_time(labels, np.array([0, 5]), 0.5) == pytest.approx(10 * 0.5 / 4)  # a cut ends a run


def test_drive_measurement_scores_raw_and_filtered_labels() -> None:
    out = measure_drive_context(("usan/Hallway-v0",), ("goal_seeker",), episodes=1, max_steps=20)
    r = out["per_env"]["usan/Hallway-v0"]
    assert r["frames"] == 10 and set(r["per_class"]) == {"hallway"}
    assert 0 <= r["accuracy_raw"] <= 1 and 0 <= r["accuracy_filtered"] <= 1
    assert r["changes_per_min"]["truth"] == 0.0 and out["all"]["frames"] == 10
    views = r["per_view"]
    low, high = r["accuracy_filtered_ci95"]  # one episode: the interval by episode is the point itself
    assert low == high == r["accuracy_filtered"]
    assert views["shows_region"]["frames"] + views["bare"]["frames"] == 10
    assert views["bare"]["frames"] == 0  # a hallway frame shows no room's content: it shows its region
    assert views["shows_region"]["filtered"] == r["accuracy_filtered"] and views["bare"]["raw"] is None
    assert out["seeds"] == [500000, 500000] and out["seeds"][0] in DEVELOPMENT and out["cnn_filter_ms"] > 0
    assert out["filter"]["doorway"]["max_gap"] == 1.6  # the shipped filter, its doorway model and hazards
    assert out["filter"]["doorway_hazard_per_frame"] > out["filter"]["hazard_per_frame"]
    with pytest.raises(ValueError, match="evaluation seed"):
        measure_drive_context(("usan/Hallway-v0",), ("goal_seeker",), episodes=1, seed=EVALUATION.start)


def test_the_usan_agent_filters_with_the_gaps_the_drive_records() -> None:
    """On a real drive the agent's context filter gets each frame's recorded doorway gap and its beliefs are the
    drive measurement's replay (CNN outputs, confidence bins, per-frame hazards)."""
    env = gym.make("usan/MultiContext-v0")
    try:
        agent = make_driver("usan", env, 7)
        classifier = agent.perception.context_classifier
        seen: list[tuple[float | None, np.ndarray]] = []
        predict = classifier.predict

        def logged(image: np.ndarray, doorway_gap: float | None = None):
            ctx, belief = predict(image, doorway_gap)
            seen.append((doorway_gap, belief))
            return ctx, belief

        classifier.predict = logged
        drive = drive_episode(env, agent, seed=drive_seed(3, "usan", "usan/MultiContext-v0", 0), frame_every=2,
                              max_steps=40)
    finally:
        env.close()
    assert np.allclose([g for g, _ in seen], drive.gaps)
    f = classifier.context_filter
    assert f.doorway is not None  # the shipped filter follows doorways
    probs = predict_probabilities(load_checkpoint(default_model_path())[0], drive.images)
    replay = filter_sequences(f.observations(probs.argmax(axis=1), probs.max(axis=1)), f.likelihood,
                              f.hazards(drive.gaps))
    assert np.allclose(replay, np.array([b for _, b in seen]), atol=1e-6)


def test_a_candidate_config_drives_the_usan_agent() -> None:
    """The drive measurement's ``config`` is the USAN driver's own (a candidate filter is measured on the
    drives it makes); without one the driver runs the shipped configuration."""
    candidate = load_selector_config().model_copy(update={"activity_zone": ()})
    env = gym.make("usan/Hallway-v0")
    try:
        driven = make_driver("usan", env, 7, candidate)
        shipped = make_driver("usan", env, 7)
    finally:
        env.close()
    assert driven.config is candidate and driven.config.activity_zone == ()
    assert shipped.config == load_selector_config() and shipped.config.activity_zone != ()


def test_a_filter_replayed_on_recorded_frames_is_scored_per_env_and_driver(frames) -> None:
    """The replay filters each recorded episode from the uniform belief with the agent's filter (hazards from the
    recorded gaps) and scores every env and driver on its own frames; a doorway filter needs the gaps."""
    probs = np.random.default_rng(0).dirichlet(np.full(4, 0.5), size=len(frames))
    episodes, period = frames.manifest["episodes"], 2 * SensorSpec().dt
    config = load_selector_config()
    out = replay_context_filter(probs, frames.labels, episodes, period, frames.shares, frames.gaps, config)
    cf = build_context_filter(config, period / config.perception.cnn_every)
    lengths = np.array([e["frames"] for e in episodes])
    env = np.repeat([e["env"] for e in episodes], lengths)
    assert sum(r["frames"] for r in out["per_env"].values()) == len(frames) == out["all"]["frames"]
    assert {d: r["frames"] for d, r in out["per_driver"].items()} == {
        d: int(lengths[[e["driver"] == d for e in episodes]].sum()) for d in ("goal_seeker", "dwa")}
    for name in ("usan/ArtGallery-v0", "usan/MultiContext-v0"):  # each env's episodes filtered on their own
        rows = env == name
        sub = [e for e in episodes if e["env"] == name]
        starts = np.concatenate([[0], np.cumsum([e["frames"] for e in sub])[:-1]])
        p = probs[rows]
        filtered = filter_sequences(cf.observations(p.argmax(axis=1), p.max(axis=1)), cf.likelihood,
                                    cf.hazards(frames.gaps[rows], starts), starts).argmax(axis=1)
        r = out["per_env"][name]
        assert r["accuracy_filtered"] == pytest.approx(np.mean(filtered == frames.labels[rows]))
        assert r["changes_per_min"]["filtered"] == pytest.approx(changes_per_minute(filtered, starts, period))
    assert out["filter"]["doorway"] is not None
    with pytest.raises(ValueError, match="doorway gaps"):
        replay_context_filter(probs, frames.labels, episodes, period, frames.shares, None, config)
    with pytest.raises(ValueError, match="episodes hold"):
        replay_context_filter(probs[:-1], frames.labels[:-1], episodes, period, frames.shares[:-1])


def test_drive_frame_sets_pool_into_one(frames, tmp_path: Path) -> None:
    """Two sets pooled keep every row, episode, gap and share in order, remap sources, and refuse what cannot
    be one set (the filter tuner's several --data folders)."""
    half = len(frames.manifest["episodes"]) // 2
    cut = sum(e["frames"] for e in frames.manifest["episodes"][:half])
    tail_sources = frames.manifest["sources"][::-1]  # the same names in another order
    tail = ImageDataset(frames.images[cut:], frames.labels[cut:], frames.seeds[cut:], frames.poses[cut:],
                        len(tail_sources) - 1 - frames.sources[cut:],
                        {**frames.manifest, "sources": tail_sources, "episodes": frames.manifest["episodes"][half:],
                         "seed": 9}, frames.shares[cut:], frames.gaps[cut:])
    pooled = concat_datasets([frames, tail], ["a", "b"])
    assert len(pooled) == len(frames) + len(tail) and len(pooled.manifest["episodes"]) == 4 + (4 - half)
    names = np.array(pooled.manifest["sources"])[pooled.sources]
    assert np.array_equal(names[len(frames):], np.array(frames.manifest["sources"])[frames.sources[cut:]])
    assert np.array_equal(pooled.gaps[len(frames):], frames.gaps[cut:]) and pooled.shares.shape == (len(pooled), 3)
    assert [p["seed"] for p in pooled.manifest["parts"]] == [2, 9] and pooled.manifest["frame_every"] == 2
    assert concat_datasets([frames]) is frames
    no_gaps = ImageDataset(tail.images, tail.labels, tail.seeds, tail.poses, tail.sources, tail.manifest, tail.shares)
    assert concat_datasets([frames, no_gaps]).gaps is None  # kept only when every part has them
    slower = ImageDataset(tail.images, tail.labels, tail.seeds, tail.poses, tail.sources,
                          {**tail.manifest, "frame_every": 3}, tail.shares, tail.gaps)
    with pytest.raises(ValueError, match=r"frame_every; got a: 2, b: 3"):
        concat_datasets([frames, slower], ["a", "b"])
    curated = ImageDataset(tail.images, tail.labels, tail.seeds, tail.poses, tail.sources,
                           {k: v for k, v in tail.manifest.items() if k != "episodes"})
    with pytest.raises(ValueError, match="kind"):
        concat_datasets([frames, curated])
    with pytest.raises(ValueError, match="image shape"):
        concat_datasets([frames, ImageDataset(tail.images[:, :8], tail.labels, tail.seeds, tail.poses, tail.sources,
                                              tail.manifest)])
    with pytest.raises(ValueError, match="at least one"):
        concat_datasets([])
