import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from usan_gym.agents.formation import (
    CLASSES,
    FormationClassifier,
    circularity,
    features_of,
    fit_platt,
    group_people,
    leave_one_out,
    linearity,
    queue_core,
)
from usan_gym.datasets.formations import generate_formations, stratified_split


def ring(n: int, radius: float = 1.0, phase: float = 0.0) -> np.ndarray:
    a = phase + np.linspace(0, 2 * np.pi, n, endpoint=False)
    return radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def line(n: int, spacing: float = 1.0) -> np.ndarray:
    return np.stack([np.arange(n) * spacing, np.zeros(n)], axis=1)


def transform(points: np.ndarray, yaw: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return points @ np.array([[c, s], [-s, c]]) + np.asarray(shift)


SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


# ------------------------------------------------------------------------------ features


def test_circularity_zero_for_collinear_and_few_points():
    assert circularity(line(5)) == 0.0
    assert circularity(transform(line(6, 0.7), 0.9, (3.0, -2.0))) == 0.0
    assert circularity(np.array([[0.0, 0.0], [1.0, 1.0]])) == 0.0
    assert circularity(np.zeros((0, 2))) == 0.0
    assert circularity(np.ones((4, 2))) == 0.0  # coincident


def test_circularity_of_known_shapes():
    assert circularity(SQUARE) == pytest.approx(np.pi / 4, abs=1e-9)
    # Equilateral triangle: pi sqrt(3) / 9.
    assert circularity(ring(3)) == pytest.approx(np.pi * np.sqrt(3) / 9, abs=1e-9)
    # Regular n-gon: pi / (n tan(pi / n)).
    assert circularity(ring(40)) == pytest.approx(np.pi / (40 * np.tan(np.pi / 40)), abs=1e-9)
    assert circularity(ring(40)) > 0.99
    # Interior points do not change the hull.
    assert circularity(np.vstack([SQUARE, [[0.5, 0.5]]])) == pytest.approx(np.pi / 4)


def test_features_invariant_to_rotation_translation_order_and_scale():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(7, 2))
    moved = transform(pts, 1.234, (5.0, -3.0))[rng.permutation(7)] * 2.5
    assert circularity(moved) == pytest.approx(circularity(pts), abs=1e-9)
    assert linearity(moved) == pytest.approx(linearity(pts), abs=1e-9)


def test_linearity_line_one_ring_zero():
    assert linearity(line(4)) == pytest.approx(1.0)
    assert linearity(transform(line(5), 0.7, (1.0, 2.0))) == pytest.approx(1.0)
    assert linearity(ring(8)) == pytest.approx(0.0, abs=1e-12)
    assert linearity(SQUARE) == pytest.approx(0.0, abs=1e-12)
    # A 2:1 rectangle's corners: eigenvalues 1 and 0.25 -> 0.75.
    assert linearity(SQUARE * np.array([2.0, 1.0])) == pytest.approx(0.75)
    assert linearity(np.zeros((1, 2))) == 0.0


def test_paper_slope_would_not_be_rotation_invariant_but_ours_is():
    # A vertical queue: the least-squares slope is infinite; our linearity is simply 1.
    vertical = line(5)[:, ::-1]
    assert linearity(vertical) == pytest.approx(1.0)
    assert circularity(vertical) == 0.0


@pytest.mark.parametrize("bad", [np.array([[0.0, np.nan], [1.0, 1.0], [2.0, 0.0]]), np.zeros((3, 3)), np.zeros(4)])
def test_bad_points_raise(bad):
    with pytest.raises(ValueError):
        circularity(bad)
    with pytest.raises(ValueError):
        linearity(bad)


# ------------------------------------------------------------------------------ grouping


def test_grouping_separates_two_clusters_4m_apart():
    a = ring(4, 0.8)
    b = line(3, 1.0) + np.array([4.0 + 0.8, 0.0])  # nearest gap between clusters is 4 m
    groups = group_people(np.vstack([a, b]))
    assert [g.tolist() for g in groups] == [[0, 1, 2, 3], [4, 5, 6]]


def test_grouping_single_linkage_chains_and_singletons():
    chain = line(6, 1.5)  # every neighbour within 1.6 m: one group end to end (7.5 m long)
    assert [g.tolist() for g in group_people(chain, link_distance=1.6)] == [list(range(6))]
    far = np.array([[0.0, 0.0], [10.0, 0.0], [0.5, 0.0]])
    assert [g.tolist() for g in group_people(far)] == [[0, 2], [1]]
    assert group_people(np.zeros((0, 2))) == []
    with pytest.raises(ValueError):
        group_people(chain, link_distance=0.0)


