"""SB3 hyperparameters: ``configs/baselines/<algo>.yaml`` as strict pydantic models.

A file holds one entry per env id over a ``default`` entry (rl-zoo style); the env's entry is merged
over ``default`` (``policy_kwargs`` key by key). An entry has our training keys (:class:`Sb3Settings`:
steps, envs, observation keys, VecNormalize, evaluation and checkpoint intervals) and the arguments of
the SB3 algorithm's constructor (read from its signature, so every PPO / SAC argument may be set).
Validation goes through :func:`usan_gym.config.validate`: an unknown or badly typed key raises
:class:`usan_gym.config.ConfigError` naming the file and the field (``default.policy_kwargs.net_arch``).

Training-only: :class:`usan_gym.agents.sb3.Sb3Agent` rebuilds a shipped policy from its JSON record
and never reads these files (docs/architecture.md, "Baselines").
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pydantic
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.utils import LinearSchedule

from usan_gym.agents.sb3 import ACTIVATIONS, ALGOS, NO_IMAGE_KEYS
from usan_gym.config import StrictModel, field_error, read_yaml, validate

#: Keys of a config entry that are ours (not arguments of the SB3 algorithm).
TRAIN_KEYS: tuple[str, ...] = (
    "policy", "n_timesteps", "n_envs", "observe", "scenario_overrides", "normalize", "norm_obs_keys",
    "norm_reward", "clip_obs", "eval_freq", "eval_episodes", "checkpoint_freq", "final_eval_episodes",
    "env_kwargs", "social_goal",
)

#: SB3 constructor arguments set by the train command, never by the config.
RESERVED_ARGUMENTS: tuple[str, ...] = ("self", "policy", "env", "tensorboard_log", "verbose", "seed", "device",
                                       "_init_setup_model", "policy_kwargs")

#: Algorithm arguments that may be strings (SAC's ``ent_coef: auto``, ``target_entropy: auto``).
STRING_ARGUMENTS: tuple[str, ...] = ("ent_coef", "target_entropy")

#: Algorithm arguments that may be a schedule (rl-zoo's ``lin_<initial value>``).
SCHEDULE_ARGUMENTS: tuple[str, ...] = ("learning_rate", "clip_range", "clip_range_vf")

#: Prefix of a linear schedule: ``lin_3e-4`` falls from 3e-4 at the start of a run to 0 at its end.
LINEAR_PREFIX: str = "lin_"

#: Observation keys that need the camera (dropped by ``--no-image``).
IMAGE_KEYS: tuple[str, ...] = ("image", "detections", "detections_mask")


def algo_class(algo: str) -> type:
    """The SB3 algorithm class of ``algo`` (``ppo`` or ``sac``)."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; available: {list(ALGOS)}")
    return {"ppo": PPO, "sac": SAC}[algo]


def algo_arguments(algo: str) -> tuple[str, ...]:
    """Constructor arguments of the SB3 algorithm that a config may set."""
    names = inspect.signature(algo_class(algo).__init__).parameters
    return tuple(n for n in names if n not in RESERVED_ARGUMENTS)


# ---------------------------------------------------------------------------------------- value types


