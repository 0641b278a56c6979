"""Helpers shared by the golden-file writer and the golden tests."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

#: Where the fingerprint of the machine that made the golden files is kept.
MACHINE_FILE = Path(__file__).resolve().parent / "machine.json"

#: The golden evaluation's episode seed (a development seed).
GOLDEN_SEED = 7
#: Steps of each golden rollout.
ROLLOUT_STEPS = 50


#: Ablations left out of the golden evaluation to keep the test suite's time (they reuse USAN's stages, pinned
#: by the USAN rows, and the selector and route tests pin what each one changes).
NOT_GOLDEN: frozenset[str] = frozenset({"usan_no_social", "usan_fixed_context", "usan_shuffled_context",
                                        "usan_no_route"})


def golden_agents() -> list[str]:
    """Every agent the runner knows, but :data:`NOT_GOLDEN`, in a fixed order."""
    try:
        from usan_gym.experiments.runner import AGENT_FACTORIES
    except ImportError:  # before the applications moved into usan_gym.experiments
        from usan_gym.runner import AGENT_FACTORIES
    return sorted(set(AGENT_FACTORIES) - NOT_GOLDEN)


def golden_summary(env_ids: list[str], agents: list[str], seed: int, workers: int) -> dict[str, Any]:
    """``summary.json`` of a 1-episode evaluation, wall-clock fields removed."""
    try:
        from usan_gym.experiments.evaluate import evaluate
    except ImportError:
        from usan_gym.evaluate import evaluate
    result = evaluate(env_ids, agents, 1, seed, None, workers=workers, show_progress=False)
    rows = [{k: v for k, v in row.items() if k != "wall_s_mean"} for row in result.summary["rows"]]
    return {"rows": rows, "seed": seed}


def rollout_hash(env_id: str, seed: int = GOLDEN_SEED, steps: int = ROLLOUT_STEPS) -> str:
    """SHA-256 over a seeded random rollout: every observation array, reward and end flag."""
    env = gym.make(env_id)
    rng = np.random.default_rng(seed)
    digest = hashlib.sha256()
    try:
        obs, _ = env.reset(seed=seed)
        for _ in range(steps):
            for key in sorted(obs):
                digest.update(key.encode())
                digest.update(np.ascontiguousarray(obs[key]).tobytes())
            obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, 2).astype(np.float32))
            digest.update(np.float64(reward).tobytes())
            digest.update(bytes([terminated, truncated]))
            if terminated or truncated:
                obs, _ = env.reset(seed=seed + 1)
    finally:
        env.close()
    return digest.hexdigest()


def rollout_hashes(env_ids: list[str]) -> dict[str, str]:
    """:func:`rollout_hash` of every env."""
    return {env_id: rollout_hash(env_id) for env_id in env_ids}


def float_fingerprint() -> str:
    """SHA-256 over the floating-point results that the golden files depend on, computed on this machine.

    The golden files pin behaviour to the last bit, and the last bits of numpy's SIMD transcendental
    functions, of OpenBLAS's kernels, of torch's CPU kernels and of PyBullet's ray casts and renderer
    differ between CPUs (AVX2 / AVX-512, Intel / AMD) with the same packages: an episode then takes another
    path after some steps. This digest of fixed computations through each of those paths tells whether this
    machine computes as the one that made the golden files (``machine.json``).
    """
    digest = hashlib.sha256()
    rng = np.random.default_rng(0)
    for dtype in (np.float64, np.float32):
        x = rng.uniform(-6.0, 6.0, 4099).astype(dtype)
        y = rng.uniform(-6.0, 6.0, 4099).astype(dtype)
        for values in (np.exp(x), np.log1p(np.abs(x)), np.sin(x), np.cos(x), np.tan(x / 4), np.arctan2(x, y),
                       np.hypot(x, y), np.tanh(x), np.sqrt(np.abs(x)), np.power(np.abs(x), dtype(0.7)),
                       np.sinc(x), np.arccos(np.clip(x / 6, -1, 1)), np.expm1(x / 3)):
            digest.update(np.ascontiguousarray(values).tobytes())
        a = rng.standard_normal((67, 129)).astype(dtype)
        digest.update((a @ a.T).tobytes())
        digest.update(np.linalg.eigh(a[:8, :8] @ a[:8, :8].T)[0].tobytes())
    digest.update(_torch_fingerprint())
    digest.update(_pybullet_fingerprint())
    return digest.hexdigest()


def _torch_fingerprint() -> bytes:
    """Bytes of a seeded convolution + linear layer on the CPU (the CNN's and the SB3 policies' kernels)."""
    import torch  # lazy: the rollout hashes do not need torch

    # torch's CPU kernels split their work by thread count (under taskset a process gets fewer threads),
    # and a policy's actions with it: the count is part of the fingerprint.
    prefix = f"torch threads {torch.get_num_threads()}".encode()
    generator = torch.Generator().manual_seed(0)
    image = torch.rand((2, 3, 64, 64), generator=generator)
    conv = torch.rand((8, 3, 5, 5), generator=generator) - 0.5
    weight = torch.rand((10, 8 * 60 * 60), generator=generator) - 0.5
    with torch.no_grad():
        hidden = torch.tanh(torch.nn.functional.conv2d(image, conv))
        out = torch.nn.functional.linear(hidden.flatten(1), weight)
    return prefix + out.numpy().tobytes() + hidden.numpy().tobytes()


def _pybullet_fingerprint() -> bytes:
    """Bytes of a ray batch and a Tiny-renderer image of a fixed scene (the laser's and camera's code paths)."""
    import pybullet as p

    client = p.connect(p.DIRECT)
    try:
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.4, 0.3, 0.5], physicsClientId=client)
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.4, 0.3, 0.5], physicsClientId=client)
        p.createMultiBody(0, shape, visual, basePosition=[2.0, 0.3, 0.5], baseOrientation=[0, 0, 0.2, 0.98],
                          physicsClientId=client)
        angles = np.linspace(-1.2, 1.2, 91)
        ends = np.stack([6 * np.cos(angles), 6 * np.sin(angles), np.full_like(angles, 0.3)], axis=1)
        hits = p.rayTestBatch([[0.0, 0.0, 0.3]] * len(angles), ends.tolist(), physicsClientId=client)
        fractions = np.array([h[2] for h in hits])
        view = p.computeViewMatrix([0, 0, 0.5], [2, 0.3, 0.5], [0, 0, 1], physicsClientId=client)
        projection = p.computeProjectionMatrixFOV(60, 1.0, 0.1, 10.0, physicsClientId=client)
        image = p.getCameraImage(32, 32, view, projection, renderer=p.ER_TINY_RENDERER, physicsClientId=client)
    finally:
        p.disconnect(client)
    return fractions.tobytes() + np.asarray(image[2]).tobytes() + np.asarray(image[3]).tobytes()


def golden_machine_matches() -> tuple[bool, str]:
    """Whether this machine computes as the one that made the golden files, and why not if it does not."""
    if not MACHINE_FILE.exists():
        return False, f"{MACHINE_FILE.name} is missing: run tests/golden/make_golden.py"
    made_on = json.loads(MACHINE_FILE.read_text())
    if made_on["fingerprint"] == float_fingerprint():
        return True, ""
    return False, (f"this machine's floating-point results differ from those of the machine that made the golden "
                   f"files ({made_on['cpu']}); bit-exact golden rollouts are only comparable on a machine that "
                   f"computes the same (regenerate with tests/golden/make_golden.py to pin this one)")


def machine_record() -> dict[str, str]:
    """``machine.json``: the fingerprint and a readable description of this machine's CPU."""
    import platform

    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        names = [line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines()
                 if line.startswith("model name")]
        cpu = names[0] if names else cpu
    return {"fingerprint": float_fingerprint(), "cpu": cpu}
