from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from usan_gym.agents.context_cnn import (
    CLASS_NAMES,
    Augmentation,
    ContextClassifier,
    ContextCNN,
    augment,
    classification_report,
    default_model_path,
    flicker_per_minute,
    load_checkpoint,
    rolling_mean,
    save_checkpoint,
    train_context,
)
from usan_gym.types import Context


@pytest.fixture(scope="module")
def tiny_data() -> object:
    from usan_gym.datasets.images import generate_images

    return generate_images("train", 8, size=32, seed=5, poses_per_reset=2)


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


def test_flip_augmentation_is_exact_and_identity_without_change() -> None:
    x = torch.rand(4, 3, 16, 16, generator=torch.Generator().manual_seed(1))
    g = torch.Generator().manual_seed(0)
    none = Augmentation(zoom=0, shear=0, shift=0, flip=0.0)
    torch.testing.assert_close(augment(x, none, g), x, atol=1e-5, rtol=0)
    flip = Augmentation(zoom=0, shear=0, shift=0, flip=1.0)
    torch.testing.assert_close(augment(x, flip, g), torch.flip(x, dims=[3]), atol=1e-5, rtol=0)
    full = augment(x, Augmentation(brightness=0.2, contrast=0.2), torch.Generator().manual_seed(3))
    again = augment(x, Augmentation(brightness=0.2, contrast=0.2), torch.Generator().manual_seed(3))
    torch.testing.assert_close(full, again)
    assert full.min() >= 0 and full.max() <= 1 and not torch.allclose(full, x)


def test_channel_shuffle_permutes_channels_and_saturation_keeps_grey() -> None:
    x = torch.rand(64, 3, 8, 8, generator=torch.Generator().manual_seed(2))
    geometric_off = dict(zoom=0, shear=0, shift=0, flip=0.0)
    out = augment(x, Augmentation(**geometric_off, channel_shuffle=1.0), torch.Generator().manual_seed(0))
    # every image is a channel permutation of its input, and several permutations occur
    perms = []
    for xi, oi in zip(x, out, strict=True):
        match = [int(torch.argmin(((xi - oc) ** 2).sum(dim=(1, 2)))) for oc in oi]
        torch.testing.assert_close(oi, xi[match])
        perms.append(tuple(match))
    assert len(set(perms)) >= 4
    kept = augment(x, Augmentation(**geometric_off, channel_shuffle=0.0), torch.Generator().manual_seed(0))
    torch.testing.assert_close(kept, x, atol=1e-5, rtol=0)
    grey = x.mean(dim=1, keepdim=True).expand_as(x).contiguous()
    desat = augment(grey, Augmentation(**geometric_off, saturation=0.5), torch.Generator().manual_seed(0))
    torch.testing.assert_close(desat, grey, atol=1e-5, rtol=0)  # a grey image has no saturation to change
    mid = 0.25 + 0.5 * x  # no pixel leaves [0, 1] at a factor of at most 1.5
    sat = augment(mid, Augmentation(**geometric_off, saturation=0.5), torch.Generator().manual_seed(0))
    torch.testing.assert_close(sat.mean(dim=1), mid.mean(dim=1), atol=1e-5, rtol=0)  # each pixel's grey kept
    assert not torch.allclose(sat, mid)


def test_training_continues_from_an_init_network(tiny_data: object) -> None:
    ds = tiny_data
    kw = dict(epochs=1, seed=0, batch_size=8, patience=100, dropout=0.0, augmentation=None)
    first = train_context(ds.images, ds.labels, ds.images, ds.labels, lr=2e-3, **kw)
    x = torch.from_numpy(ds.images[:4]).permute(0, 3, 1, 2).float() / 255.0
    # with a zero rate the continued network is the init network, normalization included
    same = train_context(ds.images, ds.labels, ds.images, ds.labels, lr=0.0, init=first.model, **kw)
    torch.testing.assert_close(same.model.predict_proba(x), first.model.predict_proba(x))
    torch.testing.assert_close(same.model.mean, first.model.mean)
    moved = train_context(ds.images, ds.labels, ds.images, ds.labels, lr=2e-3, init=first.model, **kw)
    assert not torch.allclose(moved.model.predict_proba(x), first.model.predict_proba(x))
    with pytest.raises(ValueError, match="init network"):
        train_context(ds.images, ds.labels, ds.images, ds.labels, init=ContextCNN(64), **kw)


