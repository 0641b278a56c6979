from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

import usan_gym.agents.context_cnn as context_cnn
from usan_gym.agents.context_cnn import (
    CLASS_NAMES,
    ContextClassifier,
    ContextCNN,
    count_parameters,
    default_model_path,
    flicker_per_minute,
    load_checkpoint,
    network_class,
    predict_probabilities,
    rolling_mean,
    save_checkpoint,
)
from usan_gym.agents.context_filter import ContextFilter
from usan_gym.datasets.images import ImageDatasetConfig, generate_images
from usan_gym.types import Context


def test_architecture_is_the_papers() -> None:
    net = ContextCNN(64)
    convs = [m for m in net.modules() if isinstance(m, nn.Conv2d)]
    assert len(convs) == 8
    for i, c in enumerate(convs):
        assert c.out_channels == 32 and c.in_channels == (3 if i == 0 else 32)
        assert c.kernel_size == (3, 3) and c.stride == (1, 1) and c.padding == "same"
    feats = list(net.features)
    conv_index = [i for i, m in enumerate(feats) if isinstance(m, nn.Conv2d)]
    pools = [i for i, m in enumerate(feats) if isinstance(m, nn.MaxPool2d)]
    # A pool (then dropout) follows the ReLU of convs 2, 5 and 8.
    assert pools == [conv_index[k] + 2 for k in (1, 4, 7)]
    assert all(isinstance(feats[i + 1], nn.Dropout) for i in pools)
    assert all(feats[i].kernel_size == 2 for i in pools)
    assert all(isinstance(feats[i + 1], nn.ReLU) for i in conv_index)
    fcs = [m for m in net.classifier if isinstance(m, nn.Linear)]
    assert len(fcs) == 4 and fcs[0].in_features == 32 * 8 * 8 and fcs[-1].out_features == 4
    cls = list(net.classifier)
    i1, i2 = cls.index(fcs[0]), cls.index(fcs[1])
    assert [type(m) for m in cls[i1 + 1:i2]] == [nn.ReLU, nn.Dropout]
    assert sum(isinstance(m, nn.Dropout) for m in net.modules()) == 4
    assert sum(isinstance(m, nn.ReLU) for m in net.classifier) == 3  # fc1-fc3; fc4 feeds the softmax


