"""``gait-env figures``: the paper's figures from closed-loop MuJoCo runs.

Writes ``figN.png`` and ``figN.json`` for N = 1 .. 11 and ``REPORT.md`` (each claim of
the paper beside what the simulation shows) into ``--out``. ``--quick`` runs short
versions of every scenario (for CI: a minute or two).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from gait_env.config_loader import load
from gait_env.core.controller_config import ControllerConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("--quick", action="store_true", help="short runs (CI)")
    parser.add_argument("--config", type=Path, metavar="FILE", help="ControllerConfig YAML override")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")


def run(args: argparse.Namespace) -> int:
    """Validate, run every scenario, write the figures and the report."""
    controller_config = load(ControllerConfig, args.config)
    from gait_env.studies.figures import make_figures

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    make_figures(out, quick=args.quick, controller_config=controller_config)
    print(f"wrote 11 figures and REPORT.md to {out} in {time.perf_counter() - start:.0f} s")
    return 0