def _whole_number(value: Any) -> Any:
    """``1.0e5`` -> 100000: step counts may be written as floats (rl-zoo style) when they are whole."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


#: A non-negative step / episode count.
Count = Annotated[int, pydantic.BeforeValidator(_whole_number), pydantic.Field(ge=0)]

#: A count of at least one.
PositiveCount = Annotated[int, pydantic.BeforeValidator(_whole_number), pydantic.Field(ge=1)]


def _layer_sizes(value: Any) -> Any:
    """``net_arch``: a list of positive integers, or a mapping (``pi`` / ``vf`` / ``qf``) of such lists."""
    parts = list(value.values()) if isinstance(value, Mapping) else [value] if isinstance(value, list) else None
    ok = parts is not None and all(isinstance(p, list) for p in parts) and all(
        isinstance(x, int) and not isinstance(x, bool) and x > 0 for p in parts for x in p)
    if not ok:
        raise ValueError(f"must be a list of positive integers or a mapping of them, got {value!r}")
    return value


def linear_start(text: str) -> float:
    """The initial value of a linear schedule ``lin_<value>`` (a positive finite number).

    Raises:
        ValueError: Not of that form.
    """
    try:
        start = float(text[len(LINEAR_PREFIX):]) if text.startswith(LINEAR_PREFIX) else float("nan")
    except ValueError:
        start = float("nan")
    if not (np.isfinite(start) and start > 0.0):
        raise ValueError(f"must be a number or a linear schedule '{LINEAR_PREFIX}<positive number>' "
                         f"(e.g. {LINEAR_PREFIX}3e-4), got {text!r}")
    return start


def sb3_value(name: str, value: Any) -> Any:
    """The SB3 form of a validated argument: ``lin_x`` becomes a schedule from x (progress 1) to 0 (progress 0).

    SB3 computes the progress as ``1 - num_timesteps / total``, and a resumed run keeps the total of the
    run it continues, so a schedule goes on where a stopped run left it.
    """
    if name in SCHEDULE_ARGUMENTS and isinstance(value, str):
        return LinearSchedule(start=linear_start(value), end=0.0, end_fraction=1.0)
    return value


def _algorithm_value(value: Any, info: pydantic.ValidationInfo) -> Any:
    """An SB3 argument: anything YAML holds but a string, bar ``ent_coef: auto`` and ``lin_x`` schedules."""
    if isinstance(value, str) and info.field_name in SCHEDULE_ARGUMENTS:
        linear_start(value)
    elif isinstance(value, str) and info.field_name not in STRING_ARGUMENTS:
        raise ValueError(f"must be a number, got {value!r}")
    return value


#: Type of every SB3 algorithm argument in an entry.
AlgorithmValue = Annotated[Any, pydantic.AfterValidator(_algorithm_value)]


# ---------------------------------------------------------------------------------------- models


class ExtractorKwargs(StrictModel):
    """``policy_kwargs.features_extractor_kwargs``: sizes of :class:`usan_gym.agents.sb3.UsanFeaturesExtractor`."""

    features_dim: pydantic.PositiveInt | None = None
    """Output size of the extractor."""
    row_dim: pydantic.PositiveInt | None = None
    """Width of each branch and of the per-row MLPs."""
    scan_channels: pydantic.PositiveInt | None = None
    """Channels of the scan convolutions."""
    image_channels: pydantic.PositiveInt | None = None
    """Channels of the image convolutions."""
    scan_sectors: pydantic.PositiveInt | None = None
    """Read the scan as this many sector minima (must divide the beam count) instead of convolutions."""


class PolicyKwargs(StrictModel):
    """``policy_kwargs`` shared by PPO and SAC (a JSON-friendly subset of the SB3 policy arguments)."""

    net_arch: Annotated[Any, pydantic.AfterValidator(_layer_sizes)] = None
    """Hidden layer sizes: a list, or ``{pi: [...], vf: [...]}`` (PPO) / ``{pi: [...], qf: [...]}`` (SAC)."""
    activation_fn: Literal[tuple(ACTIVATIONS)] | None = None  # type: ignore[valid-type]
    """Activation of the hidden layers (a name of :data:`usan_gym.agents.sb3.ACTIVATIONS`)."""
    log_std_init: float | None = None
    """Initial log standard deviation of the Gaussian actions."""
    share_features_extractor: bool | None = None
    """One features extractor for actor and critic."""
    features_extractor_kwargs: ExtractorKwargs | None = None
    """Sizes of the features extractor."""


class PpoPolicyKwargs(PolicyKwargs):
    """PPO's ``policy_kwargs``."""

    ortho_init: bool | None = None
    """Orthogonal initialization of the layers."""


class SacPolicyKwargs(PolicyKwargs):
    """SAC's ``policy_kwargs``."""

    n_critics: pydantic.PositiveInt | None = None
    """Number of Q networks."""


class Sb3Settings(StrictModel):
    """Our keys of a config entry; the per-algo model (:func:`entry_model`) adds the SB3 arguments."""

    policy: Literal["MultiInputPolicy"] = "MultiInputPolicy"
    """The SB3 policy (the only one supported: the observation is a ``Dict``)."""
    n_timesteps: PositiveCount = 100_000
    """Total env steps of a run (all envs together)."""
    n_envs: PositiveCount = 1
    """Parallel envs."""
    observe: list[str] | None = None
    """Observation keys (default: the env's)."""
    scenario_overrides: dict[str, Any] = pydantic.Field(default_factory=dict)
    """Merged over the env's scenario."""
    normalize: bool = False
    """Wrap the envs in ``VecNormalize``."""
    norm_obs_keys: list[str] = pydantic.Field(default_factory=list)
    """Observation keys VecNormalize normalizes (none: rewards only)."""
    norm_reward: bool = True
    """VecNormalize normalizes the rewards (training env only)."""
    clip_obs: float = 10.0
    """VecNormalize's clip of the normalized observations."""
    eval_freq: Count = 0
    """Env steps between ``EvalCallback`` evaluations (0: none)."""
    eval_episodes: Count = 5
    """Episodes of each ``EvalCallback`` evaluation."""
    checkpoint_freq: Count = 0
    """Env steps between checkpoints (0: none)."""
    final_eval_episodes: Count = 30
    """Episodes of the final evaluation of the exported policy."""
    env_kwargs: dict[str, Any] = pydantic.Field(default_factory=dict)
    """More ``gym.make`` arguments (e.g. ``scenarios: [join_group, join_queue]`` of the mixed env)."""
    social_goal: bool = False
    """Observe USAN's perceived social goal (``usan_gym.agents.social_goal_feature``): the policy then
    needs no ground truth to find the join point."""


