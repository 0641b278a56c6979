"""Stable-Baselines3 baselines: the policy network, the shipped policy format, the agent.

See docs/architecture.md, "Baselines".

* :class:`UsanFeaturesExtractor` turns the ``Dict`` observation into one feature vector: a small CNN for
  ``image``, a 1D convolution for ``scan``, masked mean / max pooling of per-row features for ``people``
  (with ``people_mask``) and ``detections`` (with ``detections_mask``), and the ``goal`` and ``velocity``.
* Shipped policies hold no pickle: ``policy.state_dict()`` saved with ``torch.save`` (read back with
  ``weights_only=True``) beside a JSON file that rebuilds the policy (algo, policy kwargs, spaces,
  observation keys) and records how it was trained; VecNormalize statistics, where used, are an NPZ.
* :class:`Sb3Agent` acts from observations with the SB3 ``predict`` signature (an
  :class:`usan_gym.agent.Agent`).

Training (and the hyperparameter files ``configs/baselines/*.yaml``) is :mod:`usan_gym.training.sb3`'s.
This module never imports the simulator (``usan_gym.envs``) or pybullet.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import MultiInputPolicy as SacMultiInputPolicy
from torch import nn

from usan_gym.agent import BaseAgent
from usan_gym.agents.social_goal_feature import SOCIAL_GOAL_KEY, SocialGoalFeature

#: Format version of the shipped policy JSON.
FORMAT_VERSION = 1

#: Supported algorithms.
ALGOS: tuple[str, ...] = ("ppo", "sac")

#: Observation keys of a policy trained without the camera (``--no-image``).
NO_IMAGE_KEYS: tuple[str, ...] = ("scan", "people", "people_mask", "goal", "velocity")

#: Activation names allowed in ``policy_kwargs.activation_fn``.
ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}

#: The SB3 ``MultiInputPolicy`` class of each algorithm.
POLICY_CLASSES: dict[str, type] = {"ppo": MultiInputActorCriticPolicy, "sac": SacMultiInputPolicy}

#: Models folder of the package (shipped policies).
MODELS_PACKAGE = "usan_gym.agents.models"


# ---------------------------------------------------------------------------------------- features


def _mlp(sizes: Sequence[int]) -> nn.Sequential:
    """Linear + ReLU layers through ``sizes`` (ReLU after each layer)."""
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers)


def masked_pool(rows: th.Tensor, mask: th.Tensor) -> th.Tensor:
    """Masked mean and max over rows, and the valid fraction.

    With m_i in {0, 1}: mean = sum_i m_i h_i / max(sum_i m_i, 1); max = max_{i: m_i = 1} h_i (0 when no
    row is valid); fraction = sum_i m_i / K. An all-empty array gives zeros (finite).

    Args:
        rows: (B, K, H) row features.
        mask: (B, K) validity (any dtype; > 0.5 = valid).

    Returns:
        (B, 2 H + 1) features [mean, max, fraction].
    """
    m = (mask > 0.5).to(rows.dtype).unsqueeze(-1)
    count = m.sum(dim=1)
    mean = (rows * m).sum(dim=1) / count.clamp(min=1.0)
    filled = rows.masked_fill(m < 0.5, -1e9)
    peak = th.where(count > 0, filled.max(dim=1).values, th.zeros_like(mean))
    return th.cat([mean, peak, count / rows.shape[1]], dim=1)


class UsanFeaturesExtractor(BaseFeaturesExtractor):
    """Features of the usan-gym ``Dict`` observation for SB3 ``MultiInputPolicy``.

    Branches (each only for keys in the space):

    * ``image`` (H, W, 3) or (3, H, W), already scaled to [0, 1] by SB3: conv 5x5/2 -> conv 3x3/2 ->
      conv 3x3/2 (ReLU), adaptive average pooling to 2x2, linear to ``row_dim``.
    * ``scan`` (N,) [m]: divided by the space's maximum range, conv1d 5/2 -> conv1d 5/2 (ReLU), adaptive
      average pooling to 8 cells, linear to ``row_dim``.
    * ``people`` (K, 5) rows [x, y, vx, vy, id] (id dropped) with ``people_mask``: per-row MLP on
      [x / 5, y / 5, vx, vy, r / 5] (r = sqrt(x^2 + y^2) [m]) then :func:`masked_pool`.
    * ``detections`` (D, 6) rows [class, box (4), score] with ``detections_mask``: per-row MLP on
      [one-hot(class, 3), box, score] then :func:`masked_pool`.
    * ``goal`` [distance m, bearing rad] -> [d / 10, tanh(d), sin(bearing), cos(bearing)].
    * ``velocity`` [v m/s, omega rad/s] as is.
    * ``social_goal`` [distance m, bearing rad, yaw rad, valid] (:mod:`usan_gym.agents.social_goal_feature`)
      -> [d / 10, tanh(d), sin(bearing), cos(bearing), sin(yaw), cos(yaw), valid].

    The concatenation goes through linear + ReLU to ``features_dim``.

    Args:
        observation_space: The (SB3-preprocessed) ``Dict`` observation space.
        features_dim: Output size.
        row_dim: Width of each branch (and of the per-row MLPs).
        scan_channels: Channels of the scan convolutions.
        image_channels: Channels of the image convolutions.
        scan_sectors: If set, the scan branch is the minimum range of each of this many equal sectors
            (divided by the maximum range) through linear + ReLU to ``row_dim`` instead of the
            convolutions: the nearest return per direction, what a local planner needs, at a fraction
            of the cost (measured: the conv branch was 10 of the 17 ms of an extractor forward + backward
            at batch 256, and SAC runs five such passes per gradient step). The beam count must be a
            multiple of it.
    """

    def __init__(self, observation_space: spaces.Dict, features_dim: int = 128, row_dim: int = 32,
                 scan_channels: int = 8, image_channels: int = 16, scan_sectors: int | None = None) -> None:
        super().__init__(observation_space, features_dim)
        keys = set(observation_space.spaces)
        for key, partner in (("people", "people_mask"), ("detections", "detections_mask")):
            if (key in keys) != (partner in keys):
                raise ValueError(f"observation space has {key!r} xor {partner!r}; both or neither are needed")
        self.keys = tuple(k for k in ("image", "scan", "people", "detections", "goal", "velocity", "social_goal")
                          if k in keys)
        if not self.keys:
            raise ValueError(f"no usable observation key in {sorted(keys)}")
        size = 0
        if "image" in keys:
            shape = observation_space["image"].shape
            self.image_channels_first = shape[0] in (1, 3, 4) and shape[-1] not in (1, 3, 4)
            c_in = shape[0] if self.image_channels_first else shape[-1]
            c = image_channels
            self.image_net = nn.Sequential(
                nn.Conv2d(c_in, c, 5, stride=2, padding=2), nn.ReLU(),
                nn.Conv2d(c, 2 * c, 3, stride=2, padding=1), nn.ReLU(),
                nn.Conv2d(2 * c, 2 * c, 3, stride=2, padding=1), nn.ReLU(),
                nn.AdaptiveAvgPool2d(2), nn.Flatten(), nn.Linear(8 * c, row_dim), nn.ReLU())
            size += row_dim
        if "scan" in keys:
            high = float(np.max(observation_space["scan"].high))
            self.scan_scale = 1.0 / high if math.isfinite(high) and high > 0 else 0.1
            beams = int(observation_space["scan"].shape[0])
            self.scan_sectors = scan_sectors
            if scan_sectors is not None:
                if scan_sectors < 1 or beams % scan_sectors:
                    raise ValueError(f"scan_sectors must divide the {beams} beams, got {scan_sectors}")
                self.scan_net = nn.Sequential(nn.Linear(scan_sectors, row_dim), nn.ReLU())
            else:
                c = scan_channels
                self.scan_net = nn.Sequential(
                    nn.Conv1d(1, c, 5, stride=2, padding=2), nn.ReLU(),
                    nn.Conv1d(c, 2 * c, 5, stride=2, padding=2), nn.ReLU(),
                    nn.AdaptiveAvgPool1d(8), nn.Flatten(), nn.Linear(16 * c, row_dim), nn.ReLU())
            size += row_dim
        if "people" in keys:
            self.people_net = _mlp([5, row_dim, row_dim])
            size += 2 * row_dim + 1
        if "detections" in keys:
            self.detections_net = _mlp([8, row_dim, row_dim])
            size += 2 * row_dim + 1
        if "goal" in keys:
            size += 4
        if "velocity" in keys:
            size += 2
        if "social_goal" in keys:
            size += 7
        self.head = nn.Sequential(nn.Linear(size, features_dim), nn.ReLU())

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        """(B, features_dim) features of a batch of observations."""
        parts = []
        if "image" in self.keys:
            image = observations["image"].float()
            if not self.image_channels_first:
                image = image.permute(0, 3, 1, 2)
            parts.append(self.image_net(image))
        if "scan" in self.keys:
            scan = observations["scan"].float() * self.scan_scale
            if self.scan_sectors is not None:
                parts.append(self.scan_net(scan.reshape(scan.shape[0], self.scan_sectors, -1).amin(dim=-1)))
            else:
                parts.append(self.scan_net(scan.unsqueeze(1)))
        if "people" in self.keys:
            p = observations["people"].float()
            xy = p[..., 0:2]
            rows = th.cat([xy / 5.0, p[..., 2:4], th.linalg.vector_norm(xy, dim=-1, keepdim=True) / 5.0], dim=-1)
            parts.append(masked_pool(self.people_net(rows), observations["people_mask"]))
        if "detections" in self.keys:
            d = observations["detections"].float()
            onehot = nn.functional.one_hot(d[..., 0].round().long().clamp(0, 2), 3).to(d.dtype)
            parts.append(masked_pool(self.detections_net(th.cat([onehot, d[..., 1:6]], dim=-1)),
                                     observations["detections_mask"]))
        if "goal" in self.keys:
            g = observations["goal"].float()
            dist, bearing = g[:, 0:1], g[:, 1:2]
            parts.append(th.cat([dist / 10.0, th.tanh(dist), th.sin(bearing), th.cos(bearing)], dim=1))
        if "velocity" in self.keys:
            parts.append(observations["velocity"].float())
        if "social_goal" in self.keys:
            g = observations["social_goal"].float()
            dist, bearing, yaw = g[:, 0:1], g[:, 1:2], g[:, 2:3]
            parts.append(th.cat([dist / 10.0, th.tanh(dist), th.sin(bearing), th.cos(bearing), th.sin(yaw),
                                 th.cos(yaw), g[:, 3:4]], dim=1))
        return self.head(th.cat(parts, dim=1))


# ---------------------------------------------------------------------------------------- policy kwargs


def policy_kwargs_for_sb3(policy_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """JSON/YAML policy kwargs -> SB3 policy kwargs (activation class, our features extractor)."""
    out = {k: v for k, v in policy_kwargs.items() if k != "features_extractor_kwargs"}
    if "activation_fn" in out:
        out["activation_fn"] = ACTIVATIONS[out["activation_fn"]]
    out["features_extractor_class"] = UsanFeaturesExtractor
    out["features_extractor_kwargs"] = dict(policy_kwargs.get("features_extractor_kwargs", {}))
    return out


# ---------------------------------------------------------------------------------------- spaces as JSON


def _number(x: float) -> float | str:
    return float(x) if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def _bound(value: np.ndarray) -> float | str | list:
    flat = value.reshape(-1)
    if np.all(flat == flat[0]):
        return _number(float(flat[0]))
    return [_number(float(v)) for v in flat]


def _bound_array(bound: float | str | list, shape: tuple[int, ...]) -> np.ndarray:
    """A bound of :func:`_bound` (a number, "inf", or one per element) as an array of ``shape``."""
    values = np.array(bound, dtype=np.float64)
    return np.broadcast_to(values.reshape(shape) if values.ndim else values, shape)


def space_to_json(space: spaces.Space) -> dict[str, Any]:
    """A ``Box`` or ``Dict`` of boxes as JSON (bounds as numbers, "inf" / "-inf")."""
    if isinstance(space, spaces.Dict):
        return {"type": "Dict", "spaces": {k: space_to_json(s) for k, s in space.spaces.items()}}
    if isinstance(space, spaces.Box):
        return {"type": "Box", "shape": list(space.shape), "dtype": str(space.dtype),
                "low": _bound(space.low), "high": _bound(space.high)}
    raise ValueError(f"only Box and Dict spaces are supported, got {space}")


def space_from_json(data: Any) -> spaces.Space:
    """Inverse of :func:`space_to_json`; ``ValueError`` on a malformed entry."""
    try:
        if data["type"] == "Dict":
            return spaces.Dict({k: space_from_json(v) for k, v in data["spaces"].items()})
        if data["type"] == "Box":
            shape, dtype = tuple(int(n) for n in data["shape"]), np.dtype(data["dtype"])
            low, high = (_bound_array(data[k], shape) for k in ("low", "high"))
            return spaces.Box(low.astype(dtype), high.astype(dtype), shape, dtype)
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"malformed space entry {data!r}: {err}") from err
    raise ValueError(f"unknown space type in {data!r}")


# ---------------------------------------------------------------------------------------- export / load


def build_policy(algo: str, observation_space: spaces.Space, action_space: spaces.Space,
                 policy_kwargs: Mapping[str, Any]) -> Any:
    """A fresh SB3 ``MultiInputPolicy`` of ``algo`` (weights to be loaded), on the CPU."""
    if algo not in POLICY_CLASSES:
        raise ValueError(f"unknown algo {algo!r}; available: {list(ALGOS)}")
    return POLICY_CLASSES[algo](observation_space, action_space, lambda _: 0.0,
                                **policy_kwargs_for_sb3(policy_kwargs))


def save_vecnormalize_npz(vecnormalize: Any, path: Path) -> Path:
    """VecNormalize running statistics as numbers (NPZ): per observation key mean / var / count, returns."""
    arrays: dict[str, np.ndarray] = {
        "clip_obs": np.array(vecnormalize.clip_obs), "clip_reward": np.array(vecnormalize.clip_reward),
        "epsilon": np.array(vecnormalize.epsilon), "gamma": np.array(vecnormalize.gamma),
        "norm_obs": np.array(vecnormalize.norm_obs), "norm_reward": np.array(vecnormalize.norm_reward),
        "ret_mean": np.asarray(vecnormalize.ret_rms.mean), "ret_var": np.asarray(vecnormalize.ret_rms.var),
        "ret_count": np.array(vecnormalize.ret_rms.count),
        "obs_keys": np.array(list(vecnormalize.norm_obs_keys or []), dtype=np.str_),
    }
    for key in vecnormalize.norm_obs_keys or []:
        rms = vecnormalize.obs_rms[key]
        arrays[f"obs_{key}_mean"] = np.asarray(rms.mean)
        arrays[f"obs_{key}_var"] = np.asarray(rms.var)
        arrays[f"obs_{key}_count"] = np.array(rms.count)
    np.savez(path, **arrays)
    return path


def load_vecnormalize_npz(path: Path) -> dict[str, np.ndarray]:
    """Read :func:`save_vecnormalize_npz` (no pickle): the arrays by name, checked complete."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as err:
        raise ValueError(f"{path}: not a VecNormalize NPZ file: {err}") from err
    needed = ("clip_obs", "epsilon", "obs_keys", "ret_mean", "ret_var", "ret_count")
    missing = [k for k in needed if k not in arrays] + [
        f"obs_{k}_{s}" for k in arrays.get("obs_keys", []) for s in ("mean", "var", "count")
        if f"obs_{k}_{s}" not in arrays]
    if missing:
        raise ValueError(f"{path}: VecNormalize NPZ lacks {missing}")
    return arrays


