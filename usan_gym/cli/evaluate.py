"""``usan-gym evaluate``: agents x envs x seeded episodes, printed as a table (files written by the library)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tqdm import tqdm

from usan_gym.cli.common import add_set_argument, agent_names, context_env_ids, scenario_overrides
from usan_gym.experiments.evaluate import evaluate, format_table
from usan_gym.experiments.reward_audit import AUDIT_AGENTS, markdown_table, reward_audit, write_audit
from usan_gym.seeds import EVALUATION


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Agents x envs x seeded episodes: tables, episodes.csv, summary.json, plots."""
    agents = agent_names(args.agents)
    out = Path(args.out) if args.out else None
    ids = context_env_ids(args.envs)
    result = evaluate(ids, agents, args.episodes, args.seed, out, workers=args.workers,
                      backend=args.backend, show_progress=not args.json,
                      scenario_overrides=scenario_overrides(args.overrides))
    if args.json:
        print(json.dumps(result.summary, indent=2))
        return 0
    print(format_table(result.summary))
    for path in result.files:
        print(f"wrote {path}")
    return 0


def cmd_reward_audit(args: argparse.Namespace) -> int:
    """Stand still vs drive straight at the goal vs USAN: mean returns under the scenario's reward weights."""
    ids = context_env_ids(args.envs)
    total = len(ids) * len(AUDIT_AGENTS) * args.episodes
    progress = None if args.json else (lambda it: tqdm(it, total=total, desc="episodes", unit="ep"))
    audit = reward_audit(ids, args.episodes, args.seed, workers=args.workers, progress=progress)
    files = write_audit(audit, Path(args.out)) if args.out else []
    if args.json:
        print(json.dumps(audit, indent=2))
        return 0
    print(markdown_table(audit))
    print("the ranking (usan above both, unless the goal_seeker is no worse in any reward term; "
          "stand_still below a goal_seeker that arrives) "
          + ("holds in every env" if audit["order_ok"] else "FAILS in the rows marked NO"))
    for path in files:
        print(f"wrote {path}")
    return 0


#: ``--envs`` help of both subcommands.
ENVS_HELP = "env ids or groups, comma separated: 'all' (the seven context envs), 'claims', 'study' (both)"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``usan-gym evaluate``."""
    ev = subparsers.add_parser("evaluate", help="USAN vs baselines on every context: tables, CSV, JSON, plots")
    ev.add_argument("--agents", default=None, help="comma separated (default: usan, its ablations and every baseline)")
    ev.add_argument("--envs", default="all", help=ENVS_HELP)
    ev.add_argument("--episodes", type=int, default=2, help="episodes per env and agent")
    ev.add_argument("--seed", type=int, default=EVALUATION.start,
                     help="first episode seed (seeds seed..seed+episodes-1; default: the start of "
                          "the pre-registered evaluation seed set, usan_gym.seeds)")
    ev.add_argument("--out", default="runs/evaluate", help="output folder ('' for none)")
    ev.add_argument("--workers", type=int, default=2, help="worker processes of the local backend")
    ev.add_argument("--backend", choices=["local", "ray"], default="local")
    ev.add_argument("--json", action="store_true", help="print summary.json instead of the table")
    add_set_argument(ev)
    ev.set_defaults(func=cmd_evaluate)

    ra = subparsers.add_parser("reward-audit", help="returns of standing still, driving at the goal and USAN per env")
    ra.add_argument("--envs", default="all", help=ENVS_HELP)
    ra.add_argument("--episodes", type=int, default=5, help="episodes per env and agent")
    ra.add_argument("--seed", type=int, default=0, help="first episode seed (development seeds)")
    ra.add_argument("--out", default="runs/reward_audit", help="output folder ('' for none)")
    ra.add_argument("--workers", type=int, default=2, help="worker processes")
    ra.add_argument("--json", action="store_true", help="print the audit as JSON")
    ra.set_defaults(func=cmd_reward_audit)

