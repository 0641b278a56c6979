"""``usan-gym train``: parse the arguments, train a Stable-Baselines3 baseline, print what it wrote.

The training library loads on first use (``training.train``): ``usan-gym --help`` does not import
stable-baselines3 through this module.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from usan_gym import training

#: The algorithms ``--algo`` offers (those of :mod:`usan_gym.agents.sb3`, not imported here: it imports SB3).
ALGO_CHOICES = ("ppo", "sac")

#: ``--vec-env``: all envs in subprocesses or all in this process (:data:`usan_gym.training.vec_env.VEC_ENVS`).
VEC_ENV_CHOICES = ("subproc", "dummy")


def register(subparsers: Any) -> None:
    """Add ``usan-gym train``."""
    p = subparsers.add_parser("train", help="train a Stable-Baselines3 PPO / SAC baseline on an env")
    p.add_argument("--algo", choices=ALGO_CHOICES, required=True)
    p.add_argument("--env", default="usan/MixedContext-v0", help="env id")
    p.add_argument("--timesteps", type=int, default=None, help="total env steps (default: the config's n_timesteps)")
    p.add_argument("--n-envs", type=int, default=None, help="subprocess envs (default: the config's n_envs)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--config", default=None, help="hyperparameter YAML (default: configs/baselines/<algo>.yaml)")
    p.add_argument("--out", default=None, help="output folder (default: runs/train/<name>)")
    p.add_argument("--name", default=None, help="stem of the exported files (default: <algo>_<env>)")
    p.add_argument("--no-image", action="store_true", help="observe without the camera image and detections")
    p.add_argument("--resume", default=None, help="SB3 checkpoint zip (from <out>/checkpoints) to continue")
    p.add_argument("--final-eval-episodes", type=int, default=None, help="episodes of the final evaluation")
    p.add_argument("--vec-env", choices=VEC_ENV_CHOICES, default="subproc",
                   help="SubprocVecEnv (default) or DummyVecEnv (all envs in this process)")
    p.add_argument("--torch-threads", type=int, default=1, help="torch.set_num_threads (default 1)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_handle)


def command_line(args: argparse.Namespace) -> str | None:
    """The command as typed: ``usan-gym`` and the arguments.

    ``args.argv`` when the caller of the parser kept the arguments there, else this process's own
    arguments when they are this command (``usan-gym train ...``); None otherwise (a Python caller: the
    library then records an equivalent command built from the config).
    """
    argv = getattr(args, "argv", None)
    if argv is None and sys.argv[1:2] == ["train"]:
        argv = sys.argv[1:]
    return None if argv is None else shlex.join(["usan-gym", *argv])


def _handle(args: argparse.Namespace) -> int:
    config = training.TrainConfig(
        algo=args.algo, env_id=args.env, timesteps=args.timesteps, n_envs=args.n_envs, seed=args.seed,
        config=args.config, out=args.out, no_image=args.no_image, resume=args.resume, name=args.name,
        final_eval_episodes=args.final_eval_episodes, vec_env=args.vec_env, torch_threads=args.torch_threads,
        progress_bar=not args.no_progress, command=command_line(args))
    result = training.train(config)
    tr, ev = result.record["training"], result.record.get("evaluation")
    print(f"{args.algo} on {args.env}: {tr['timesteps']} steps in {tr['wall_clock_s']:.0f} s "
          f"({tr['steps_per_s']:.0f} steps/s)")
    if ev:
        print(f"final evaluation, {ev['episodes']} episodes: success {ev['success_rate']:.2f}, "
              f"collision {ev['collision_rate']:.2f}, timeout {ev['timeout_rate']:.2f}")
    for path in result.files:
        print(f"wrote {path}")
    return 0