def test_training_lowers_the_loss_and_is_seeded(tiny_data: object) -> None:
    ds = tiny_data
    kw = dict(epochs=8, seed=0, batch_size=8, lr=2e-3, patience=100, dropout=0.0, augmentation=None)
    res = train_context(ds.images, ds.labels, ds.images, ds.labels, **kw)
    losses = [h["loss"] for h in res.history]
    assert len(losses) == 8 and losses[-1] < 0.8 * losses[0]
    assert res.meta["metrics"]["val_accuracy"] > 0.4 and res.meta["input_size"] == 32
    assert res.meta["classes"] == list(CLASS_NAMES)
    again = train_context(ds.images, ds.labels, ds.images, ds.labels, **{**kw, "epochs": 2})
    assert [h["loss"] for h in again.history] == losses[:2]
    short = train_context(ds.images, ds.labels, ds.images, ds.labels, **{**kw, "max_steps": 1})
    assert len(short.history) == 1


def test_learning_rate_halves_on_a_plateau(tiny_data: object) -> None:
    ds = tiny_data
    # lr 1e-12: the weights do not move, so val accuracy never improves after epoch 1.
    kw = dict(epochs=5, seed=0, batch_size=16, lr=1e-12, patience=100, dropout=0.0, augmentation=None)
    plateau = train_context(ds.images, ds.labels, ds.images, ds.labels, lr_patience=2, **kw)
    assert [h["lr"] for h in plateau.history] == [1e-12, 1e-12, 1e-12, 5e-13, 5e-13]
    constant = train_context(ds.images, ds.labels, ds.images, ds.labels, lr_patience=0, **kw)
    assert {h["lr"] for h in constant.history} == {1e-12}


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
    torch.save({"state_dict": net.state_dict(), "meta": meta, "code": Augmentation()}, tmp_path / "pickled.pt")
    with pytest.raises(ValueError, match="corrupt"):
        load_checkpoint(tmp_path / "pickled.pt")  # weights_only refuses arbitrary objects


def test_classification_report_values() -> None:
    rep = classification_report(np.array([0, 0, 1, 1, 2, 3]), np.array([0, 1, 1, 1, 2, 2]))
    assert rep["accuracy"] == pytest.approx(4 / 6)
    assert rep["confusion"] == [[1, 1, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 1, 0]]
    a, h, v = rep["per_class"]["art_gallery"], rep["per_class"]["hallway"], rep["per_class"]["vending_machine"]
    assert (a["precision"], a["recall"]) == (1.0, 0.5) and a["f1"] == pytest.approx(2 / 3)
    assert h["precision"] == pytest.approx(2 / 3) and h["recall"] == 1.0
    assert v == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "support": 1}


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
    """A classifier whose per-frame probabilities come from a list (to test the smoothing alone)."""

    def __init__(self, frames: np.ndarray, window: int, hold: int = 1) -> None:
        super().__init__(ContextCNN(8), window=window, hold=hold)
        self.frames = list(frames)

    def probabilities(self, image: np.ndarray) -> np.ndarray:
        return self.frames.pop(0)


def test_classifier_smoothing_reduces_flicker_and_resets() -> None:
    frames = np.tile([[0.9, 0.1, 0, 0], [0.4, 0.6, 0, 0]], (20, 1))  # raw labels alternate 0, 1, 0, 1
    img = np.zeros((8, 8, 3), np.uint8)
    clf1, clf5 = _Scripted(frames, 1), _Scripted(frames, 5)
    raw = [clf1.predict(img)[0] for _ in range(40)]
    smooth = [clf5.predict(img)[0] for _ in range(40)]
    def changes(seq: list[Context]) -> int:
        return sum(a != b for a, b in zip(seq, seq[1:], strict=False))

    assert changes(raw) == 39 and changes(smooth) == 0
    assert smooth[-1] == Context.ART_GALLERY
    clf5.frames = [np.array([0, 0, 1.0, 0])]
    clf5.reset()
    ctx, probs = clf5.predict(img)
    assert ctx == Context.OTHER and probs.tolist() == [0, 0, 1.0, 0]