def export_policy(policy: Any, algo: str, policy_kwargs: Mapping[str, Any], stem: Path,
                  metadata: Mapping[str, Any], vecnormalize: Any | None = None) -> list[Path]:
    """Write the policy files and return their paths (JSON first).

    ``<stem>.pt`` holds the state dict, ``<stem>.json`` the rebuild recipe and ``metadata``, and, with
    VecNormalize observation statistics, ``<stem>.npz`` the statistics.

    Args:
        policy: The trained SB3 policy (``model.policy``).
        algo: "ppo" or "sac".
        policy_kwargs: JSON-friendly policy kwargs (as in the config).
        stem: Output path without suffix.
        metadata: Training record (command, seed, timesteps, wall-clock, learning curve, eval metrics, ...).
        vecnormalize: The training VecNormalize wrapper, if any.
    """
    stem.parent.mkdir(parents=True, exist_ok=True)
    pt, js = stem.with_suffix(".pt"), stem.with_suffix(".json")
    th.save({k: v.detach().cpu() for k, v in policy.state_dict().items()}, pt)
    written = [pt]
    normalization = None
    if vecnormalize is not None and vecnormalize.norm_obs and vecnormalize.norm_obs_keys:
        npz = save_vecnormalize_npz(vecnormalize, stem.with_suffix(".npz"))
        normalization = {"file": npz.name, "keys": list(vecnormalize.norm_obs_keys)}
        written.append(npz)
    record = {
        "format_version": FORMAT_VERSION, "algo": algo, "policy": "MultiInputPolicy",
        "policy_kwargs": dict(policy_kwargs), "observation_space": space_to_json(policy.observation_space),
        "action_space": space_to_json(policy.action_space), "observe": list(policy.observation_space.spaces),
        "weights": pt.name, "obs_normalization": normalization, **dict(metadata),
    }
    js.write_text(json.dumps(record, indent=2) + "\n")
    return [js, *written]


