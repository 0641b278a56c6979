"""``usan-gym train``: Stable-Baselines3 PPO / SAC baselines on the usan-gym envs.

See docs/architecture.md, "Baselines". A run is described by a :class:`TrainConfig`; :func:`train`
loads the hyperparameters (``configs/baselines/<algo>.yaml`` or ``--config``, validated by
:mod:`usan_gym.training.hyperparameters`), builds ``n_envs`` monitored envs (:mod:`usan_gym.training.vec_env`:
``SubprocVecEnv`` or ``DummyVecEnv``, optional ``VecNormalize``), a ``MultiInputPolicy`` with
:class:`usan_gym.agents.sb3.UsanFeaturesExtractor`, and learns with the SB3 progress bar, TensorBoard logs
(the social metrics of every finished episode under ``social/``), ``EvalCallback`` and checkpoints
(:mod:`usan_gym.training.callbacks`). At the end the policy is exported without pickle (``<name>.pt`` +
``<name>.json`` [+ ``<name>.npz``]), evaluated on held-out seeds (:mod:`usan_gym.training.evaluation`) and
documented (``<name>.md``, learning curve ``<name>.png``: :mod:`usan_gym.training.model_card`).

Output folder layout (``--out DIR``): ``tb/`` (TensorBoard), ``checkpoints/`` (SB3 zips: for ``--resume``),
``eval/`` (EvalCallback's best model and evaluations.npz), and the exported ``<name>.*`` files.
"""

from __future__ import annotations

import json
import shlex
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import stable_baselines3
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.vec_env import VecEnv

import usan_gym
from usan_gym.agents.sb3 import ALGOS, export_policy, load_vecnormalize_npz, model_name, policy_kwargs_for_sb3
from usan_gym.scenario import deep_merge
from usan_gym.seeds import DATA, check_not_evaluation
from usan_gym.training.callbacks import (
    NpzCheckpointCallback,
    SocialMetricsCallback,
    StopAfterSeconds,
    read_run_history,
)
from usan_gym.training.evaluation import evaluate_policy_file
from usan_gym.training.hyperparameters import Hyperparameters, algo_class, load_hyperparameters
from usan_gym.training.model_card import learning_curve, model_card, plot_learning_curve
from usan_gym.training.vec_env import (
    VEC_ENVS,
    make_vec_env,
    restore_vecnormalize,
    transpose_images,
    vec_env_name,
    wrap_normalize,
)

#: Seed offset of the EvalCallback env's resets (development seeds: seed + this).
EVAL_ENV_SEED_OFFSET = 10_000
#: Where RL training envs' first resets sit in the data seed set (image datasets use the set's start).
TRAINING_ENV_SEED_OFFSET = 5 * 10**10