def test_classifier_resizes_any_image() -> None:
    torch.manual_seed(0)
    clf = ContextClassifier(ContextCNN(32), window=3)
    for shape in ((32, 32, 3), (64, 64, 3), (48, 80, 3)):
        ctx, probs = clf.predict(np.random.default_rng(0).integers(0, 256, shape, dtype=np.uint8))
        assert isinstance(ctx, Context) and probs.shape == (4,) and probs.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="uint8"):
        clf.predict(np.zeros((32, 32, 3), np.float32))
    with pytest.raises(ValueError):
        clf.predict(np.zeros((32, 32), np.uint8))


def test_shipped_model_classifies_fresh_renders() -> None:
    from usan_gym.datasets.images import generate_images

    assert default_model_path().is_file(), "agents/models/context_cnn.pt must ship with the package"
    clf = ContextClassifier.pretrained(window=1)
    assert clf.model.input_size == 64
    ds = generate_images("test", 10, size=64, seed=900, poses_per_reset=2)
    pred = clf.model.predict_proba(torch.from_numpy(ds.images).permute(0, 3, 1, 2).float() / 255).argmax(1)
    assert float((pred.numpy() == ds.labels).mean()) >= 0.85


def test_train_and_eval_commands(tiny_data: object, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from usan_gym.cli.context import register
    from usan_gym.datasets.images import save_dataset
    from usan_gym.experiments.bench import cnn_inference_ms

    save_dataset(tiny_data, tmp_path / "data" / "train")
    save_dataset(tiny_data, tmp_path / "data" / "val")
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["train-context", "--data", str(tmp_path / "data"), "--epochs", "1", "--seed", "0",
                              "--out", str(tmp_path / "m.pt")])
    assert args.func(args) == 0
    card = json.loads((tmp_path / "m.json").read_text())
    assert card["meta"]["epochs"] == 1 and len(card["history"]) == 1
    capsys.readouterr()
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data",
                              str(tmp_path / "data" / "val"), "--png", str(tmp_path / "cm.png"), "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"accuracy", "per_class", "confusion", "classes"}
    assert np.asarray(out["confusion"]).sum() == 32 and set(out["per_class"]) == set(CLASS_NAMES)
    assert (tmp_path / "cm.png").stat().st_size > 1000
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data",
                              str(tmp_path / "data" / "val"), "--png", str(tmp_path / "cm2.png")])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "Precision" in text and "accuracy" in text and "vending_machine" in text
    assert 0 < cnn_inference_ms(32, repeats=3) < 1000


def test_measure_flicker_on_a_short_drive() -> None:
    from usan_gym.experiments.perception import measure_flicker

    out = measure_flicker(steps=30, seed=0, windows=(1, 5))
    assert out["steps"] == 30 and out["seconds"] == pytest.approx(30 * 0.1)
    assert set(out["recall_raw"]) <= set(CLASS_NAMES) and out["recall_raw"]
    assert all(0.0 <= r <= 1.0 for r in out["recall_raw"].values())
    # Window 1 is no smoothing: the same labels as the raw CNN.
    assert out["smoothed"]["1"]["flicker_per_min"] == out["flicker_raw_per_min"]
    assert out["smoothed"]["1"]["accuracy"] == out["accuracy_raw"]
    # Holding the label can only remove changes.
    for w in ("1", "5"):
        assert out["smoothed"][w]["held_flicker_per_min"] <= out["smoothed"][w]["flicker_per_min"]
        assert 0.0 <= out["smoothed"][w]["held_accuracy"] <= 1.0


def test_label_hold_needs_a_persistent_new_leader() -> None:
    a, b = [0.9, 0.1, 0.0, 0.0], [0.1, 0.9, 0.0, 0.0]
    script = [a, a, b, b, a, b, b, b, b]
    image = np.zeros((8, 8, 3), np.uint8)
    labels = {}
    for hold in (1, 3):
        clf = _Scripted(np.array(script), window=1, hold=hold)
        labels[hold] = [clf.predict(image)[0] for _ in script]
    g, h = Context.ART_GALLERY, Context.HALLWAY
    assert labels[1] == [g, g, h, h, g, h, h, h, h]  # hold 1: the argmax every frame
    assert labels[3] == [g, g, g, g, g, g, g, h, h]  # two-frame blips are ignored; three in a row switch
    clf = _Scripted(np.array([b]), window=1, hold=3)
    assert clf.predict(image)[0] == h  # the first frame sets the label without waiting
    with pytest.raises(ValueError, match="hold"):
        _Scripted(np.array([a]), window=1, hold=0)
