"""The context filter: a discrete Bayes filter over the visual contexts (usan_gym.agents.context_filter)."""

from __future__ import annotations

import numpy as np
import pytest

from usan_gym.agents.context_filter import (
    ContextFilter,
    Doorway,
    check_confidence_edges,
    confidence_confusion,
    doorway_gap,
    filter_sequences,
    filter_step,
    hazard,
    near_doorway,
    observation_index,
    observation_model,
)
from usan_gym.agents.selector import load_selector_config
from usan_gym.agents.usan_agent import build_context_filter

#: A drive-like confusion (rows true art_gallery, hallway, other, vending_machine; columns the CNN's label):
#: a gallery's frames often read as hallway or other (its side walls), a hallway's almost never as a gallery.
DRIVE_CONFUSION = np.array([[50, 30, 18, 2], [1, 90, 8, 1], [2, 20, 72, 6], [2, 20, 25, 53]], dtype=float)
ART, HALL, OTHER, VEND = range(4)


def _filter(dwell: float = 14.0) -> ContextFilter:
    return ContextFilter(DRIVE_CONFUSION, frame_period=0.2, dwell_time=dwell)


def test_it_converges_on_a_steady_context() -> None:
    f = _filter()
    rng = np.random.default_rng(0)
    likelihood = observation_model(DRIVE_CONFUSION)
    for true in range(4):  # labels drawn from the confusion row of the true context
        f.reset()
        labels = rng.choice(4, size=150, p=likelihood[true] / likelihood[true].sum())
        beliefs = np.array([f.update(z) for z in labels])
        assert np.allclose(beliefs.sum(axis=1), 1.0)
        assert np.mean(beliefs[50:].argmax(axis=1) == true) > 0.9, true
    steady = f.steady_belief(HALL)
    assert steady.argmax() == HALL and steady[HALL] > 0.99
    # The transition keeps every context reachable: at least h / (K - 1) before each update.
    assert steady.min() > 0


def test_it_holds_through_a_short_misclassification_burst() -> None:
    f = _filter()
    for _ in range(60):
        f.update(ART)
    burst = [f.update(HALL) for _ in range(3)] + [f.update(OTHER) for _ in range(3)]
    assert all(b.argmax() == ART for b in burst)
    # The raw labels would have switched twice; a rolling vote of 5 frames would have too.
    assert f.switch_frames(ART, HALL) > 3 and f.switch_frames(ART, OTHER) > 3


def test_it_switches_within_a_bounded_number_of_frames() -> None:
    f = _filter()
    bound = max(f.switch_frames(a, b) for a in range(4) for b in range(4) if a != b)
    assert bound <= 15  # 3 s at 5 CNN frames per second
    for a, b in [(ART, HALL), (HALL, VEND), (OTHER, ART), (VEND, OTHER)]:
        f.reset()
        for _ in range(100):
            f.update(a)
        n = next(i for i in range(1, 100) if f.update(b).argmax() == b)
        assert n == f.switch_frames(a, b) <= bound
    # A shorter dwell time (contexts change more often) switches sooner.
    assert _filter(dwell=2.0).switch_frames(ART, HALL) < f.switch_frames(ART, HALL)


def test_a_smaller_evidence_weight_holds_longer_and_switches_later() -> None:
    plain, tempered_filter = _filter(), ContextFilter(DRIVE_CONFUSION, 0.2, 14.0, evidence_weight=0.3)
    for a, b in [(ART, HALL), (OTHER, VEND), (HALL, ART)]:
        assert tempered_filter.switch_frames(a, b) > plain.switch_frames(a, b)
    np.testing.assert_allclose(tempered_filter.likelihood, plain.likelihood ** 0.3)


def test_vectorized_sequences_match_the_stateful_filter() -> None:
    f = _filter()
    rng = np.random.default_rng(1)
    labels = rng.integers(0, 4, 90)
    starts = np.array([0, 30, 55])
    batch = filter_sequences(labels, f.likelihood, f.h, starts)
    one_by_one = []
    for t, z in enumerate(labels):
        if t in starts:
            f.reset()
        one_by_one.append(f.update(int(z)))
    np.testing.assert_allclose(batch, np.array(one_by_one), atol=1e-12)
    two = filter_step(np.full((2, 4), 0.25), np.array([ART, VEND]), f.likelihood, f.h)
    assert two[0].argmax() == ART and two[1].argmax() == VEND


