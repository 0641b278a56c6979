"""``usan-gym train``: Stable-Baselines3 PPO / SAC baselines on the usan-gym envs (DESIGN section 9).

Hyperparameters come from ``configs/baselines/<algo>.yaml`` (or ``--config``), validated strictly by
:func:`usan_gym.agents.sb3.load_hyperparameters`. Training runs ``n_envs`` envs in subprocesses
(``SubprocVecEnv``), a ``MultiInputPolicy`` with :class:`usan_gym.agents.sb3.UsanFeaturesExtractor`, the SB3
progress bar, TensorBoard logs (with the social metrics of every finished episode under ``social/``),
``EvalCallback`` and ``CheckpointCallback`` (VecNormalize statistics beside each checkpoint as NPZ). At the
end the policy is exported without pickle (``<name>.pt`` + ``<name>.json`` [+ ``<name>.npz``]), evaluated
on held-out seeds, and documented (``<name>.md``, learning curve ``<name>.png``).

Output folder layout (``--out DIR``): ``tb/`` (TensorBoard), ``checkpoints/`` (SB3 zips: for ``--resume``),
``eval/`` (EvalCallback's best model and evaluations.npz), and the exported ``<name>.*`` files.
"""

from __future__ import annotations

import functools
import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import usan_gym  # noqa: F401 - registers the ids in a fresh subprocess
from usan_gym.agents.sb3 import (
    NO_IMAGE_KEYS,
    Sb3Agent,
    algo_class,
    export_policy,
    load_hyperparameters,
    load_vecnormalize_npz,
    model_name,
    policy_kwargs_for_sb3,
    save_vecnormalize_npz,
)
from usan_gym.experiments.runner import run_episode
from usan_gym.scenario import deep_merge

#: Seeds of the final evaluation episodes: FINAL_EVAL_SEED + k (never used by training resets).
FINAL_EVAL_SEED = 100_000

#: Number of points of the stored learning curve (episodes are averaged in that many windows).
CURVE_POINTS = 40

#: Monitor's own episode keys (the rest of ``info["episode"]`` are the env's social metrics).
MONITOR_KEYS = ("r", "l", "t")


# ---------------------------------------------------------------------------------------- env wrappers


class _StashEpisode(gym.Wrapper):
    """Moves the env's ``info["episode"]`` (social metrics) to ``info["social_episode"]`` (under Monitor)."""

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if "episode" in info:
            info["social_episode"] = info.pop("episode")
        return obs, reward, terminated, truncated, info


@functools.lru_cache(maxsize=1)
def _social_monitor_class() -> type:
    # lazy: stable_baselines3 pulls in torch; only RL code needs it
    from stable_baselines3.common.monitor import Monitor

    class SocialMonitor(Monitor):
        """SB3 ``Monitor`` whose ``info["episode"]`` keeps the env's social metrics.

        SB3's Monitor overwrites ``info["episode"]`` with ``{"r", "l", "t"}``; this one gives
        ``info["episode"] = {**social metrics, "r": return, "l": length, "t": time [s]}``.
        """

        def __init__(self, env: gym.Env) -> None:
            super().__init__(_StashEpisode(env))

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            obs, reward, terminated, truncated, info = super().step(action)
            social = info.pop("social_episode", None)
            if social is not None and "episode" in info:
                info["episode"] = {**social, **info["episode"]}
            return obs, reward, terminated, truncated, info

    return SocialMonitor


def social_monitor(env: gym.Env) -> gym.Env:
    """``env`` in an SB3 ``Monitor`` that keeps the social metrics in ``info["episode"]`` (beside r, l, t)."""
    return _social_monitor_class()(env)


def make_env(env_id: str, observe: Sequence[str] | None = None,
             scenario_overrides: Mapping[str, Any] | None = None, monitor: bool = True) -> gym.Env:
    """One training env: ``gym.make`` with the observation keys and overrides, wrapped in :func:`social_monitor`."""
    kwargs: dict[str, Any] = {}
    if observe is not None:
        kwargs["observe"] = list(observe)
    if scenario_overrides:
        kwargs["scenario_overrides"] = dict(scenario_overrides)
    env = gym.make(env_id, **kwargs)
    return social_monitor(env) if monitor else env


def _env_factory(env_id: str, observe: Sequence[str] | None, overrides: Mapping[str, Any] | None) -> Any:
    return functools.partial(make_env, env_id, None if observe is None else tuple(observe),
                             None if not overrides else dict(overrides))


