"""``usan-gym report``: run (or resume) the study and print where its report went."""

from __future__ import annotations

import argparse
from pathlib import Path

from usan_gym.cli.common import add_set_argument, agent_names, context_env_ids, scenario_overrides
from usan_gym.experiments.report import REFERENCE_AGENT, run_study
from usan_gym.seeds import EVALUATION


def cmd_report(args: argparse.Namespace) -> int:
    """Run the missing episodes of the study, then write report.md, report.json and the plots."""
    agents = agent_names(args.agents)
    ids = context_env_ids(args.envs)
    result = run_study(ids, agents, args.episodes, args.seed, Path(args.out), workers=args.workers,
                       backend=args.backend, show_progress=True, reference=args.reference,
                       scenario_overrides=scenario_overrides(args.overrides))
    print(f"ran {result.ran} episodes ({len(result.records)} in the study)")
    for path in result.files:
        print(f"wrote {path}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``usan-gym report``."""
    rep = subparsers.add_parser("report", help="the study: intervals and paired tests per env and agent (resumable)")
    rep.add_argument("--agents", default=None, help="comma separated (default: as evaluate)")
    rep.add_argument("--envs", default="study",
                     help="env ids or groups, comma separated: 'study' (default: the seven context envs and the "
                          "claim families), 'all' (the context envs), 'claims' (the claim families)")
    rep.add_argument("--episodes", type=int, default=50, help="episodes per env and agent (50 for the study)")
    rep.add_argument("--seed", type=int, default=EVALUATION.start,
                     help="first episode seed (seeds seed..seed+episodes-1; default: the start of "
                          "the pre-registered evaluation seed set, usan_gym.seeds)")
    rep.add_argument("--out", default="runs/report", help="output folder; an episodes.csv there is resumed")
    rep.add_argument("--workers", type=int, default=2, help="worker processes (local) or CPUs (ray)")
    rep.add_argument("--backend", choices=["local", "ray"], default="local")
    rep.add_argument("--reference", default=REFERENCE_AGENT, help="agent the others are compared with, paired")
    add_set_argument(rep)
    rep.set_defaults(func=cmd_report)