@functools.cache
def entry_model(algo: str) -> type[Sb3Settings]:
    """The model of one entry of ``configs/baselines/<algo>.yaml``: our keys plus the algorithm's arguments."""
    kwargs_model = {"ppo": PpoPolicyKwargs, "sac": SacPolicyKwargs}[algo]
    arguments: dict[str, Any] = {name: (AlgorithmValue, None) for name in algo_arguments(algo)}
    return pydantic.create_model(f"{algo.capitalize()}Entry", __base__=Sb3Settings,
                                 policy_kwargs=(kwargs_model | None, None), **arguments)


# ---------------------------------------------------------------------------------------- loading


@dataclass(frozen=True)
class Hyperparameters:
    """The hyperparameters of one run: an env's entry merged over ``default``.

    Attributes:
        algo: "ppo" or "sac".
        settings: The merged entry, validated (defaults filled in).
        values: The keys the files set, in file order (numbers normalized): what a training record stores.
        source: The file they came from.
    """

    algo: str
    settings: Sb3Settings
    values: dict[str, Any]
    source: str

    @property
    def algo_kwargs(self) -> dict[str, Any]:
        """The SB3 algorithm's constructor arguments the files set (schedules as SB3 callables)."""
        return {k: sb3_value(k, v) for k, v in self.values.items() if k not in TRAIN_KEYS and k != "policy_kwargs"}

    @property
    def schedule_kwargs(self) -> dict[str, Any]:
        """The files' learning rate and clip ranges: a resumed run trains with these, not the checkpoint's."""
        return {k: v for k, v in self.algo_kwargs.items() if k in SCHEDULE_ARGUMENTS}

    @property
    def gamma(self) -> float:
        """The algorithm's discount factor (SB3's default 0.99 when the files do not set it)."""
        return float(self.values.get("gamma", 0.99))

    @property
    def policy_kwargs(self) -> dict[str, Any]:
        """The JSON-friendly policy kwargs (as in the file)."""
        return dict(self.values.get("policy_kwargs") or {})

    def observe(self, no_image: bool) -> list[str] | None:
        """Observation keys: the config's ``observe``, without image and detections when ``no_image``."""
        base = self.settings.observe
        if not no_image:
            return None if base is None else list(base)
        keys = [k for k in (base or NO_IMAGE_KEYS) if k not in IMAGE_KEYS]
        return keys or list(NO_IMAGE_KEYS)


def _in_file_order(dumped: Mapping[str, Any], raw: Mapping[str, Any]) -> dict[str, Any]:
    """A model dump (validated values) in the order of the parsed YAML mapping it came from."""
    return {k: _in_file_order(dumped[k], raw[k]) if isinstance(dumped[k], dict) and isinstance(raw[k], Mapping)
            else dumped[k] for k in raw}


def _read_entries(algo: str, data: Any, source: str) -> dict[str, dict[str, Any]]:
    """Every entry of a parsed file, validated, as the keys it sets (file order)."""
    if not isinstance(data, Mapping):
        raise field_error(source, "", "must be a mapping of env id (or 'default') to hyperparameters")
    model = entry_model(algo)
    entries = {}
    for key, raw in data.items():
        entry = validate(model, raw, source, prefix=str(key))
        entries[str(key)] = _in_file_order(entry.model_dump(exclude_unset=True), raw)
    return entries


def load_hyperparameters(algo: str, env_id: str, path: str | Path | None = None) -> Hyperparameters:
    """The hyperparameters of ``algo`` for ``env_id``: the env's entry merged over ``default``.

    Args:
        algo: "ppo" or "sac".
        env_id: The env id (an entry of that name is optional).
        path: A YAML file (default: the shipped ``configs/baselines/<algo>.yaml``).

    Raises:
        ValueError: Unknown algo.
        usan_gym.config.ConfigError: Unreadable YAML, or an unknown / badly typed key (the message names
            the field and the file).
        FileNotFoundError: No file at ``path``.
    """
    algo_class(algo)
    if path is None:
        source = f"configs/baselines/{algo}.yaml"
        text = (resources.files("usan_gym.configs.baselines") / f"{algo}.yaml").read_text()
    else:
        if not Path(path).is_file():
            raise FileNotFoundError(f"config file not found: {path}")
        source, text = str(path), Path(path).read_text()
    entries = _read_entries(algo, read_yaml(text, source) or {}, source)
    merged = dict(entries.get("default", {}))
    for key, value in entries.get(env_id, {}).items():
        if key == "policy_kwargs" and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    settings = validate(entry_model(algo), merged, source, prefix=env_id)
    return Hyperparameters(algo, settings, merged, source)