def make_vec_env(env_id: str, n_envs: int, observe: Sequence[str] | None, overrides: Mapping[str, Any] | None,
                 subprocess: bool = True) -> Any:
    """``n_envs`` envs in subprocesses (``SubprocVecEnv``; ``DummyVecEnv`` for one env or ``subprocess=False``)."""
    # lazy: stable_baselines3 pulls in torch; only RL code needs it
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = [_env_factory(env_id, observe, overrides) for _ in range(n_envs)]
    if subprocess and n_envs > 1:
        return SubprocVecEnv(fns)
    return DummyVecEnv(fns)


# ---------------------------------------------------------------------------------------- callbacks


def _callbacks() -> tuple[type, type, type]:
    """The callback classes (built lazily: stable-baselines3 is an optional dependency)."""
    # lazy: stable_baselines3 pulls in torch; only RL code needs it
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback


    class SocialMetricsCallback(BaseCallback):
        """Logs the social metrics of each finished episode (``info["episode"]``) to TensorBoard.

        Under ``social/<metric>`` (means over the episodes of each logging interval); also keeps one row
        per episode: timesteps, return, length, outcome, scenario.
        """

        def __init__(self) -> None:
            super().__init__()
            self.episodes: list[dict[str, Any]] = []

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if not ep:
                    continue
                for key, value in ep.items():
                    if key not in MONITOR_KEYS and isinstance(value, (int, float)) and math.isfinite(value):
                        self.logger.record_mean(f"social/{key}", float(value))
                self.episodes.append({"timesteps": int(self.num_timesteps), "r": float(ep["r"]), "l": int(ep["l"]),
                                      "outcome": info.get("outcome", ""), "scenario": info.get("scenario", "")})
            return True

    class NpzCheckpointCallback(CheckpointCallback):
        """``CheckpointCallback`` that writes VecNormalize statistics as NPZ (no pickle) beside each zip."""

        def _on_step(self) -> bool:
            keep = super()._on_step()
            vecnormalize = self.model.get_vec_normalize_env()
            if self.n_calls % self.save_freq == 0 and vecnormalize is not None:
                save_vecnormalize_npz(vecnormalize, Path(self._checkpoint_path(extension="zip")).with_suffix(
                    ".vecnormalize.npz"))
            return keep

    class StopAfterSeconds(BaseCallback):
        """Stops training after ``seconds`` of wall-clock; counts the env steps taken meanwhile."""

        def __init__(self, seconds: float) -> None:
            super().__init__()
            self.seconds = seconds
            self.start = 0.0
            self.start_steps = 0
            self.elapsed = 0.0

        def _on_training_start(self) -> None:
            self.start, self.start_steps = time.perf_counter(), int(self.model.num_timesteps)

        def _on_step(self) -> bool:
            self.elapsed = time.perf_counter() - self.start
            return self.elapsed < self.seconds

    return SocialMetricsCallback, NpzCheckpointCallback, StopAfterSeconds


# ---------------------------------------------------------------------------------------- training


@dataclass
class TrainResult:
    """What a training run produced."""

    model: Any
    files: list[Path]
    record: dict[str, Any]
    episodes: list[dict[str, Any]] = field(default_factory=list)


def _observe_keys(hp: Mapping[str, Any], no_image: bool) -> list[str] | None:
    """Observation keys: the config's ``observe``, without image and detections when ``no_image``."""
    if no_image:
        base = hp.get("observe")
        keys = [k for k in (base or NO_IMAGE_KEYS) if k not in ("image", "detections", "detections_mask")]
        return keys or list(NO_IMAGE_KEYS)
    return hp.get("observe")


def _wrap_normalize(venv: Any, hp: Mapping[str, Any], training: bool) -> Any:
    # lazy: stable_baselines3 pulls in torch; only RL code needs it
    from stable_baselines3.common.vec_env import VecNormalize

    if not hp.get("normalize", False):
        return venv
    keys = list(hp.get("norm_obs_keys", []))
    norm_reward = training and hp.get("norm_reward", True)
    return VecNormalize(venv, training=training, norm_obs=bool(keys), norm_reward=norm_reward,
                        norm_obs_keys=keys or None, clip_obs=float(hp.get("clip_obs", 10.0)),
                        gamma=float(hp.get("gamma", 0.99)))