@dataclass(frozen=True)
class TrainConfig:
    """One training run: what ``usan-gym train`` parses.

    Attributes:
        algo: "ppo" or "sac".
        env_id: A registered usan-gym id.
        timesteps: Total env steps (default: the config's ``n_timesteps``); with ``resume``, the total
            including the checkpoint's steps.
        n_envs: Parallel envs (default: the config's ``n_envs``).
        seed: Seed of SB3 (torch, the action noise) and of the envs' first resets (seed + i).
        config: Hyperparameter YAML (default: the shipped ``configs/baselines/<algo>.yaml``).
        out: Output folder (default ``runs/train/<name>``).
        no_image: Observe without image and detections (no camera rendering).
        resume: An SB3 checkpoint zip of this run to continue from.
        name: Stem of the exported files (default ``usan_gym.agents.sb3.model_name(algo, env_id)``).
        final_eval_episodes: Episodes of the final evaluation (default: the config's).
        vec_env: "subproc" (``SubprocVecEnv`` for more than one env) or "dummy" (``DummyVecEnv``).
        torch_threads: ``torch.set_num_threads`` (1: on 2 busy cores, 2 threads made PPO with 2
            subprocess envs 14x slower, 21 vs 289 env steps/s).
        progress_bar: SB3's progress bar (tqdm + rich).
        scenario_overrides: Merged over the config's ``scenario_overrides`` (Python callers only).
        command: The command line to record (the CLI passes its own; default: :meth:`command_line`).
    """

    algo: str
    env_id: str
    timesteps: int | None = None
    n_envs: int | None = None
    seed: int = 0
    config: str | Path | None = None
    out: str | Path | None = None
    no_image: bool = False
    resume: str | Path | None = None
    name: str | None = None
    final_eval_episodes: int | None = None
    vec_env: str = "subproc"
    torch_threads: int = 1
    progress_bar: bool = True
    scenario_overrides: Mapping[str, Any] | None = None
    command: str | None = None

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"unknown algo {self.algo!r}; available: {list(ALGOS)}")
        if self.env_id not in usan_gym.ENV_IDS:
            raise ValueError(f"unknown env id {self.env_id!r}; known: {list(usan_gym.ENV_IDS)}")
        if self.vec_env not in VEC_ENVS:
            raise ValueError(f"unknown vec_env {self.vec_env!r}; choose one of {list(VEC_ENVS)}")
        for key in ("timesteps", "n_envs", "torch_threads"):
            if getattr(self, key) is not None and getattr(self, key) < 1:
                raise ValueError(f"{key} must be at least 1, got {getattr(self, key)}")
        if self.final_eval_episodes is not None and self.final_eval_episodes < 0:
            raise ValueError(f"final_eval_episodes must be at least 0, got {self.final_eval_episodes}")

    @property
    def stem(self) -> str:
        """Stem of the exported files."""
        return self.name or model_name(self.algo, self.env_id)

    @property
    def out_dir(self) -> Path:
        """The output folder."""
        return Path(self.out) if self.out is not None else Path("runs/train") / self.stem

    def command_line(self, timesteps: int, n_envs: int) -> str:
        """An ``usan-gym train`` line that reruns this config (steps and envs as resolved)."""
        parts = ["usan-gym", "train", "--algo", self.algo, "--env", self.env_id, "--timesteps", str(timesteps),
                 "--n-envs", str(n_envs), "--seed", str(self.seed), "--out", str(self.out_dir)]
        options = {"--config": self.config, "--name": self.name, "--resume": self.resume,
                   "--final-eval-episodes": self.final_eval_episodes}
        parts += [item for key, value in options.items() if value is not None for item in (key, str(value))]
        parts += ["--no-image"] if self.no_image else []
        parts += ["--vec-env", self.vec_env] if self.vec_env != "subproc" else []
        parts += ["--torch-threads", str(self.torch_threads)] if self.torch_threads != 1 else []
        parts += ["--no-progress"] if not self.progress_bar else []
        return shlex.join(parts)


@dataclass
class TrainResult:
    """What a training run produced.

    Attributes:
        model: The trained SB3 model (its envs closed).
        files: The written files: ``<name>.json``, ``.pt`` [, ``.npz``], ``.png``, ``.md``.
        record: The exported JSON record (with the final evaluation when there was one).
        episodes: One row per training episode (see :class:`~usan_gym.training.callbacks.SocialMetricsCallback`).
    """

    model: Any
    files: list[Path]
    record: dict[str, Any]
    episodes: list[dict[str, Any]] = field(default_factory=list)


@dataclass(frozen=True)
class RunPlan:
    """A :class:`TrainConfig` resolved against its hyperparameters (defaults filled in, command chosen).

    Attributes:
        config: The config.
        hp: Its hyperparameters.
        timesteps: Total env steps.
        n_envs: Parallel envs.
        observe: Observation keys (None: the env's).
        scenario: Scenario overrides (the config file's, then the caller's).
        out: Output folder.
        name: Stem of the exported files.
        command: The command line recorded in the exported files.
    """

    config: TrainConfig
    hp: Hyperparameters
    timesteps: int
    n_envs: int
    observe: list[str] | None
    scenario: dict[str, Any]
    out: Path
    name: str
    command: str


def training_env_seed(seed: int) -> int:
    """The first reset seed of the training envs of run ``seed`` (env i resets with it + i): a data seed.

    Later resets draw their worlds from each env's generator, so every training world descends from
    :data:`usan_gym.seeds.DATA`, never from a development or evaluation seed.
    """
    seed_value = DATA.seed(TRAINING_ENV_SEED_OFFSET + int(seed) * 1000)
    check_not_evaluation(seed_value, "RL training envs")
    return seed_value


def plan_run(config: TrainConfig) -> RunPlan:
    """Load the hyperparameters and resolve the config's defaults against them."""
    hp = load_hyperparameters(config.algo, config.env_id, config.config)
    total = config.timesteps if config.timesteps is not None else hp.settings.n_timesteps
    n_envs = config.n_envs if config.n_envs is not None else hp.settings.n_envs
    return RunPlan(config, hp, total, n_envs, hp.observe(config.no_image),
                 deep_merge(hp.settings.scenario_overrides, config.scenario_overrides or {}), config.out_dir,
                 config.stem, config.command or config.command_line(total, n_envs))


