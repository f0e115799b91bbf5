"""The ``grasp-sim`` command line.

Each command group lives in its own module under ``grasp_sim.cli`` and exposes
``register(commands, bench)``: it adds its sub-parsers to ``commands`` (the
top-level sub-commands) and, where it has a benchmark, to ``bench`` (the
sub-commands of ``grasp-sim bench``). Every parser sets ``func=run_fn`` where
``run_fn(args) -> int`` returns the exit code. Command modules import heavy
dependencies (mujoco, sklearn, ...) inside their run functions so that
``grasp-sim --help`` stays fast.

Exit codes: 0 success; 2 a user's mistake (one line on stderr, no traceback);
1 an internal failure.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence

from grasp_sim.exceptions import GraspSimError

EXIT_OK = 0
EXIT_USER = 2

# Command modules, in the order their commands appear in --help.
COMMAND_MODULES = (
    "grasp_sim.cli.vision",  # features, classify, bench classify
    "grasp_sim.cli.world",  # objects, scene
    "grasp_sim.cli.data",  # dataset, train, bench dataset
    "grasp_sim.cli.episode",  # episode, bench episode
    "grasp_sim.cli.experiment",  # experiment, report, bench experiment
    "grasp_sim.cli.plan",  # plan
    "grasp_sim.cli.reproduce",  # reproduce
    "grasp_sim.cli.perception",  # bench perception
    "grasp_sim.cli.robots",  # robots, export
)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USER, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Builds the full parser from every command module present."""
    parser = _Parser(
        prog="grasp-sim",
        description="grasp_sim: vision-based grasping of novel objects, simulated headless "
        "(MuJoCo Barrett WAM + BarrettHand, Bumblebee-2-like stereo head).",
    )
    from grasp_sim import VERSION

    parser.add_argument("--version", action="version", version=f"grasp-sim {VERSION}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True
    bench_parser = commands.add_parser("bench", help="benchmarks (speed targets)")
    bench = bench_parser.add_subparsers(dest="bench", metavar="WHAT", parser_class=_Parser)
    bench.required = True
    for name in COMMAND_MODULES:
        if importlib.util.find_spec(name) is None:
            continue
        importlib.import_module(name).register(commands, bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``grasp-sim``; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GraspSimError as exc:
        print(f"grasp-sim: error: {exc}", file=sys.stderr)
        return EXIT_USER
    except KeyboardInterrupt:
        print("grasp-sim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