def _transpose_images(venv: Any) -> Any:
    """``VecTransposeImage`` over ``venv`` when it has a channel-last image, as SB3 wraps the training env.

    The evaluation env must be wrapped the same way to sync VecNormalize statistics.
    """
    # lazy: stable_baselines3 pulls in torch; only RL code needs it
    from stable_baselines3.common.preprocessing import is_image_space, is_image_space_channels_first
    from stable_baselines3.common.vec_env import VecTransposeImage

    subspaces = venv.observation_space.spaces.values()
    if any(is_image_space(s) and not is_image_space_channels_first(s) for s in subspaces):
        return VecTransposeImage(venv)
    return venv


def learning_curve(episodes: Sequence[Mapping[str, Any]], points: int = CURVE_POINTS) -> dict[str, list[float]]:
    """Episodes (in finishing order) averaged in ``points`` consecutive windows.

    Returns:
        ``timesteps`` (env steps at the window's last episode), ``episode_return`` (mean return),
        ``success_rate`` and ``collision_rate`` (fractions), ``episodes`` (per window).
    """
    if not episodes:
        return {"timesteps": [], "episode_return": [], "success_rate": [], "collision_rate": [], "episodes": []}
    chunks = np.array_split(np.arange(len(episodes)), min(points, len(episodes)))
    t = np.array([e["timesteps"] for e in episodes])
    r = np.array([e["r"] for e in episodes])
    s = np.array([e["outcome"] == "success" for e in episodes], dtype=float)
    c = np.array([str(e["outcome"]).startswith("collision") for e in episodes], dtype=float)
    return {"timesteps": [int(t[i[-1]]) for i in chunks],
            "episode_return": [round(float(r[i].mean()), 4) for i in chunks],
            "success_rate": [round(float(s[i].mean()), 4) for i in chunks],
            "collision_rate": [round(float(c[i].mean()), 4) for i in chunks], "episodes": [len(i) for i in chunks]}


def plot_learning_curve(curve: Mapping[str, Sequence[float]], title: str, path: Path) -> Path:
    """PNG of the mean episode return and the success / collision rates against env steps."""
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib costs ~0.3 s to import; only figures need it
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(6, 4.5), sharex=True)
    ax_r.plot(curve["timesteps"], curve["episode_return"], marker=".")
    ax_r.set_ylabel("episode return")
    ax_r.set_title(title, fontsize=9)
    ax_s.plot(curve["timesteps"], curve["success_rate"], marker=".", label="success")
    ax_s.plot(curve["timesteps"], curve["collision_rate"], marker=".", label="collision")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_ylabel("rate")
    ax_s.set_xlabel("env steps")
    ax_s.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def evaluate_policy_file(policy_json: Path, env_id: str, episodes: int, observe: Sequence[str] | None,
                         overrides: Mapping[str, Any] | None, seed: int = FINAL_EVAL_SEED) -> dict[str, Any]:
    """Deterministic episodes of an exported policy (loaded back from its files) on seeds seed .. seed+n-1.

    Returns:
        ``episodes``, ``success_rate``, ``collision_rate``, ``timeout_rate``, ``mean_return``, ``metrics``
        (means of ``info["episode"]``), ``seeds`` and, for the mixed env, ``per_scenario`` success rates.
    """
    agent = Sb3Agent.load(policy_json)
    env = make_env(env_id, observe, overrides, monitor=False)
    rows = []
    try:
        for k in range(episodes):
            rec = run_episode(env, agent, env_id, agent.algo, seed + k)
            rows.append((rec, getattr(env.unwrapped, "scenario_name", None)))
    finally:
        env.close()
    outcomes = np.array([r.outcome for r, _ in rows])
    names = sorted({k for r, _ in rows for k in r.metrics})
    result: dict[str, Any] = {
        "episodes": episodes, "seeds": [seed, seed + episodes - 1],
        "success_rate": float(np.mean(outcomes == "success")),
        "collision_rate": float(np.mean(np.char.startswith(outcomes.astype(str), "collision"))),
        "timeout_rate": float(np.mean(outcomes == "timeout")),
        "mean_return": float(np.mean([r.total_reward for r, _ in rows])),
        "metrics": {n: float(np.mean([r.metrics[n] for r, _ in rows if n in r.metrics])) for n in names},
    }
    scenarios = [s for _, s in rows if s]
    if scenarios:
        result["per_scenario"] = {
            s: {"episodes": int(sum(x == s for x in scenarios)),
                "success_rate": float(np.mean([r.outcome == "success" for r, x in rows if x == s])),
                "collision_rate": float(np.mean([r.outcome.startswith("collision") for r, x in rows if x == s]))}
            for s in sorted(set(scenarios))}
    return result


