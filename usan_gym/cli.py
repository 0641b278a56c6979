"""The ``usan-gym`` command line: evaluate agents, run episodes, train, make datasets, benchmark."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm


def _env_ids(value: str | None) -> list[str]:
    import usan_gym

    if not value or value == "all":
        return list(usan_gym.ENV_IDS)
    ids = [v.strip() for v in value.split(",") if v.strip()]
    unknown = [i for i in ids if i not in usan_gym.ENV_IDS]
    if unknown:
        raise SystemExit(f"usan-gym: unknown env id(s) {unknown}; known: {list(usan_gym.ENV_IDS)}")
    return ids


def cmd_run(args: argparse.Namespace) -> int:
    """Run episodes of one agent and write metrics.json and animations."""
    import gymnasium as gym

    from usan_gym.runner import make_agent, run_episode, write_run

    records = []
    for env_id in _env_ids(args.env):
        env = gym.make(env_id, render_mode="rgb_array" if not args.no_video else None)
        try:
            agent = make_agent(args.agent, env, args.seed)
            for k in tqdm(range(args.episodes), desc=f"{env_id} {args.agent}", unit="ep"):
                records.append(run_episode(env, agent, env_id, args.agent, args.seed + k,
                                           record_frames=not args.no_video))
            fps = env.metadata["render_fps"]
        finally:
            env.close()
    paths = write_run(records, Path(args.out), fps, video_format=args.video_format)
    for r in records:
        m = r.metrics
        print(f"{r.env_id:24s} {r.agent:8s} seed {r.seed:4d}  {r.outcome:18s} steps {r.steps:4d}  "
              f"path {m['path_length']:.2f} m  min person {m.get('min_person_distance', float('nan')):.2f} m")
    for p in paths:
        print(f"wrote {p}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Agents x envs x seeded episodes: tables, episodes.csv, summary.json, plots."""
    from usan_gym.evaluate import evaluate, format_table
    from usan_gym.runner import AGENT_FACTORIES, DEFAULT_AGENTS

    agents = [a.strip() for a in (args.agents or ",".join(DEFAULT_AGENTS)).split(",") if a.strip()]
    unknown = [a for a in agents if a not in AGENT_FACTORIES]
    if unknown:
        raise SystemExit(f"usan-gym: unknown agent(s) {unknown}; available: {sorted(AGENT_FACTORIES)}")
    out = Path(args.out) if args.out else None
    from usan_gym.registration import SCENARIOS

    # "all" means the seven context envs; the mixed-context training env can be named explicitly.
    env_ids = list(SCENARIOS) if args.envs in (None, "", "all") else _env_ids(args.envs)
    result = evaluate(env_ids, agents, args.episodes, args.seed, out, workers=args.workers,
                      backend=args.backend, show_progress=not args.json)
    if args.json:
        print(json.dumps(result.summary, indent=2))
        return 0
    print(format_table(result.summary))
    for path in result.files:
        print(f"wrote {path}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Benchmarks of DESIGN section 10."""
    from usan_gym.bench import bench_context, bench_env, bench_evaluate, bench_planner, bench_train

    if args.part == "planner":
        result = bench_planner()
    elif args.part == "context":
        result = bench_context()
    elif args.part == "train":
        result = bench_train(seconds=args.seconds)
    elif args.part == "evaluate":
        result = bench_evaluate()
    else:
        result = bench_env(_env_ids(args.envs or "usan/Hallway-v0"), seconds=args.seconds)
    if args.json or args.part != "env":
        print(json.dumps(result, indent=2))
        return 0
    print(f"{'env':24s} {'full [steps/s]':>15s} {'no image':>10s} {'bare sensors [1/s]':>19s} {'bare/full':>10s}")
    for env_id, r in result["per_env"].items():
        print(f"{env_id:24s} {r['steps_per_s_full']:15.0f} {r['steps_per_s_no_image']:10.0f} "
              f"{r['bare_sensor_per_s']:19.0f} {r['full_over_bare']:10.2f}")
    print(f"(pinned to core {result['pinned_core']}; {result['seconds_per_measure']} s per measure)")
    return 0


#: Modules adding further subcommands (see ``usan_gym.commands``).
COMMAND_MODULES: tuple[str, ...] = (
    "usan_gym.commands.formation",
    "usan_gym.commands.train",
    "usan_gym.commands.context",
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="usan-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)

    run = sub.add_parser("run", help="run episodes of an agent, write metrics.json and an animation")
    run.add_argument("--env", default="usan/MultiContext-v0", help="env id(s), comma separated, or 'all'")
    run.add_argument("--agent", default="random", help="agent name (random)")
    run.add_argument("--episodes", type=int, default=1)
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--out", default="runs/latest", help="output folder")
    run.add_argument("--video-format", choices=["gif", "mp4"], default="gif")
    run.add_argument("--no-video", action="store_true", help="metrics only")
    run.set_defaults(func=cmd_run)

    ev = sub.add_parser("evaluate", help="USAN vs baselines on every context: tables, CSV, JSON, plots")
    ev.add_argument("--agents", default=None, help="comma separated (default: usan, its ablations and dwa)")
    ev.add_argument("--envs", default="all", help="env ids, comma separated, or 'all' (the seven context envs)")
    ev.add_argument("--episodes", type=int, default=2, help="episodes per env and agent")
    ev.add_argument("--seed", type=int, default=1000, help="first episode seed (seeds seed..seed+episodes-1)")
    ev.add_argument("--out", default="runs/evaluate", help="output folder ('' for none)")
    ev.add_argument("--workers", type=int, default=2, help="worker processes of the local backend")
    ev.add_argument("--backend", choices=["local", "ray"], default="local")
    ev.add_argument("--json", action="store_true", help="print summary.json instead of the table")
    ev.set_defaults(func=cmd_evaluate)

    bench = sub.add_parser("bench", help="speed benchmarks")
    bench.add_argument("part", choices=["env", "planner", "context", "train", "evaluate"], help="what to measure")
    bench.add_argument("--envs", default=None, help="env ids, comma separated, or 'all' (default Hallway)")
    bench.add_argument("--seconds", type=float, default=3.0, help="seconds per measurement")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``usan-gym`` console script."""
    args = build_parser().parse_args(argv)
    if getattr(args, "episodes", 1) < 1:
        print("usan-gym: --episodes must be at least 1", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as err:
        print(f"usan-gym: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