def _read_record(path: Path) -> dict[str, Any]:
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a policy JSON file: {err}") from err
    if not isinstance(record, dict):
        raise ValueError(f"{path}: must hold a JSON object")
    missing = [k for k in ("format_version", "algo", "policy_kwargs", "observation_space", "action_space",
                           "weights") if k not in record]
    if missing:
        raise ValueError(f"{path}: missing fields {missing}")
    if record["format_version"] != FORMAT_VERSION:
        raise ValueError(f"{path}: format_version {record['format_version']!r}, expected {FORMAT_VERSION}")
    if record["algo"] not in ALGOS:
        raise ValueError(f"{path}: unknown algo {record['algo']!r}")
    return record


def _load_state(path: Path) -> dict[str, th.Tensor]:
    try:
        state = th.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 - torch raises many types for a bad file
        raise ValueError(f"{path}: not a torch state_dict file (or corrupt): {err}") from err
    if not isinstance(state, dict) or not all(isinstance(v, th.Tensor) for v in state.values()):
        raise ValueError(f"{path}: does not hold a state_dict of tensors")
    return state


def models_dir() -> Path:
    """Folder of the shipped policies (package data)."""
    return Path(str(resources.files(MODELS_PACKAGE)))


def model_name(algo: str, env_id: str) -> str:
    """File stem of a shipped policy: ``"ppo", "usan/MixedContext-v0"`` -> ``"ppo_mixed_context"``."""
    base = env_id.split("/")[-1].rsplit("-v", 1)[0]
    snake = "".join(f"_{c.lower()}" if c.isupper() and i else c.lower() for i, c in enumerate(base))
    return f"{algo}_{snake}"