def _markdown(record: Mapping[str, Any], name: str) -> str:
    """The human-readable training record beside the shipped files."""
    tr, ev, curve = record["training"], record.get("evaluation", {}), record["learning_curve"]
    lines = [
        f"# {name}: {record['algo'].upper()} on `{record['env_id']}`", "",
        f"- command: `{tr['command']}`",
        f"- seed {tr['seed']}, {tr['timesteps']} env steps ({tr['n_envs']} envs, {tr['vec_env']}), "
        f"wall-clock {tr['wall_clock_s']:.0f} s ({tr['steps_per_s']:.0f} env steps/s incl. updates)",
        f"- observation keys: {', '.join(record['observe'])}" + ("" if "image" in record["observe"] else
                                                                 " (trained without the camera image)"),
        f"- stable-baselines3 {tr['versions']['stable_baselines3']}, torch {tr['versions']['torch']}",
        f"- files: `{name}.json` (this record + rebuild recipe), `{name}.pt` (state_dict, "
        "`torch.load(weights_only=True)`), learning curve `" + f"{name}.png`", "",
        "## Final evaluation (deterministic policy, held-out seeds)", "",
        f"{ev.get('episodes', 0)} episodes, seeds {ev.get('seeds')}: "
        f"success {ev.get('success_rate', float('nan')):.2f}, "
        f"collision {ev.get('collision_rate', float('nan')):.2f}, timeout {ev.get('timeout_rate', float('nan')):.2f}, "
        f"mean return {ev.get('mean_return', float('nan')):.2f}", "",
    ]
    if "per_scenario" in ev:
        lines += ["| scenario | episodes | success | collision |", "|---|---|---|---|"]
        lines += [f"| {s} | {v['episodes']} | {v['success_rate']:.2f} | {v['collision_rate']:.2f} |"
                  for s, v in ev["per_scenario"].items()]
        lines.append("")
    if ev.get("metrics"):
        lines += ["| metric | mean |", "|---|---|"] + [f"| {k} | {v:.3f} |" for k, v in ev["metrics"].items()] + [""]
    lines += ["## Learning curve (training episodes, windowed means)", "",
              "| env steps | episodes | return | success | collision |", "|---|---|---|---|---|"]
    lines += [f"| {t} | {n} | {r:.2f} | {s:.2f} | {c:.2f} |" for t, n, r, s, c in zip(
        curve["timesteps"], curve["episodes"], curve["episode_return"], curve["success_rate"],
        curve["collision_rate"], strict=True)]
    lines += ["", "## Hyperparameters", "", "```json", json.dumps(tr["hyperparameters"], indent=2), "```", ""]
    return "\n".join(lines)


