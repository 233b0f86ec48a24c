"""``gait-env bench``: time the MPC, the QP solvers and the closed loop; print a table, write JSON.

The figures are merged into ``--out`` (default ``bench.json``): keys from other
sections or other commands already in the file are kept.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gait_env.bench import SECTIONS, check_sections, run_benchmark
from gait_env.cli import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument(
        "--out", type=Path, default=Path("bench.json"), metavar="FILE", help="JSON file (default bench.json)"
    )
    parser.add_argument(
        "--quick", action="store_true", help="small budget: 1 s of recorded trot, one 3 s closed-loop run"
    )
    parser.add_argument(
        "--sections",
        metavar="A,B",
        help=f"comma-separated sections to run (default all: {', '.join(SECTIONS)})",
    )


def run(args: argparse.Namespace) -> int:
    """Run the benchmark."""
    sections = None
    if args.sections is not None:
        sections = [s.strip() for s in args.sections.split(",") if s.strip()]
        if not sections:
            raise UsageError("--sections: give at least one section name")
        check_sections(sections)
    if args.out.exists() and args.out.is_dir():
        raise UsageError(f"--out: {args.out} is a directory; give a file name")
    run_benchmark(args.out, quick=args.quick, sections=sections)
    return 0