def build_envs(p: RunPlan) -> tuple[VecEnv, VecEnv]:
    """The training envs and the (one, in-process) env of ``EvalCallback``, wrapped alike."""
    s = p.hp.settings
    venv = wrap_normalize(make_vec_env(p.config.env_id, p.n_envs, p.observe, p.scenario, p.config.vec_env,
                                       s.env_kwargs, s.social_goal), p.hp, training=True)
    eval_env = make_vec_env(p.config.env_id, 1, p.observe, p.scenario, "dummy", s.env_kwargs, s.social_goal)
    eval_env = transpose_images(wrap_normalize(eval_env, p.hp, training=False))
    eval_env.seed(p.config.seed + EVAL_ENV_SEED_OFFSET)
    return venv, eval_env


def build_callbacks(p: RunPlan, eval_env: VecEnv, history: dict[str, Any] | None = None
                    ) -> tuple[SocialMetricsCallback, list[BaseCallback]]:
    """The social-metrics callback and every callback of the run (evaluation, checkpoints if configured).

    Args:
        p: The run.
        eval_env: The env of ``EvalCallback``.
        history: The episodes and wall-clock of the runs this one resumes (:func:`read_run_history`).
    """
    settings, out = p.hp.settings, p.out
    history = history or {"episodes": [], "wall_clock_s": 0.0}
    social = SocialMetricsCallback()
    social.episodes = list(history["episodes"])
    callbacks: list[BaseCallback] = [social]
    if settings.eval_freq:
        callbacks.append(EvalCallback(eval_env, n_eval_episodes=settings.eval_episodes,
                                      eval_freq=max(1, settings.eval_freq // p.n_envs), log_path=str(out / "eval"),
                                      best_model_save_path=str(out / "eval"), deterministic=True, verbose=0))
    if settings.checkpoint_freq:
        callbacks.append(NpzCheckpointCallback(max(1, settings.checkpoint_freq // p.n_envs), str(out / "checkpoints"),
                                               name_prefix=p.name, social=social, history=history))
    return social, callbacks


def build_model(p: RunPlan, venv: VecEnv) -> BaseAlgorithm:
    """A fresh SB3 model on ``venv``, or the checkpoint of ``resume`` (with its VecNormalize statistics).

    A resumed model trains with the config's learning rate and clip ranges where the config sets them
    (the training record stores the config, so it stays true), e.g. a run stopped under a constant rate
    may continue under ``lin_`` decay.
    """
    cls, tb = algo_class(p.config.algo), str(p.out / "tb")
    if p.config.resume is None:
        model = cls("MultiInputPolicy", venv, seed=p.config.seed, device="cpu", verbose=0, tensorboard_log=tb,
                    policy_kwargs=policy_kwargs_for_sb3(p.hp.policy_kwargs), **p.hp.algo_kwargs)
        # SB3 seeded the envs with seed + i; training worlds come from the data seed set instead.
        venv.seed(training_env_seed(p.config.seed))
        return model
    resume = Path(p.config.resume)
    model = cls.load(str(resume), env=venv, device="cpu", tensorboard_log=tb, **p.hp.schedule_kwargs)
    # Fresh data worlds after the checkpoint's (the envs' generators are not in the checkpoint).
    venv.seed(training_env_seed(p.config.seed) + int(model.num_timesteps))
    vecnormalize = model.get_vec_normalize_env()
    if vecnormalize is not None:
        npz = resume.with_suffix(".vecnormalize.npz")
        if not npz.is_file():
            raise FileNotFoundError(f"{resume}: its VecNormalize statistics {npz} are missing")
        restore_vecnormalize(load_vecnormalize_npz(npz), vecnormalize)
    return model


def learn(p: RunPlan, model: BaseAlgorithm, callbacks: list[BaseCallback]) -> tuple[float, int]:
    """Train up to the run's total steps; returns (wall-clock [s], env steps taken)."""
    start_steps = int(model.num_timesteps)
    remaining = p.timesteps if p.config.resume is None else max(0, p.timesteps - start_steps)
    started = time.perf_counter()
    if remaining:
        model.learn(total_timesteps=remaining, callback=CallbackList(callbacks), progress_bar=p.config.progress_bar,
                    reset_num_timesteps=p.config.resume is None, tb_log_name=p.name)
    return time.perf_counter() - started, int(model.num_timesteps) - start_steps


def training_record(p: RunPlan, model: BaseAlgorithm, episodes: list[dict[str, Any]], wall: float,
                    steps: int) -> dict[str, Any]:
    """What the exported JSON says about the run (command, seed, steps, speed, versions, learning curve)."""
    c = p.config
    return {
        "env_id": c.env_id,
        "training": {
            "command": p.command, "seed": c.seed, "timesteps": int(model.num_timesteps), "n_envs": p.n_envs,
            "vec_env": vec_env_name(c.vec_env, p.n_envs), "wall_clock_s": round(wall, 1),
            "steps_per_s": round(steps / wall, 1) if wall > 0 else 0.0,
            "resumed_from": None if c.resume is None else str(c.resume), "scenario_overrides": p.scenario,
            "hyperparameters": p.hp.values, "episodes": len(episodes),
            "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
                         "usan_gym": usan_gym.__version__},
        },
        "learning_curve": learning_curve(episodes),
    }


def export_and_evaluate(p: RunPlan, model: BaseAlgorithm, record: dict[str, Any]) -> tuple[list[Path], dict[str, Any]]:
    """Export the policy, evaluate the exported files, write the curve and the card; (files, saved record)."""
    c = p.config
    files = export_policy(model.policy, c.algo, p.hp.policy_kwargs, p.out / p.name, record,
                          model.get_vec_normalize_env())
    saved = json.loads(files[0].read_text())
    episodes = c.final_eval_episodes if c.final_eval_episodes is not None else p.hp.settings.final_eval_episodes
    if episodes:
        saved["evaluation"] = evaluate_policy_file(files[0], c.env_id, episodes, p.observe, p.scenario,
                                                   env_kwargs=p.hp.settings.env_kwargs)
        files[0].write_text(json.dumps(saved, indent=2) + "\n")
    title = f"{c.algo.upper()} {c.env_id} (seed {c.seed})"
    files.append(plot_learning_curve(saved["learning_curve"], title, p.out / f"{p.name}.png"))
    card = p.out / f"{p.name}.md"
    card.write_text(model_card(saved, p.name))
    return [*files, card], saved


def train(config: TrainConfig) -> TrainResult:
    """Train ``config.algo`` on ``config.env_id``, then export, evaluate and document the policy.

    Raises:
        ValueError: Unknown algo / env id, or a bad hyperparameter file (naming the field and file).
        FileNotFoundError: A missing config file, checkpoint or its VecNormalize statistics.
    """
    torch.set_num_threads(config.torch_threads)
    p = plan_run(config)
    history = read_run_history(Path(config.resume)) if config.resume is not None else None
    venv, eval_env = build_envs(p)
    try:
        social, callbacks = build_callbacks(p, eval_env, history)
        model = build_model(p, venv)
        wall, steps = learn(p, model, callbacks)
        record = training_record(p, model, social.episodes, wall, steps)
        if history is not None:  # the card covers the whole run: the checkpoint's part and this one
            total = wall + history["wall_clock_s"]
            record["training"]["wall_clock_s"] = round(total, 1)
            record["training"]["wall_clock_s_before_resume"] = history["wall_clock_s"]
            record["training"]["steps_per_s"] = round(model.num_timesteps / total, 1) if total > 0 else 0.0
        files, saved = export_and_evaluate(p, model, record)
        return TrainResult(model, files, saved, social.episodes)
    finally:
        venv.close()
        eval_env.close()


# ---------------------------------------------------------------------------------------- bench


def ppo_training_steps_per_s(image: bool, seconds: float = 30.0, env_id: str = "usan/Hallway-v0", n_envs: int = 2,
                             seed: int = 0, vec_env: str = "subproc", torch_threads: int = 1) -> float:
    """Env steps per second of PPO training (rollouts + updates) with ``n_envs`` envs.

    Uses the shipped PPO hyperparameters with ``n_steps = 128`` per env (so that updates happen within a
    short measurement); rate = env steps taken / wall-clock seconds from the first step, env creation and
    model set-up excluded.

    Args:
        image: Full observation (camera image and detections) if True, else without them.
        seconds: Wall-clock length of the measurement [s].
        env_id: Env id.
        n_envs: Envs.
        seed: Seed.
        vec_env: "subproc" (``SubprocVecEnv``) or "dummy" (``DummyVecEnv``).
        torch_threads: ``torch.set_num_threads``.
    """
    torch.set_num_threads(torch_threads)
    hp = load_hyperparameters("ppo", env_id)
    observe = None if image else hp.observe(no_image=True)
    kwargs = {**hp.algo_kwargs, "n_steps": 128, "batch_size": 64}
    venv = make_vec_env(env_id, n_envs, observe, hp.settings.scenario_overrides, vec_env=vec_env)
    try:
        model = PPO("MultiInputPolicy", venv, seed=seed, device="cpu", verbose=0,
                    policy_kwargs=policy_kwargs_for_sb3(hp.policy_kwargs), **kwargs)
        stop = StopAfterSeconds(seconds)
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