def test_grouping_extra_links_join_people_whatever_their_distance():
    far = np.array([[0.0, 0.0], [10.0, 0.0], [0.5, 0.0]])
    links = np.zeros((3, 3), dtype=bool)
    links[0, 1] = True  # one direction is enough: the graph is undirected
    assert [g.tolist() for g in group_people(far, links=links)] == [[0, 1, 2]]
    with pytest.raises(ValueError, match="links"):
        group_people(far, links=np.zeros((2, 2), dtype=bool))


def test_default_link_distance_keeps_small_simulator_groups_whole():
    # 3 people on a radius-1.2 m circle with a 156 deg opening (the JoinGroup worst case): 1.87 m apart.
    a = np.radians([78.0, 180.0, 282.0])
    members = 1.2 * np.stack([np.cos(a), np.sin(a)], axis=1)
    assert len(group_people(members)) == 1


# ------------------------------------------------------------------------------ data + SVM


@pytest.fixture(scope="module")
def small_data():
    return generate_formations(160, seed=7)


def test_generator_is_balanced_deterministic_and_valid(small_data):
    again = generate_formations(160, seed=7)
    assert all(np.array_equal(a, b) for a, b in zip(small_data.samples, again.samples, strict=True))
    assert np.array_equal(small_data.labels, again.labels)
    other = generate_formations(160, seed=8)
    assert not all(len(a) == len(b) and np.allclose(a, b) for a, b in zip(small_data.samples, other.samples,
                                                                          strict=True))
    assert np.sum(small_data.labels == "queue") == np.sum(small_data.labels == "o_formation") == 80
    assert all(len(s) >= 3 and s.shape[1] == 2 for s in small_data.samples)
    assert small_data.members.min() >= 3 and small_data.members.max() <= 8
    queues = features_of([s for s, lab in zip(small_data.samples, small_data.labels, strict=True) if lab == "queue"])
    assert np.median(queues[:, 1]) > 0.95 and np.median(queues[:, 0]) < 0.1


def test_svm_separates_fresh_queues_from_circles(small_data):
    train, test = stratified_split(small_data.labels, 0.2, seed=7)
    assert len(test) == 32 and np.sum(small_data.labels[test] == "queue") == 16
    x = features_of(small_data.samples)
    clf = FormationClassifier.fit(x[train], small_data.labels[train], seed=7)
    accuracy = np.mean(clf.predict_features(x[test]) == small_data.labels[test])
    assert accuracy >= 0.98
    assert clf.platt_a < 0  # larger decision value = more queue-like
    proba = clf.proba_from_features(x[test])
    assert np.allclose(proba.sum(axis=1), 1.0)


def test_save_load_round_trip(tmp_path, small_data):
    x = features_of(small_data.samples)
    clf = FormationClassifier.fit(x, small_data.labels, seed=1, metadata={"note": "t"})
    path = clf.save(tmp_path / "m.json")
    back = FormationClassifier.load(path)
    assert np.array_equal(back.decision_values(x), clf.decision_values(x))
    assert np.array_equal(back.predict_features(x), clf.predict_features(x))
    assert back.predict_proba(ring(5)) == clf.predict_proba(ring(5))
    assert back.metadata == {"note": "t"}
    data = json.loads(path.read_text())
    assert isinstance(data["coef"][0], float) and data["classes"] == list(CLASSES)


def _write(tmp_path, text: str):
    p = tmp_path / "bad.json"
    p.write_text(text)
    return p


def test_corrupt_or_incompatible_file_raises_value_error(tmp_path):
    good = FormationClassifier.pretrained().to_dict()
    with pytest.raises(ValueError, match="corrupt JSON"):
        FormationClassifier.load(_write(tmp_path, '{"format": "usan_gym.formation_svm", '))
    with pytest.raises(ValueError, match="JSON object"):
        FormationClassifier.load(_write(tmp_path, "[1, 2]"))
    with pytest.raises(ValueError, match="not a formation SVM"):
        FormationClassifier.load(_write(tmp_path, json.dumps({**good, "format": "other"})))
    with pytest.raises(ValueError, match="format_version"):
        FormationClassifier.load(_write(tmp_path, json.dumps({**good, "format_version": 99})))
    with pytest.raises(ValueError, match="coef"):
        FormationClassifier.load(_write(tmp_path, json.dumps({**good, "coef": [1.0]})))
    with pytest.raises(ValueError, match="missing"):
        FormationClassifier.load(_write(tmp_path, json.dumps({k: v for k, v in good.items() if k != "platt_a"})))
    with pytest.raises(ValueError):
        FormationClassifier.load(_write(tmp_path, json.dumps(good).replace(str(good["intercept"]), "NaN", 1)))
    with pytest.raises(ValueError, match="classes"):
        FormationClassifier.load(_write(tmp_path, json.dumps({**good, "classes": ["queue", "o_formation"]})))
    with pytest.raises(FileNotFoundError):
        FormationClassifier.load(tmp_path / "missing.json")


