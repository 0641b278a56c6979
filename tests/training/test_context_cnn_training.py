"""The context CNN's training loop, augmentation, evaluation and the train-context / eval-context commands."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from usan_gym.agents.context_cnn import CLASS_NAMES, ContextCNN, load_checkpoint, predict_probabilities
from usan_gym.cli.context import register
from usan_gym.datasets.image_store import ImageDataset, save_dataset
from usan_gym.datasets.images import ImageDatasetConfig, generate_images
from usan_gym.experiments.bench import cnn_inference_ms
from usan_gym.training.context_cnn import (
    UNSURE,
    Augmentation,
    ContextTrainConfig,
    augment,
    channel_stats,
    evaluate,
    frame_loss,
    load_datasets,
    train_context,
    train_context_files,
)


@pytest.fixture(scope="module")
def tiny_data() -> ImageDataset:
    return generate_images(ImageDatasetConfig("train", 8, size=32, seed=5, poses_per_reset=2))


def _train(ds: ImageDataset, **settings: object) -> object:
    """train_context on the set itself (train = val), the remaining arguments being ContextTrainConfig's."""
    init = settings.pop("init", None)
    return train_context(ds.images, ds.labels, ds.images, ds.labels, ContextTrainConfig(**settings), init=init)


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


def test_channel_stats_normalize_the_network_input(tiny_data: ImageDataset) -> None:
    mean, std = channel_stats(tiny_data.images)
    x = tiny_data.images.reshape(-1, 3) / 255.0
    np.testing.assert_allclose(mean, x.mean(axis=0))
    np.testing.assert_allclose(std, x.std(axis=0))
    assert channel_stats(np.full((2, 4, 4, 3), 7, np.uint8))[1] == [1e-3] * 3  # a flat image keeps std > 0
    res = _train(tiny_data, epochs=1, batch_size=16, augmentation=None)
    np.testing.assert_allclose(res.model.mean.flatten().numpy(), mean, rtol=1e-6)
    assert res.meta["normalization"] == {"mean": mean, "std": std}


def test_training_continues_from_an_init_network(tiny_data: ImageDataset) -> None:
    ds = tiny_data
    kw = dict(epochs=1, seed=0, batch_size=8, patience=100, dropout=0.0, augmentation=None)
    first = _train(ds, lr=2e-3, **kw)
    x = torch.from_numpy(ds.images[:4]).permute(0, 3, 1, 2).float() / 255.0
    # with a zero rate the continued network is the init network, normalization included
    same = _train(ds, lr=0.0, init=first.model, **kw)
    torch.testing.assert_close(same.model.predict_proba(x), first.model.predict_proba(x))
    torch.testing.assert_close(same.model.mean, first.model.mean)
    moved = _train(ds, lr=2e-3, init=first.model, **kw)
    assert not torch.allclose(moved.model.predict_proba(x), first.model.predict_proba(x))
    with pytest.raises(ValueError, match="init network"):
        _train(ds, init=ContextCNN(64), **kw)


def test_training_lowers_the_loss_and_is_seeded(tiny_data: ImageDataset) -> None:
    ds = tiny_data
    kw = dict(epochs=8, seed=0, batch_size=8, lr=2e-3, patience=100, dropout=0.0, augmentation=None)
    res = _train(ds, **kw)
    losses = [h["loss"] for h in res.history]
    assert len(losses) == 8 and losses[-1] < 0.8 * losses[0]
    assert res.meta["metrics"]["val_accuracy"] > 0.4 and res.meta["input_size"] == 32
    assert res.meta["classes"] == list(CLASS_NAMES)
    again = _train(ds, **{**kw, "epochs": 2})
    assert [h["loss"] for h in again.history] == losses[:2]
    short = _train(ds, **{**kw, "max_steps": 1})
    assert len(short.history) == 1