def train(algo: str, env_id: str, timesteps: int | None = None, n_envs: int | None = None, seed: int = 0,
          config: str | Path | None = None, out: str | Path = "runs/train", no_image: bool = False,
          resume: str | Path | None = None, name: str | None = None, progress_bar: bool = True,
          subprocess: bool = True, overrides: Mapping[str, Any] | None = None,
          final_eval_episodes: int | None = None, command: str | None = None, torch_threads: int = 1) -> TrainResult:
    """Train ``algo`` on ``env_id`` and export, evaluate and document the policy.

    Args:
        algo: "ppo" or "sac".
        env_id: A registered usan-gym id.
        timesteps: Total env steps (default: the config's ``n_timesteps``); with ``resume``, the total
            including the checkpoint's steps.
        n_envs: Parallel envs (default: the config's ``n_envs``).
        seed: Seed of SB3 (torch, the action noise) and of the envs' first resets (seed + i).
        config: Hyperparameter YAML (default: the shipped ``configs/baselines/<algo>.yaml``).
        out: Output folder.
        no_image: Observe without image and detections (no camera rendering).
        resume: An SB3 checkpoint zip of this run to continue from.
        name: Stem of the exported files (default ``usan_gym.agents.sb3.model_name(algo, env_id)``).
        progress_bar: SB3's progress bar.
        subprocess: ``SubprocVecEnv`` (else ``DummyVecEnv``, for tests).
        overrides: Scenario overrides merged over the config's ``scenario_overrides``.
        final_eval_episodes: Episodes of the final evaluation (default: the config's, 30).
        command: The command line recorded in the JSON (default: rebuilt from the arguments).
        torch_threads: ``torch.set_num_threads`` (1: on 2 busy cores, 2 threads made PPO with 2
            subprocess envs 14x slower, 21 vs 289 env steps/s).
    """
    # lazy: stable_baselines3 pulls in torch; only RL code needs it
    import stable_baselines3
    import torch
    from stable_baselines3.common.callbacks import CallbackList, EvalCallback


    if env_id not in usan_gym.ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; known: {list(usan_gym.ENV_IDS)}")
    torch.set_num_threads(torch_threads)
    hp = load_hyperparameters(algo, env_id, config)
    total = int(timesteps if timesteps is not None else hp.get("n_timesteps", 100_000))
    n_envs = int(n_envs if n_envs is not None else hp.get("n_envs", 1))
    if total < 1 or n_envs < 1:
        raise ValueError(f"timesteps and n_envs must be at least 1, got {total} and {n_envs}")
    observe = _observe_keys(hp, no_image)
    scen = deep_merge(hp.get("scenario_overrides", {}), overrides or {})
    out = Path(out)
    name = name or model_name(algo, env_id)
    algo_kwargs = {k: v for k, v in hp.items() if k not in _TRAIN_ONLY and k != "policy_kwargs"}
    policy_kwargs = dict(hp.get("policy_kwargs", {}))
    command = command or _command(algo, env_id, total, n_envs, seed, config, out, no_image, resume, subprocess)

    venv = _wrap_normalize(make_vec_env(env_id, n_envs, observe, scen, subprocess), hp, training=True)
    eval_env = _transpose_images(_wrap_normalize(make_vec_env(env_id, 1, observe, scen, subprocess=False), hp,
                                                 training=False))
    eval_env.seed(seed + 10_000)
    social_cb, ckpt_cls, _ = _callbacks()
    social = social_cb()
    callbacks = [social]
    if hp.get("eval_freq", 0):
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=int(hp.get("eval_episodes", 5)),
                                      eval_freq=max(1, int(hp["eval_freq"]) // n_envs), log_path=str(out / "eval"),
                                      best_model_save_path=str(out / "eval"), deterministic=True, verbose=0))
    if hp.get("checkpoint_freq", 0):
        callbacks.append(ckpt_cls(max(1, int(hp["checkpoint_freq"]) // n_envs), str(out / "checkpoints"),
                                  name_prefix=name))
    cls = algo_class(algo)
    try:
        if resume is not None:
            model = cls.load(str(resume), env=venv, device="cpu", tensorboard_log=str(out / "tb"))
            vecnormalize = model.get_vec_normalize_env()
            npz = Path(resume).with_suffix(".vecnormalize.npz")
            if vecnormalize is not None:
                if not npz.is_file():
                    raise FileNotFoundError(f"{resume}: its VecNormalize statistics {npz} are missing")
                load_vecnormalize_npz(npz, vecnormalize)
            remaining = max(0, total - int(model.num_timesteps))
        else:
            model = cls("MultiInputPolicy", venv, seed=seed, device="cpu", verbose=0, tensorboard_log=str(out / "tb"),
                        policy_kwargs=policy_kwargs_for_sb3(policy_kwargs), **algo_kwargs)
            remaining = total
        started = time.perf_counter()
        start_steps = int(model.num_timesteps)
        if remaining:
            model.learn(total_timesteps=remaining, callback=CallbackList(callbacks), progress_bar=progress_bar,
                        reset_num_timesteps=resume is None, tb_log_name=name)
        wall = time.perf_counter() - started
        steps_done = int(model.num_timesteps) - start_steps
        curve = learning_curve(social.episodes)
        record: dict[str, Any] = {
            "env_id": env_id,
            "training": {
                "command": command, "seed": seed, "timesteps": int(model.num_timesteps), "n_envs": n_envs,
                "vec_env": "SubprocVecEnv" if subprocess and n_envs > 1 else "DummyVecEnv",
                "wall_clock_s": round(wall, 1), "steps_per_s": round(steps_done / wall, 1) if wall > 0 else 0.0,
                "resumed_from": None if resume is None else str(resume), "scenario_overrides": scen,
                "hyperparameters": hp, "episodes": len(social.episodes),
                "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
                             "usan_gym": usan_gym.__version__},
            },
            "learning_curve": curve,
        }
        files = export_policy(model.policy, algo, policy_kwargs, out / name, record, model.get_vec_normalize_env())
        n_final = int(final_eval_episodes if final_eval_episodes is not None else hp.get("final_eval_episodes", 30))
        if n_final:
            record["evaluation"] = evaluate_policy_file(files[0], env_id, n_final, observe, scen)
            saved = json.loads(files[0].read_text())
            saved["evaluation"] = record["evaluation"]
            files[0].write_text(json.dumps(saved, indent=2) + "\n")
        else:
            saved = json.loads(files[0].read_text())
        files.append(plot_learning_curve(curve, f"{algo.upper()} {env_id} (seed {seed})", out / f"{name}.png"))
        md = out / f"{name}.md"
        md.write_text(_markdown(saved, name))
        files.append(md)
        return TrainResult(model, files, saved, social.episodes)
    finally:
        venv.close()
        eval_env.close()


