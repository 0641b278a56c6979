"""``usan-gym plot``: figures that need no evaluation run (learning curves, a still of an episode's animation)."""

from __future__ import annotations

import argparse
from pathlib import Path

from usan_gym.cli.common import env_ids
from usan_gym.experiments.plots import plot_learning_curves, save_episode_still, shipped_learning_curves
from usan_gym.experiments.runner import AGENT_FACTORIES


def cmd_learning_curves(args: argparse.Namespace) -> int:
    """Learning curves of every shipped RL policy on one figure."""
    records = shipped_learning_curves()
    path = plot_learning_curves(records, Path(args.out))
    print(f"wrote {path} ({', '.join(records)})")
    return 0


def cmd_frame(args: argparse.Namespace) -> int:
    """One episode with its animation; one frame of it as a PNG."""
    if args.agent not in AGENT_FACTORIES:
        raise ValueError(f"unknown agent {args.agent!r}; available: {sorted(AGENT_FACTORIES)}")
    (env_id,) = env_ids(args.env)
    path, record = save_episode_still(env_id, args.agent, args.seed, args.step, Path(args.out))
    print(f"{env_id} {args.agent} seed {args.seed}: {record.outcome} after {record.steps} steps")
    print(f"wrote {path} (frame {min(args.step, len(record.frames) - 1)} of {len(record.frames)})")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``usan-gym plot learning-curves`` and ``usan-gym plot frame``."""
    plot = subparsers.add_parser("plot", help="figures: learning curves, a still of an episode's animation")
    sub = plot.add_subparsers(dest="figure", required=True)
    curves = sub.add_parser("learning-curves", help="every shipped RL policy's learning curve on one figure")
    curves.add_argument("--out", default="docs/learning_curves.png", help="PNG to write")
    curves.set_defaults(func=cmd_learning_curves)
    frame = sub.add_parser("frame", help="run one episode and write one frame of its animation as a PNG")
    frame.add_argument("--env", default="usan/JoinQueue-v0", help="env id")
    frame.add_argument("--agent", default="usan", help="agent name")
    frame.add_argument("--seed", type=int, default=0)
    frame.add_argument("--step", type=int, default=40, help="control step of the frame (0 = after reset)")
    frame.add_argument("--out", default="docs/animation_frame_JoinQueue.png", help="PNG to write")
    frame.set_defaults(func=cmd_frame)