def test_pretrained_predicts_queue_and_circle():
    clf = FormationClassifier.pretrained()
    rng = np.random.default_rng(3)
    queue = transform(line(5, 1.0), 2.0, (2.0, 1.0)) + rng.normal(0, 0.03, (5, 2))
    circle = ring(5, 1.0, 0.3) + np.array([3.0, 0.0]) + rng.normal(0, 0.03, (5, 2))
    assert clf.predict(queue) == "queue"
    assert clf.predict(circle) == "o_formation"
    label, confidence = clf.decision(circle)
    assert label == "o_formation" and confidence > 0.9
    proba = clf.predict_proba(queue)
    assert set(proba) == set(CLASSES) and proba["queue"] > 0.9 and sum(proba.values()) == pytest.approx(1.0)
    meta = clf.metadata
    assert meta["metrics"]["test"]["accuracy"] >= 0.99 and meta["samples"] >= 341
    with pytest.raises(ValueError):
        clf.predict(np.zeros((1, 2)))


def test_leave_one_out_drops_each_point_once():
    points = line(4) + np.array([0.0, 1.0])
    subsets = leave_one_out(points)
    assert subsets.shape == (4, 3, 2)
    for i, subset in enumerate(subsets):
        np.testing.assert_array_equal(subset, np.delete(points, i, axis=0))


def test_queue_core_finds_a_queue_behind_one_passer_by():
    clf = FormationClassifier.pretrained()
    queue = transform(line(5, 1.1), 0.7, (3.0, -1.0))
    passer_by = queue[2] + 1.4 * np.array([-np.sin(0.7), np.cos(0.7)])  # 1.4 m beside the middle member
    cluster = np.insert(queue, 3, passer_by, axis=0)
    assert clf.predict(cluster) == "o_formation"  # the whole cluster reads as a circle
    core = queue_core(clf, cluster, confidence=0.7)
    np.testing.assert_allclose(core, queue)
    assert queue_core(clf, cluster, confidence=0.7, max_outliers=0) is None


@pytest.mark.parametrize("members", [3, 4, 5, 6])
def test_queue_core_leaves_o_formations_alone(members):
    clf = FormationClassifier.pretrained()
    rng = np.random.default_rng(members)
    slots = members + 1  # one free slot, as a group the robot may join
    angles = np.arange(members) * 2 * np.pi / slots
    circle = 1.2 * np.stack([np.cos(angles), np.sin(angles)], axis=1) + rng.normal(0, 0.05, (members, 2))
    assert queue_core(clf, circle, confidence=0.7, max_outliers=2) is None


def test_platt_is_finite_on_separable_data():
    f = np.array([-3.0, -2.0, -1.5, 1.0, 2.0, 4.0])
    a, b = fit_platt(f, f > 0)
    assert np.isfinite(a) and np.isfinite(b) and a < 0
    with pytest.raises(ValueError):
        fit_platt(f, np.ones(6, dtype=bool))


def test_train_formation_command_writes_a_loadable_model(tmp_path, capsys):
    from usan_gym.cli.formation import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    out = tmp_path / "svm.json"
    args = parser.parse_args(["train-formation", "--samples", "60", "--seed", "2", "--out", str(out)])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert "precision" in printed and "test" in printed and "accuracy" in printed
    clf = FormationClassifier.load(out)
    assert clf.metadata["seed"] == 2 and clf.metadata["samples"] == 60
    assert set(clf.metadata["metrics"]) == {"train", "test"}


def test_agent_modules_do_not_import_the_simulator():
    code = ("import sys, usan_gym.agents.formation, usan_gym.agents.localization; "
            "print('pybullet' in sys.modules, any(m.startswith('usan_gym.envs') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