#: Config keys that are not SB3 algorithm arguments.
_TRAIN_ONLY = ("policy", "n_timesteps", "n_envs", "observe", "scenario_overrides", "normalize", "norm_obs_keys",
               "norm_reward", "clip_obs", "eval_freq", "eval_episodes", "checkpoint_freq", "final_eval_episodes")


def _command(algo: str, env_id: str, timesteps: int, n_envs: int, seed: int, config: Any, out: Path,
             no_image: bool, resume: Any, subprocess: bool = True) -> str:
    parts = ["usan-gym", "train", "--algo", algo, "--env", env_id, "--timesteps", str(timesteps), "--n-envs",
             str(n_envs), "--seed", str(seed), "--out", str(out)]
    if config:
        parts += ["--config", str(config)]
    if no_image:
        parts.append("--no-image")
    if resume:
        parts += ["--resume", str(resume)]
    if not subprocess:
        parts += ["--vec-env", "dummy"]
    return " ".join(parts)


# ---------------------------------------------------------------------------------------- bench


def ppo_training_steps_per_s(image: bool, seconds: float = 30.0, env_id: str = "usan/Hallway-v0", n_envs: int = 2,
                             seed: int = 0, subprocess: bool = True, torch_threads: int = 1) -> float:
    """Env steps per second of PPO training (rollouts + updates) with ``n_envs`` subprocess envs.

    Uses the shipped PPO hyperparameters with ``n_steps = 128`` per env (so that updates happen within a
    short measurement); rate = env steps taken / wall-clock seconds from the first step, env creation and
    model set-up excluded.

    Args:
        image: Full observation (camera image and detections) if True, else without them.
        seconds: Wall-clock length of the measurement [s].
        env_id: Env id.
        n_envs: Subprocess envs.
        seed: Seed.
        subprocess: ``SubprocVecEnv`` (else ``DummyVecEnv``).
        torch_threads: ``torch.set_num_threads``.
    """
    # lazy: torch takes about a second to import; env-only users never load it
    import torch
    from stable_baselines3 import PPO


    torch.set_num_threads(torch_threads)
    hp = load_hyperparameters("ppo", env_id)
    observe = None if image else _observe_keys(hp, True)
    kwargs = {k: v for k, v in hp.items() if k not in _TRAIN_ONLY and k != "policy_kwargs"}
    kwargs.update(n_steps=128, batch_size=64)
    venv = make_vec_env(env_id, n_envs, observe, hp.get("scenario_overrides"), subprocess=subprocess)
    try:
        model = PPO("MultiInputPolicy", venv, seed=seed, device="cpu", verbose=0,
                    policy_kwargs=policy_kwargs_for_sb3(hp.get("policy_kwargs", {})), **kwargs)
        *_, stop_cls = _callbacks()
        stop = stop_cls(seconds)
        model.learn(total_timesteps=10**9, callback=stop, progress_bar=False)
        return (int(model.num_timesteps) - stop.start_steps) / max(stop.elapsed, 1e-9)
    finally:
        venv.close()


def bench_train(seconds: float = 20.0) -> dict[str, object]:
    """``bench train``: PPO training throughput (env steps/s) with 2 subprocess envs, with and without the image."""
    return {
        "ppo_steps_per_s_image": ppo_training_steps_per_s(image=True, seconds=seconds),
        "ppo_steps_per_s_no_image": ppo_training_steps_per_s(image=False, seconds=seconds),
        "n_envs": 2,
        "vec_env": "SubprocVecEnv",
    }
