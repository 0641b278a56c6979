"""``usan-gym evaluate``: agents x envs x seeded episodes, printed as a table (files written by the library)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from usan_gym.cli.common import agent_names, context_env_ids
from usan_gym.experiments.evaluate import evaluate, format_table


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Agents x envs x seeded episodes: tables, episodes.csv, summary.json, plots."""
    agents = agent_names(args.agents)
    out = Path(args.out) if args.out else None
    ids = context_env_ids(args.envs)
    result = evaluate(ids, agents, args.episodes, args.seed, out, workers=args.workers,
                      backend=args.backend, show_progress=not args.json)
    if args.json:
        print(json.dumps(result.summary, indent=2))
        return 0
    print(format_table(result.summary))
    for path in result.files:
        print(f"wrote {path}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``usan-gym evaluate``."""
    ev = subparsers.add_parser("evaluate", help="USAN vs baselines on every context: tables, CSV, JSON, plots")
    ev.add_argument("--agents", default=None, help="comma separated (default: usan, its ablations and dwa)")
    ev.add_argument("--envs", default="all", help="env ids, comma separated, or 'all' (the seven context envs)")
    ev.add_argument("--episodes", type=int, default=2, help="episodes per env and agent")
    ev.add_argument("--seed", type=int, default=1000, help="first episode seed (seeds seed..seed+episodes-1)")
    ev.add_argument("--out", default="runs/evaluate", help="output folder ('' for none)")
    ev.add_argument("--workers", type=int, default=2, help="worker processes of the local backend")
    ev.add_argument("--backend", choices=["local", "ray"], default="local")
    ev.add_argument("--json", action="store_true", help="print summary.json instead of the table")
    ev.set_defaults(func=cmd_evaluate)

