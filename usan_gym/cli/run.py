"""``usan-gym run``: episodes of one agent, their metrics.json and animations."""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

from usan_gym.cli.common import add_set_argument, env_ids, scenario_overrides
from usan_gym.experiments.jobs import check_overrides
from usan_gym.experiments.runner import make_agent, run_episode, write_run


def cmd_run(args: argparse.Namespace) -> int:
    """Run episodes of one agent and write metrics.json and animations."""
    records = []
    ids, overrides = env_ids(args.env), scenario_overrides(args.overrides)
    check_overrides(ids, overrides)
    extra = {"scenario_overrides": overrides} if overrides else {}
    for env_id in ids:
        env = gym.make(env_id, render_mode="rgb_array" if not args.no_video else None, **extra)
        try:
            agent = make_agent(args.agent, env, args.seed)
            for k in tqdm(range(args.episodes), desc=f"{env_id} {args.agent}", unit="ep"):
                records.append(run_episode(env, agent, env_id, args.agent, args.seed + k,
                                           record_frames=not args.no_video))
            fps = env.metadata["render_fps"]
        finally:
            env.close()
    paths = write_run(records, Path(args.out), fps, video_format=args.video_format, scenario_overrides=overrides)
    for r in records:
        m = r.metrics
        print(f"{r.env_id:24s} {r.agent:8s} seed {r.seed:4d}  {r.outcome:18s} steps {r.steps:4d}  "
              f"path {m['path_length']:.2f} m  min person {m.get('min_person_distance', float('nan')):.2f} m")
    for p in paths:
        print(f"wrote {p}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``usan-gym run``."""
    run = subparsers.add_parser("run", help="run episodes of an agent, write metrics.json and an animation")
    run.add_argument("--env", default="usan/MultiContext-v0", help="env id(s), comma separated, or 'all'")
    run.add_argument("--agent", default="random", help="agent name (random)")
    run.add_argument("--episodes", type=int, default=1)
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--out", default="runs/latest", help="output folder")
    run.add_argument("--video-format", choices=["gif", "mp4"], default="gif")
    run.add_argument("--no-video", action="store_true", help="metrics only")
    add_set_argument(run)
    run.set_defaults(func=cmd_run)

