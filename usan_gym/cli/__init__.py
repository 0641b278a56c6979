"""The ``usan-gym`` command line: evaluate agents, run episodes, train, make datasets, benchmark.

Each command group is one module of this package with ``register(subparsers)``; the modules parse
and print only, the work is done by the library (:mod:`usan_gym.experiments`, :mod:`usan_gym.datasets`,
:mod:`usan_gym.training`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from usan_gym.cli import bench, context, evaluate, formation, plot, report, run, train

#: The command-group modules, in the order their commands are listed.
COMMAND_MODULES = (formation, train, context, run, evaluate, report, plot, bench)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="usan-gym", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``usan-gym`` console script."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(arguments)
    args.argv = arguments  # the command line as typed, recorded beside trained models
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