@pytest.mark.parametrize("size,batch", [(64, 3), (256, 2)])
def test_probabilities_shape_and_sum(size: int, batch: int) -> None:
    torch.manual_seed(0)
    net = ContextCNN(size).eval()
    x = torch.rand(batch, 3, size, size)
    logits = net(x)
    probs = net.predict_proba(x)
    assert logits.shape == (batch, 4) and probs.shape == (batch, 4)
    torch.testing.assert_close(probs.sum(dim=1), torch.ones(batch))
    assert torch.all(probs > 0)
    with pytest.raises(ValueError, match="expects"):
        net(torch.rand(1, 3, size // 2, size // 2))


def test_bad_constructor_arguments() -> None:
    with pytest.raises(ValueError, match="multiple of 8"):
        ContextCNN(60)
    with pytest.raises(ValueError, match="fc"):
        ContextCNN(64, fc=(10, 10))












def test_checkpoint_round_trip_and_errors(tmp_path: Path) -> None:
    torch.manual_seed(1)
    net = ContextCNN(32, mean=(0.4, 0.5, 0.6), std=(0.2, 0.25, 0.3)).eval()
    meta = {"classes": list(CLASS_NAMES), "input_size": 32, "fc": list(net.fc_widths), "dropout": 0.25,
            "normalization": {"mean": [0.4, 0.5, 0.6], "std": [0.2, 0.25, 0.3]}, "seed": 1, "epochs": 0,
            "metrics": {}, "version": 1}
    path = save_checkpoint(net, meta, tmp_path / "m.pt")
    back, back_meta = load_checkpoint(path)
    x = torch.rand(3, 3, 32, 32)
    torch.testing.assert_close(back(x), net(x), rtol=0, atol=0)
    assert back_meta == meta
    with pytest.raises(ValueError, match="input size"):
        load_checkpoint(path, input_size=64)
    with pytest.raises(ValueError, match="classes"):
        load_checkpoint(path, classes=("a", "b", "c", "d"))
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00garbage" * 10)
    with pytest.raises(ValueError, match="corrupt"):
        load_checkpoint(bad)
    save_checkpoint(net, {**meta, "fc": [16, 16, 16]}, tmp_path / "fc.pt")
    with pytest.raises(ValueError, match="do not fit"):
        load_checkpoint(tmp_path / "fc.pt")
    save_checkpoint(net, {k: v for k, v in meta.items() if k != "classes"}, tmp_path / "nometa.pt")
    with pytest.raises(ValueError, match="lacks"):
        load_checkpoint(tmp_path / "nometa.pt")
    torch.save({"state_dict": net.state_dict(), "meta": meta, "code": Context.HALLWAY}, tmp_path / "pickled.pt")
    with pytest.raises(ValueError, match="corrupt"):
        load_checkpoint(tmp_path / "pickled.pt")  # weights_only refuses arbitrary objects




def test_rolling_mean_and_flicker_on_a_flickering_sequence() -> None:
    rng = np.random.default_rng(0)
    t = 300
    probs = np.full((t, 4), 0.1)
    probs[:, 0] = 0.7
    flick = rng.random(t) < 0.3  # 30 % of frames a wrong class wins
    probs[flick] = [0.25, 0.55, 0.1, 0.1]
    smooth = rolling_mean(probs, 5)
    naive = np.array([probs[max(0, i - 4):i + 1].mean(axis=0) for i in range(t)])
    np.testing.assert_allclose(smooth, naive)
    raw_rate = flicker_per_minute(probs.argmax(1), 0.1)
    smooth_rate = flicker_per_minute(smooth.argmax(1), 0.1)
    assert raw_rate > 50 and smooth_rate < 0.2 * raw_rate
    assert flicker_per_minute(np.array([0, 0, 1, 1, 0, 0]), 10.0) == pytest.approx(2 / 1.0)
    with pytest.raises(ValueError):
        rolling_mean(probs, 0)


class _Scripted(ContextClassifier):
    """A classifier whose per-frame probabilities come from a list (to test the filter wiring alone)."""

    def __init__(self, frames: np.ndarray, context_filter: ContextFilter | None = None) -> None:
        super().__init__(ContextCNN(8), context_filter=context_filter)
        self.frames = list(frames)

    def probabilities(self, image: np.ndarray) -> np.ndarray:
        return self.frames.pop(0)


def test_classifier_filter_holds_through_flicker_and_resets() -> None:
    frames = np.tile([[0.9, 0.1, 0, 0], [0.9, 0.1, 0, 0], [0.4, 0.6, 0, 0]], (20, 1))  # raw: 0, 0, 1, ...
    img = np.zeros((8, 8, 3), np.uint8)
    confusion = np.array([[0.6, 0.4, 0, 0], [0.05, 0.9, 0.05, 0], [0, 0.1, 0.9, 0], [0, 0, 0.1, 0.9]])
    raw_clf, filtered_clf = _Scripted(frames), _Scripted(frames, ContextFilter(confusion, 0.2, 14.0))
    raw = [raw_clf.predict(img)[0] for _ in range(60)]
    filtered = [filtered_clf.predict(img)[0] for _ in range(60)]

    def changes(seq: list[Context]) -> int:
        return sum(a != b for a, b in zip(seq, seq[1:], strict=False))

    assert changes(raw) == 39 and changes(filtered) == 0 and filtered[-1] == Context.ART_GALLERY
    filtered_clf.frames = [np.array([0, 0, 1.0, 0])]
    filtered_clf.reset()
    ctx, belief = filtered_clf.predict(img)
    assert ctx == Context.OTHER and belief.sum() == pytest.approx(1.0)  # a fresh belief follows the first frame
    with pytest.raises(ValueError, match="contexts"):
        ContextClassifier(ContextCNN(8), ContextFilter(np.eye(3), 0.2, 14.0))


def test_the_agent_filters_the_same_observations_as_the_drive_measurement() -> None:
    """ContextClassifier.predict (the agent, frame by frame) and measure_drive_context (a batch replay) must
    give the filter the same (label, confidence bin) observations, so the measured accuracy is the agent's."""
    from usan_gym.agents.context_filter import filter_sequences

    torch.manual_seed(3)
    model = ContextCNN(32)
    images = np.random.default_rng(3).integers(0, 256, (24, 32, 32, 3), dtype=np.uint8)
    probs = predict_probabilities(model, images)
    edges = (float(np.median(probs.max(axis=1))),)  # both bins hold frames
    confusion = np.random.default_rng(4).uniform(1, 10, (4, 8))
    offline_filter = ContextFilter(confusion, 0.2, 14.0, evidence_weight=0.5, confidence_edges=edges)
    offline = filter_sequences(offline_filter.observations(probs.argmax(axis=1), probs.max(axis=1)),
                               offline_filter.likelihood, offline_filter.h)
    clf = ContextClassifier(model, ContextFilter(confusion, 0.2, 14.0, evidence_weight=0.5, confidence_edges=edges))
    online = np.array([clf.predict(image)[1] for image in images])
    assert np.allclose(online, offline)
    # Reading every frame as sure (the confidence lost on the way) would give other beliefs.
    sure = filter_sequences(offline_filter.observations(probs.argmax(axis=1), np.ones(len(probs))),
                            offline_filter.likelihood, offline_filter.h)
    assert not np.allclose(online, sure)


def test_classifier_resizes_any_image() -> None:
    torch.manual_seed(0)
    clf = ContextClassifier(ContextCNN(32))
    for shape in ((32, 32, 3), (64, 64, 3), (48, 80, 3)):
        ctx, probs = clf.predict(np.random.default_rng(0).integers(0, 256, shape, dtype=np.uint8))
        assert isinstance(ctx, Context) and probs.shape == (4,) and probs.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="uint8"):
        clf.predict(np.zeros((32, 32, 3), np.float32))
    with pytest.raises(ValueError):
        clf.predict(np.zeros((32, 32), np.uint8))


def test_shipped_model_classifies_fresh_renders() -> None:
    assert default_model_path().is_file(), "agents/models/context_cnn.pt must ship with the package"
    clf = ContextClassifier.pretrained()
    assert clf.model.input_size == 64
    ds = generate_images(ImageDatasetConfig("test", 10, size=64, seed=900, poses_per_reset=2))
    pred = clf.model.predict_proba(torch.from_numpy(ds.images).permute(0, 3, 1, 2).float() / 255).argmax(1)
    assert float((pred.numpy() == ds.labels).mean()) >= 0.85


def test_the_network_class_is_made_once_and_pickles_by_name() -> None:
    assert ContextCNN is network_class() is context_cnn.ContextCNN
    net = ContextCNN(8)
    assert isinstance(net, nn.Module) and type(net).__qualname__ == "ContextCNN"
    assert type(pickle.loads(pickle.dumps(net))) is ContextCNN
    assert count_parameters(net) == sum(p.numel() for p in net.parameters())
    with pytest.raises(AttributeError, match="no attribute"):
        _ = context_cnn.NoSuchName


def test_importing_the_inference_side_does_not_load_torch() -> None:
    """The agent imports this module whatever its perception; only building a network loads torch."""
    code = ("import sys, usan_gym.agents.context_cnn as c, usan_gym.experiments.perception; "
            "print('torch' in sys.modules); c.network_class(); print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "True"]