def test_early_stopping_keeps_the_best_epoch(tiny_data: ImageDataset) -> None:
    ds = tiny_data
    saved = []
    res = train_context(ds.images, ds.labels, ds.images, ds.labels,
                        ContextTrainConfig(epochs=12, seed=0, batch_size=8, lr=2e-3, patience=2, augmentation=None),
                        on_best=lambda model, meta: saved.append(meta["best_epoch"]))
    val = [h["val_accuracy"] for h in res.history]
    best = res.meta["best_epoch"]
    assert val[best - 1] == max(val) and val.index(max(val)) == best - 1  # ties go to the earlier epoch
    assert saved[-1] == best and saved == sorted(saved)  # on_best sees every improvement, the best last
    # it stopped `patience` epochs after its best one, or ran out of epochs
    assert len(res.history) == min(12, best + 2)
    assert evaluate(res.model, ds.images, ds.labels)["accuracy"] == pytest.approx(max(val))


def test_learning_rate_halves_on_a_plateau(tiny_data: ImageDataset) -> None:
    ds = tiny_data
    # lr 1e-12: the weights do not move, so val accuracy never improves after epoch 1.
    kw = dict(epochs=5, seed=0, batch_size=16, lr=1e-12, patience=100, dropout=0.0, augmentation=None)
    plateau = _train(ds, lr_patience=2, **kw)
    assert [h["lr"] for h in plateau.history] == [1e-12, 1e-12, 1e-12, 5e-13, 5e-13]
    constant = _train(ds, lr_patience=0, **kw)
    assert {h["lr"] for h in constant.history} == {1e-12}


def test_bad_training_data_is_refused(tiny_data: ImageDataset) -> None:
    ds = tiny_data
    with pytest.raises(ValueError, match="uint8"):
        train_context(ds.images.astype(np.float32), ds.labels, ds.images, ds.labels)
    with pytest.raises(ValueError, match="labels must be in"):
        train_context(ds.images, ds.labels + 4, ds.images, ds.labels)
    with pytest.raises(ValueError, match="differ from train images"):
        train_context(ds.images, ds.labels, ds.images[:, :16, :16], ds.labels)


def test_train_context_files_writes_the_checkpoint_and_its_card(tiny_data: ImageDataset, tmp_path: Path) -> None:
    save_dataset(tiny_data, tmp_path / "train")
    save_dataset(tiny_data, tmp_path / "val")
    config = ContextTrainConfig(epochs=2, seed=1, batch_size=16, lr_patience=3, augmentation=None)
    res = train_context_files(tmp_path / "train", tmp_path / "val", tmp_path / "m.pt", config)
    model, meta = load_checkpoint(tmp_path / "m.pt")
    card = json.loads((tmp_path / "m.json").read_text())
    assert card["meta"] == meta and card["history"] == res.history and res.wall_s > 0
    assert meta["lr_patience"] == 3 and meta["data"]["train_size"] == len(tiny_data) and "init" not in meta
    assert meta["metrics"]["val"] == evaluate(model, tiny_data.images, tiny_data.labels)
    more = train_context_files(tmp_path / "train", tmp_path / "val", tmp_path / "m2.pt", config, init=tmp_path / "m.pt")
    assert more.meta["init"]["checkpoint"] == str(tmp_path / "m.pt")
    assert more.meta["init"]["best_epoch"] == meta["best_epoch"]


def test_training_mixes_dataset_folders(tiny_data: ImageDataset, tmp_path: Path) -> None:
    """Curated splits and drive frames train together; folders of another image size are refused."""
    save_dataset(tiny_data, tmp_path / "a")
    save_dataset(tiny_data, tmp_path / "b")
    images, labels, summary = load_datasets([tmp_path / "a", tmp_path / "b"])
    assert len(images) == 2 * len(tiny_data) and np.array_equal(labels[len(tiny_data):], tiny_data.labels)
    assert [s["folder"] for s in summary] == [str(tmp_path / "a"), str(tmp_path / "b")]
    assert summary[0]["size"] == len(tiny_data) and summary[0]["split"] == tiny_data.manifest["split"]
    small = ImageDataset(tiny_data.images[:, ::2, ::2].copy(), tiny_data.labels, tiny_data.seeds, tiny_data.poses,
                         tiny_data.sources, tiny_data.manifest)
    save_dataset(small, tmp_path / "small")
    with pytest.raises(ValueError, match="different image shapes"):
        load_datasets([tmp_path / "a", tmp_path / "small"])
    with pytest.raises(ValueError, match="no dataset folder"):
        load_datasets([])