def test_observation_model_normalizes_and_floors() -> None:
    lik = observation_model([[2, 2, 0, 0], [0, 4, 0, 0], [0, 0, 1, 0], [0, 0, 0, 3]], floor=0.01)
    assert lik[0].tolist() == [0.5, 0.5, 0.01, 0.01] and lik[1, 1] == 1.0


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(confusion=np.ones((4, 3))), "square"),
    (dict(confusion=[[1, 0], [0, 0]]), "positive sum"),
    (dict(confusion=[[1, -1], [0, 1]]), "non-negative"),
    (dict(confusion=[[1, np.nan], [0, 1]]), "finite"),
    (dict(floor=0.3), "floor must be in"),
    (dict(floor=0.0), "floor must be in"),
    (dict(frame_period=0.0), "frame_period > 0"),
    (dict(dwell_time=0.1), "dwell_time > frame_period"),
    (dict(evidence_weight=0.0), "evidence weight"),
    (dict(evidence_weight=1.5), "evidence weight"),
])
def test_bad_parameters_raise_clear_errors(kwargs: dict, match: str) -> None:
    args = dict(confusion=DRIVE_CONFUSION, frame_period=0.2, dwell_time=14.0) | kwargs
    with pytest.raises(ValueError, match=match):
        ContextFilter(**args)
    with pytest.raises(ValueError, match="label"):
        _filter().update(4)
    assert hazard(0.2, 14.0) == pytest.approx(0.2 / 14.0)


def test_the_shipped_filter_holds_and_switches() -> None:
    """The agent's filter (configs/agents/usan.yaml): the measured confusion, one frame per cnn_every steps."""
    config = load_selector_config()
    f = build_context_filter(config, dt=0.1)
    assert f.h == pytest.approx(config.perception.cnn_every * 0.1 / config.context_filter.dwell_time)
    switch = np.array([[f.switch_frames(a, b) for b in range(4)] for a in range(4)])
    off = switch[~np.eye(4, dtype=bool)]
    assert off.min() >= 2 and off.max() <= 25  # one stray frame never switches; a real change does within 5 s


#: The drive-like confusion split by confidence (edge 0.9): each label's frames in two columns, unsure then
#: sure. Sure frames are almost always right; unsure ones are mostly the errors.
BINNED_CONFUSION = np.array([[10, 40, 28, 2, 16, 2, 2, 0], [1, 0, 20, 70, 7, 1, 1, 0],
                             [2, 0, 18, 2, 22, 50, 6, 0], [2, 0, 18, 2, 20, 5, 13, 40]], dtype=float)


def test_observation_index_bins_by_the_top_probability() -> None:
    labels, conf = np.array([0, 0, 3, 2, 1]), np.array([0.5, 0.95, 0.9, 0.89, 1.0])
    assert observation_index(labels, conf).tolist() == [0, 0, 3, 2, 1]  # no edges: the label alone
    assert observation_index(labels, conf, (0.9,)).tolist() == [0, 1, 7, 4, 3]  # label x 2 + (conf >= 0.9)
    assert observation_index(labels, conf, (0.6, 0.9)).tolist() == [0, 2, 11, 7, 5]


def test_confidence_confusion_counts_every_frame_once() -> None:
    probs = np.array([[0.95, 0.05, 0, 0], [0.5, 0.4, 0.1, 0], [0.1, 0.8, 0.1, 0], [0, 0, 0.05, 0.95]])
    counts = confidence_confusion(np.array([0, 0, 2, 3]), probs, (0.9,))
    assert counts.shape == (4, 8) and counts.sum() == 4
    assert counts[0, 1] == 1 and counts[0, 0] == 1 and counts[2, 2] == 1 and counts[3, 7] == 1
    # Summed over the bins it is the label-only confusion.
    plain = confidence_confusion(np.array([0, 0, 2, 3]), probs)
    assert np.array_equal(counts.reshape(4, 4, 2).sum(axis=2), plain)