#: The env whose policy stands in for envs without their own.
MIXED_ENV_ID = "usan/MixedContext-v0"


def subsample_scan(scan: np.ndarray, beams: int) -> np.ndarray:
    """A scan (..., N) read as the same-FOV laser of ``beams`` beams, when every k-th beam is one of them.

    A policy trained on a coarser laser (e.g. 91 beams over 270 deg: every 3rd of the default 271; the RL
    runs use it because the ray cast is most of an env step) acts on the env's full scan this way: the
    beams it reads are exactly those of its training laser. Other shapes are returned unchanged (and
    refused by the shape check).
    """
    n = scan.shape[-1]
    if n == beams or beams < 2 or (n - 1) % (beams - 1):
        return scan
    return scan[..., :: (n - 1) // (beams - 1)]


class Sb3Agent(BaseAgent):
    """A trained SB3 policy acting on usan-gym observations (SB3 ``predict`` signature).

    Args:
        policy: The SB3 policy (weights loaded).
        record: The JSON record it came with.
        obs_stats: VecNormalize observation statistics {key: (mean, var)}, clip and epsilon, or None.
        seed: Seed of the generator for stochastic predictions.
        dt: Control period [s]: the odometry of the ``social_goal`` feature, when the policy observes it.
    """

    def __init__(self, policy: Any, record: Mapping[str, Any], obs_stats: dict[str, Any] | None = None,
                 seed: int | None = None, dt: float = 0.1) -> None:
        self.policy = policy.eval()
        self.record = dict(record)
        self.algo = str(record["algo"])
        self.observe = tuple(policy.observation_space.spaces)
        self.obs_stats = obs_stats
        self.rng = np.random.default_rng(seed)
        # The policy was trained with SocialGoalObservation: compute the same feature from the observations.
        self.social_goal = SocialGoalFeature(dt) if SOCIAL_GOAL_KEY in self.observe else None

    # --------------------------------------------------------------------------- loading
    @classmethod
    def load(cls, path: str | Path, seed: int | None = None, dt: float = 0.1) -> Sb3Agent:
        """Load a policy from its JSON file (the weights file and NPZ beside it); ``dt`` as the class's.

        Raises:
            ValueError: A corrupt, incomplete or mismatched JSON / weights / NPZ file.
            FileNotFoundError: A missing file.
        """
        path = Path(path).with_suffix(".json")
        if not path.is_file():
            raise FileNotFoundError(f"no policy file {path}")
        record = _read_record(path)
        obs_space, act_space = space_from_json(record["observation_space"]), space_from_json(record["action_space"])
        if not isinstance(obs_space, spaces.Dict) or not isinstance(act_space, spaces.Box):
            raise ValueError(f"{path}: needs a Dict observation space and a Box action space")
        try:
            policy = build_policy(record["algo"], obs_space, act_space, record["policy_kwargs"])
        except (TypeError, KeyError, ValueError) as err:
            raise ValueError(f"{path}: cannot rebuild the policy from policy_kwargs: {err}") from err
        weights = path.parent / str(record["weights"])
        if not weights.is_file():
            raise FileNotFoundError(f"{path}: weights file {weights} is missing")
        try:
            policy.load_state_dict(_load_state(weights), strict=True)
        except RuntimeError as err:
            raise ValueError(f"{weights}: weights do not match the policy described in {path.name}: {err}") from err
        stats = None
        norm = record.get("obs_normalization")
        if norm:
            arrays = load_vecnormalize_npz(path.parent / str(norm["file"]))
            stats = {"clip": float(arrays["clip_obs"]), "epsilon": float(arrays["epsilon"]),
                     "keys": {str(k): (arrays[f"obs_{k}_mean"], arrays[f"obs_{k}_var"]) for k in arrays["obs_keys"]}}
        return cls(policy, record, stats, seed, dt)

    @classmethod
    def shipped(cls) -> dict[str, list[str]]:
        """Shipped policies: algo -> env ids they were trained on."""
        out: dict[str, list[str]] = {a: [] for a in ALGOS}
        for path in sorted(models_dir().glob("*.json")):
            try:
                record = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError):
                continue
            if isinstance(record, dict) and record.get("algo") in ALGOS and "env_id" in record:
                if path.stem == model_name(record["algo"], record["env_id"]):
                    out[record["algo"]].append(record["env_id"])
        return out

    @classmethod
    def pretrained(cls, algo: str = "ppo", env_id: str = MIXED_ENV_ID, seed: int | None = None,
                   name: str | None = None, dt: float = 0.1) -> Sb3Agent:
        """The shipped ``algo`` policy for ``env_id``, or the shipped policy called ``name``.

        Without ``name``: the one trained on that env if shipped, else the mixed-context one, else the
        first shipped policy of ``algo`` (by env id).

        Raises:
            ValueError: Unknown algo or no shipped policy of that algo.
            FileNotFoundError: No shipped policy ``name``.
        """
        if name is not None:
            return cls.load(models_dir() / f"{name}.json", seed=seed, dt=dt)
        if algo not in ALGOS:
            raise ValueError(f"unknown algo {algo!r}; available: {list(ALGOS)}")
        trained = cls.shipped()[algo]
        if not trained:
            raise ValueError(f"no shipped {algo} policy in {models_dir()}")
        chosen = env_id if env_id in trained else MIXED_ENV_ID if MIXED_ENV_ID in trained else trained[0]
        return cls.load(models_dir() / f"{model_name(algo, chosen)}.json", seed=seed, dt=dt)

    # --------------------------------------------------------------------------- acting
    def reset(self) -> None:
        """A new episode: the social-goal feature forgets its odometry and held goal."""
        if self.social_goal is not None:
            self.social_goal.reset()

    def seed(self, seed: int) -> None:
        """Reseed the generator of stochastic predictions."""
        self.rng = np.random.default_rng(seed)

    def _prepare(self, observation: Mapping[str, Any]) -> dict[str, np.ndarray]:
        """The policy's keys of one observation, checked (shape, finite) and normalized as in training."""
        if not isinstance(observation, Mapping):
            raise ValueError(f"observation must be a dict of arrays, got {type(observation).__name__}")
        missing = [k for k in self.observe if k not in observation]
        if missing:
            raise ValueError(f"observation lacks {missing} (this policy observes {list(self.observe)})")
        obs = {}
        for key in self.observe:
            value = np.asarray(observation[key])
            space = self.policy.observation_space[key]
            if key == "scan":
                value = subsample_scan(value, space.shape[0])
            ok = value.shape == space.shape or value.shape[1:] == space.shape or (
                key == "image" and sorted(value.shape[-3:]) == sorted(space.shape))
            if not ok:
                raise ValueError(f"observation {key!r} has shape {value.shape}, the policy expects {space.shape}")
            if value.dtype.kind == "f" and not np.all(np.isfinite(value)):
                raise ValueError(f"observation {key!r} holds NaN or inf")
            obs[key] = value
        if self.obs_stats:
            eps, clip = self.obs_stats["epsilon"], self.obs_stats["clip"]
            for key, (mean, var) in self.obs_stats["keys"].items():
                obs[key] = np.clip((obs[key] - mean) / np.sqrt(var + eps), -clip, clip).astype(np.float32)
        return obs

    def predict(self, observation: Mapping[str, Any], state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]:
        """Normalized action(s) in [-1, 1]^2 for one observation (or a batch) and the unchanged state.

        Stochastic predictions draw a torch seed from the agent's generator and sample under it.
        """
        if self.social_goal is not None and SOCIAL_GOAL_KEY not in observation and isinstance(observation, Mapping):
            observation = {**observation, SOCIAL_GOAL_KEY: self.social_goal(observation)}
        obs = self._prepare(observation)
        if deterministic:
            action, _ = self.policy.predict(obs, state, episode_start, deterministic=True)
        else:
            with th.random.fork_rng(devices=[]):
                th.manual_seed(int(self.rng.integers(2**62)))
                action, _ = self.policy.predict(obs, state, episode_start, deterministic=False)
        action = np.asarray(action, dtype=np.float32)
        if not np.all(np.isfinite(action)):
            raise ValueError("the policy produced a non-finite action (corrupt weights?)")
        return np.clip(action, -1.0, 1.0), state