def _drive_and_curated(tiny_data: ImageDataset, tmp_path: Path) -> list[Path]:
    """A drive folder (all "other", the first half showing room furniture, the rest bare) and a curated one."""
    n = len(tiny_data)
    shares = np.zeros((n, 3))
    shares[: n // 2, 2] = 0.5
    drive = ImageDataset(tiny_data.images, np.full(n, CLASS_NAMES.index("other")), np.zeros(n, np.int64),
                         tiny_data.poses, tiny_data.sources, tiny_data.manifest, shares)
    save_dataset(drive, tmp_path / "drive")
    save_dataset(tiny_data, tmp_path / "curated")
    return [tmp_path / "drive", tmp_path / "curated"]


def test_training_can_leave_out_bare_views(tiny_data: ImageDataset, tmp_path: Path) -> None:
    """--drop-bare-views drops a drive folder's uninformative frames; a folder without shares keeps all."""
    n = len(tiny_data)
    folders = _drive_and_curated(tiny_data, tmp_path)
    images, labels, summary = load_datasets(folders, bare_views="drop")
    assert len(images) == len(labels) == n // 2 + n
    assert [s["dropped"] for s in summary] == [n - n // 2, 0] and summary[0]["size"] == n // 2
    assert len(load_datasets(folders)[0]) == 2 * n
    with pytest.raises(ValueError, match="bare_views must be one of"):
        load_datasets(folders, bare_views="ignore")


def test_bare_views_can_be_labelled_unsure(tiny_data: ImageDataset, tmp_path: Path) -> None:
    """--unsure-bare-views keeps every frame and labels the uninformative ones UNSURE, the rest as they were."""
    n = len(tiny_data)
    images, labels, summary = load_datasets(_drive_and_curated(tiny_data, tmp_path), bare_views="unsure")
    assert len(images) == 2 * n and [s["unsure"] for s in summary] == [n - n // 2, 0]
    assert np.all(labels[n // 2:n] == UNSURE) and np.all(labels[: n // 2] == CLASS_NAMES.index("other"))
    assert np.array_equal(labels[n:], tiny_data.labels)


def test_frame_loss_fits_unsure_frames_to_the_uniform_distribution() -> None:
    """Sure frames: the plain cross-entropy; unsure ones: -mean log p, least (ln 4) at the uniform output."""
    logits = torch.tensor([[2.0, -1.0, 0.5, 0.0], [0.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0]])
    sure = torch.tensor([0, 2, 1])
    assert torch.equal(frame_loss(logits, sure), torch.nn.functional.cross_entropy(logits, sure))
    mixed = torch.tensor([0, UNSURE, UNSURE])
    log_p = torch.log_softmax(logits, dim=1)
    expected = (-log_p[0, 0] - log_p[1].mean() - log_p[2].mean()) / 3
    assert torch.allclose(frame_loss(logits, mixed), expected)
    assert float(-log_p[1].mean()) == pytest.approx(np.log(4.0))  # the uniform row's loss is the least possible
    assert float(-log_p[2].mean()) > np.log(4.0)


def test_training_on_unsure_frames_flattens_the_output(tiny_data: ImageDataset) -> None:
    """Frames labelled UNSURE pull the network towards the uniform distribution; an all-unsure set is refused."""
    labels = tiny_data.labels.copy()
    unsure = np.arange(len(labels)) % 2 == 1
    labels[unsure] = UNSURE
    config = ContextTrainConfig(epochs=8, seed=0, lr=2e-3, augmentation=None, patience=20)
    result = train_context(tiny_data.images, labels, tiny_data.images, tiny_data.labels, config)
    plain = train_context(tiny_data.images, tiny_data.labels, tiny_data.images, tiny_data.labels, config)
    top_unsure = predict_probabilities(result.model, tiny_data.images[unsure]).max(axis=1).mean()
    top_plain = predict_probabilities(plain.model, tiny_data.images[unsure]).max(axis=1).mean()
    assert top_unsure < top_plain
    with pytest.raises(ValueError, match="not all unsure"):
        train_context(tiny_data.images, np.full(len(labels), UNSURE), tiny_data.images, tiny_data.labels, config)
    with pytest.raises(ValueError, match=r"val labels must be in \[0, 4\)$"):
        train_context(tiny_data.images, tiny_data.labels, tiny_data.images, labels, config)


def test_train_and_eval_commands(tiny_data: ImageDataset, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    save_dataset(tiny_data, tmp_path / "data" / "train")
    save_dataset(tiny_data, tmp_path / "data" / "val")
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["train-context", "--data", str(tmp_path / "data"), "--epochs", "1", "--seed", "0",
                              "--out", str(tmp_path / "m.pt")])
    assert args.func(args) == 0
    card = json.loads((tmp_path / "m.json").read_text())
    assert card["meta"]["epochs"] == 1 and len(card["history"]) == 1
    assert card["meta"]["augmentation"] == {"zoom": 0.15, "shear": 0.15, "shift": 0.1, "flip": 0.5, "brightness": 0.2,
                                            "contrast": 0.2, "saturation": 0.0, "channel_shuffle": 0.0}
    assert card["meta"]["data"]["bare_views"] == "keep"
    with pytest.raises(SystemExit):  # drop and unsure are one choice
        parser.parse_args(["train-context", "--data", "d", "--drop-bare-views", "--unsure-bare-views", "--out", "m.pt"])
    capsys.readouterr()
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data",
                              str(tmp_path / "data" / "val"), "--png", str(tmp_path / "cm.png"), "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"accuracy", "per_class", "confusion", "classes"}
    assert np.asarray(out["confusion"]).sum() == 32 and set(out["per_class"]) == set(CLASS_NAMES)
    assert out == card["meta"]["metrics"]["val"]  # the same model on the same set
    assert (tmp_path / "cm.png").stat().st_size > 1000
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data",
                              str(tmp_path / "data" / "val"), "--png", str(tmp_path / "cm2.png")])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert "Precision" in text and "accuracy" in text and "vending_machine" in text
    # The context filter's measurement: the same frames counted by label and confidence bin.
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data",
                              str(tmp_path / "data" / "val"), "--png", str(tmp_path / "cm3.png"), "--json",
                              "--confidence-edges", "0.4", "0.8"])
    assert args.func(args) == 0
    binned = json.loads(capsys.readouterr().out)["confusion_by_confidence"]
    counts = np.asarray(binned["counts"])
    assert binned["edges"] == [0.4, 0.8] and counts.shape == (4, 12)
    assert np.array_equal(counts.reshape(4, 4, 3).sum(axis=2), np.asarray(out["confusion"]))
    val = str(tmp_path / "data" / "val")  # two folders are pooled: the same frames twice count twice
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data", val, val, "--json",
                              "--confidence-edges", "0.4", "0.8"])
    assert args.func(args) == 0
    pooled = json.loads(capsys.readouterr().out)
    assert np.array_equal(np.asarray(pooled["confusion_by_confidence"]["counts"]), 2 * counts)
    assert (tmp_path / "data" / "val" / "confusion_pooled.png").is_file()
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data",
                              str(tmp_path / "data" / "val"), "--confidence-edges", "0.8", "0.4"])
    with pytest.raises(ValueError, match="strictly increasing"):
        args.func(args)
    args = parser.parse_args(["eval-context", "--model", str(tmp_path / "m.pt"), "--data",
                              str(tmp_path / "data" / "val"), "--tune-filter"])
    with pytest.raises(ValueError, match="not a drive-frames set"):  # curated images have no episodes
        args.func(args)
    with pytest.raises(ValueError, match="not with --drive"):
        args = parser.parse_args(["eval-context", "--drive", "--tune-filter"])
        args.func(args)
    assert 0 < cnn_inference_ms(32, repeats=3) < 1000


def test_train_command_refuses_to_overwrite_its_init(tmp_path: Path) -> None:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    same = str(tmp_path / "m.pt")
    args = parser.parse_args(["train-context", "--data", str(tmp_path), "--init", same, "--out", same])
    with pytest.raises(ValueError, match="--init and --out are the same file"):
        args.func(args)
    args = parser.parse_args(["train-context", "--train", str(tmp_path), "--out", same])
    with pytest.raises(ValueError, match="needs --data DIR"):
        args.func(args)


def test_the_training_side_imports_without_torch() -> None:
    """``usan-gym --help`` imports these modules; torch loads when a network is built."""
    code = ("import sys, usan_gym.training.context_cnn, usan_gym.training.classification, usan_gym.datasets.images; "
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False"]