def test_a_sure_frame_moves_the_belief_more_than_an_unsure_one() -> None:
    f = ContextFilter(BINNED_CONFUSION, 0.2, 14.0, confidence_edges=(0.9,))
    for _ in range(60):
        f.update(ART, 0.99)
    held = f.belief.copy()
    unsure = [f.update(HALL, 0.6) for _ in range(8)]
    assert all(b.argmax() == ART for b in unsure)  # a gallery's side walls read as hallway, unsure
    f.belief = held.copy()
    sure = [f.update(HALL, 0.99) for _ in range(8)]
    assert sure[-1].argmax() == HALL and sure[-1][HALL] > unsure[-1][HALL] + 0.5
    assert f.switch_frames(ART, HALL) < f.switch_frames(ART, HALL, confidence=0.6)


def test_binned_filter_sequences_match_frame_by_frame_updates() -> None:
    f = ContextFilter(BINNED_CONFUSION, 0.2, 14.0, evidence_weight=0.3, confidence_edges=(0.9,))
    rng = np.random.default_rng(1)
    labels, conf = rng.integers(0, 4, 40), rng.uniform(0.3, 1.0, 40)
    batch = filter_sequences(f.observations(labels, conf), f.likelihood, f.h, np.array([0, 25]))
    f.reset()
    one = [f.update(z, c) for z, c in zip(labels[:25], conf[:25], strict=True)]
    f.reset()
    one += [f.update(z, c) for z, c in zip(labels[25:], conf[25:], strict=True)]
    assert np.allclose(batch, np.array(one))


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(confidence_edges=(0.9,)), "K x 2"),  # a (4, 4) confusion with one edge
    (dict(confidence_edges=(0.9, 0.5), confusion=np.ones((4, 12))), "strictly increasing"),
    (dict(confidence_edges=(0.0,), confusion=np.ones((4, 8))), r"\(0, 1\)"),
    (dict(confidence_edges=(float("nan"),), confusion=np.ones((4, 8))), r"\(0, 1\)"),
    (dict(confidence_edges=(0.9,), confusion=np.ones((4, 8)), floor=0.2), "floor must be in"),
])
def test_bad_confidence_bins_raise_clear_errors(kwargs: dict, match: str) -> None:
    args = dict(confusion=DRIVE_CONFUSION, frame_period=0.2, dwell_time=14.0) | kwargs
    with pytest.raises(ValueError, match=match):
        ContextFilter(**args)


def test_a_binned_filter_needs_a_real_confidence() -> None:
    f = ContextFilter(BINNED_CONFUSION, 0.2, 14.0, confidence_edges=(0.9,))
    for bad in (1.5, -0.1, float("nan")):
        with pytest.raises(ValueError, match="confidence"):
            f.update(ART, bad)
    with pytest.raises(ValueError, match="needs it"):  # a forgotten confidence must not pass for a sure frame
        f.update(ART)
    assert np.allclose(_filter().update(ART), _filter().update(ART, 0.3))  # without bins it is not read
    assert check_confidence_edges([0.5, 0.9]) == (0.5, 0.9)
    # An edge is in the bin above it (the agent's float32 softmax of exactly 0.9 is 0.89999998: below).
    assert observation_index(np.array([1, 1]), np.array([0.9, np.float32(0.9)]), (0.9,)).tolist() == [3, 2]


def test_unsure_hallway_reads_are_weak_evidence_in_the_shipped_filter() -> None:
    """A "hallway" read below the lowest confidence edge weighs what the measured column says, less than a sure
    read: a sure read switches a room to the hallway within 2 s, unsure ones take longer than that, and a column
    that is alike in every row moves nothing."""
    f = build_context_filter(load_selector_config(), dt=0.1)
    assert f.edges  # the shipped filter reads the CNN's confidence
    unsure = 0.5 * f.edges[0]
    for source in (ART, OTHER, VEND):
        assert f.switch_frames(source, HALL) <= 10 < f.switch_frames(source, HALL, confidence=unsure)
    column = f.observations(np.array([HALL]), np.array([unsure]))[0]
    flat = f.likelihood.copy()
    flat[:, column] = flat[:, column].mean()  # unsure hallway reads made equally likely in every context
    b = f.steady_belief(ART)[None]
    for _ in range(50):  # 10 s of them
        b = filter_step(b, np.array([column]), flat, f.h)
    assert b[0].argmax() == ART


