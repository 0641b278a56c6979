"""``usan-gym bench``: the speed measurements of :mod:`usan_gym.experiments.bench`, printed."""

from __future__ import annotations

import argparse
import json

from usan_gym import training
from usan_gym.cli.common import env_ids
from usan_gym.experiments.bench import bench_context, bench_env, bench_evaluate, bench_planner


def cmd_bench(args: argparse.Namespace) -> int:
    """Run one benchmark (docs/architecture.md, "Speed") and print it (JSON for every part but env)."""
    if args.part == "planner":
        result = bench_planner()
    elif args.part == "context":
        result = bench_context()
    elif args.part == "train":
        result = training.bench_train(seconds=args.seconds)
    elif args.part == "evaluate":
        result = bench_evaluate(agent=args.agent, env_id=env_ids(args.envs or "usan/Hallway-v0")[0])
    else:
        result = bench_env(env_ids(args.envs or "usan/Hallway-v0"), seconds=args.seconds)
    if args.json or args.part != "env":
        print(json.dumps(result, indent=2))
        return 0
    print(f"{'env':24s} {'full [steps/s]':>15s} {'no image':>10s} {'bare sensors [1/s]':>19s} {'bare/full':>10s} "
          f"{'reset full [ms]':>16s} {'no image':>9s}")
    for env_id, r in result["per_env"].items():
        print(f"{env_id:24s} {r['steps_per_s_full']:15.0f} {r['steps_per_s_no_image']:10.0f} "
              f"{r['bare_sensor_per_s']:19.0f} {r['full_over_bare']:10.2f} {r['reset_ms_full']:16.1f} "
              f"{r['reset_ms_no_image']:9.1f}")
    print(f"(pinned to core {result['pinned_core']}; {result['seconds_per_measure']} s per measure)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``usan-gym bench``."""
    bench = subparsers.add_parser("bench", help="speed benchmarks")
    bench.add_argument("part", choices=["env", "planner", "context", "train", "evaluate"], help="what to measure")
    bench.add_argument("--envs", default=None, help="env ids, comma separated, or 'all' (default Hallway)")
    bench.add_argument("--seconds", type=float, default=3.0, help="seconds per measurement")
    bench.add_argument("--agent", default="usan", help="evaluate: the agent whose episodes are timed (default usan)")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.set_defaults(func=cmd_bench)