def _scan(left: float = 10.0, right: float = 10.0, front: float = 10.0) -> np.ndarray:
    """A 271-beam, 270 deg scan: ``left`` / ``right`` on the beams 45-135 deg off the heading, ``front`` ahead."""
    bearings = np.linspace(-135.0, 135.0, 271)
    scan = np.full(271, front)
    scan[(bearings >= 45) & (bearings <= 135)] = left
    scan[(bearings <= -45) & (bearings >= -135)] = right
    return scan


def test_the_doorway_gap_adds_the_nearest_returns_on_each_side() -> None:
    fov = np.radians(270.0)
    assert doorway_gap(_scan(0.72, 0.72, front=0.3), fov) == pytest.approx([1.44])  # a door; what is ahead is not
    scans = np.stack([_scan(1.0, 1.5), _scan(0.7, 10.0)])
    scans[0, 200] = 0.4  # one near return on the left (a jamb at 65 deg)
    assert doorway_gap(scans, fov) == pytest.approx([1.9, 10.7])
    with pytest.raises(ValueError, match="45-135 deg"):
        doorway_gap(np.full(61, 5.0), np.radians(60.0))  # a 60 deg scan sees nothing to its sides


def test_near_doorway_holds_after_a_doorway_frame_and_not_across_episodes() -> None:
    gaps = np.array([3.0, 1.4, 3.0, 3.0, 3.0, 1.5, 3.0, 3.0])
    assert near_doorway(gaps, 1.6, 2).tolist() == [False, True, True, False, False, True, True, False]
    assert near_doorway(gaps, 1.6, 1).tolist() == [False, True, False, False, False, True, False, False]
    # an episode starting at frame 2 does not inherit the doorway of frame 1
    assert near_doorway(gaps, 1.6, 3, np.array([0, 2])).tolist() == [False, True, False, False, False, True, True,
                                                                     True]


def test_a_doorway_model_switches_fast_at_doors_and_holds_in_rooms() -> None:
    """Against one hazard everywhere, a doorway's hazard switches sooner and a room's holds a wrong run longer."""
    plain = ContextFilter(DRIVE_CONFUSION, 0.2, 14.0, evidence_weight=0.3)
    door = ContextFilter(DRIVE_CONFUSION, 0.2, 600.0, evidence_weight=0.3, doorway=Doorway(1.6, 1.0, 3.0))
    assert door.hold_frames == 5 and door.door_h == pytest.approx(0.2 / 3.0) and door.h == pytest.approx(0.2 / 600)
    fast, slow = door.switch_frames(HALL, ART, at_doorway=True), door.switch_frames(HALL, ART)
    assert fast < plain.switch_frames(HALL, ART) < slow


def test_doorway_filter_updates_match_the_replayed_sequences() -> None:
    """The agent's frame-by-frame beliefs with gaps are the drive measurement's replay with per-frame hazards."""
    f = ContextFilter(DRIVE_CONFUSION, 0.2, 600.0, evidence_weight=0.5, doorway=Doorway(1.6, 1.0, 3.0))
    rng = np.random.default_rng(3)
    labels, gaps = rng.integers(0, 4, 60), rng.choice([1.4, 2.5, 3.0], 60, p=[0.1, 0.45, 0.45])
    starts = np.array([0, 33])
    batch = filter_sequences(labels, f.likelihood, f.hazards(gaps, starts), starts)
    one = []
    for lo, hi in ((0, 33), (33, 60)):
        f.reset()
        one += [f.update(z, doorway_gap=g) for z, g in zip(labels[lo:hi], gaps[lo:hi], strict=True)]
    assert np.allclose(batch, np.array(one))
    # a constant hazard array is the scalar hazard
    assert np.allclose(filter_sequences(labels, f.likelihood, np.full(60, f.h), starts),
                       filter_sequences(labels, f.likelihood, f.h, starts))


def test_a_doorway_filter_needs_the_gap() -> None:
    f = ContextFilter(DRIVE_CONFUSION, 0.2, 600.0, doorway=Doorway(1.6, 1.0, 3.0))
    with pytest.raises(ValueError, match="doorway_gap"):
        f.update(ART)
    with pytest.raises(ValueError, match="doorway_gap"):
        f.update(ART, doorway_gap=float("nan"))
    with pytest.raises(ValueError, match="doorway gap"):
        f.hazards(None)
    with pytest.raises(ValueError, match="must be positive"):
        Doorway(1.6, 0.0, 3.0)
    assert _filter().hazards(None) == _filter().h  # no model: one hazard, no gap needed
