"""``gait-env switches``: every switch the env can ask for, at every candidate phase.

Runs the cases of ``configs/switches.yaml`` (see :mod:`gait_env.studies.switch_table`), one closed loop
per case and candidate phase, in a pool of processes. Writes ``DIR/switches.json`` (every run's
predicted cost, fall and realized cost; per case the argmin phase, the share of falls and the
rank correlation of predicted and realized cost) and ``DIR/switches.png``, and prints the table
with a summary line. ``--switch-steps N`` decides each switch at N successive MPC steps as well
(cases ``FROM-TO@+K``) and prints a table per switch over its steps. Every input is checked
before anything runs or is written.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

from gait_env.errors import ConfigError, UsageError
from gait_env.io import write_json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help=f"processes to run the cases in (default: every core, {os.cpu_count()} here)",
    )
    parser.add_argument(
        "--cases",
        metavar="PATTERNS",
        help="comma-separated switch names or shell patterns, e.g. 'trot-bound*,gallop-trot' (default all; "
        "a switch runs at all its --switch-steps)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="the config's quick section: a couple of cases, fewer phases"
    )
    parser.add_argument(
        "--config", type=Path, metavar="FILE", help="the cases, as configs/switches.yaml (the default)"
    )
    parser.add_argument(
        "--env-config",
        type=Path,
        metavar="FILE",
        help="EnvConfig YAML (configs/env.yaml): schedule, candidate grid and controller (default the env's)",
    )
    parser.add_argument(
        "--switch-steps",
        type=int,
        default=1,
        metavar="N",
        help="decide each switch at N successive MPC steps (10: over one gait period, the from-gait "
        "at each phase of its cycle, as the env's decisions find it; default 1)",
    )
    parser.add_argument("--no-plot", action="store_true", help="skip switches.png")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _patterns(text: str | None) -> list[str]:
    if text is None:
        return []
    patterns = [p.strip() for p in text.split(",")]
    if not all(patterns):
        raise UsageError(f"--cases {text!r}: an empty name (stray comma?)")
    return patterns


def run(args: argparse.Namespace) -> int:
    """Validate, run every case and phase, write the outputs; 0 on success (falls are results)."""
    from gait_env.envs.env_config import load_env_config
    from gait_env.plots.switch_plot import plot_table
    from gait_env.studies.switch_cases import SWITCHES_FILE, load_switch_config
    from gait_env.studies.switch_table import plan_table, run_table

    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 1:
        raise UsageError(f"--workers must be >= 1, got {workers}")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out}: exists and is not a directory")
    config = load_switch_config(args.config)
    source = str(args.config if args.config is not None else SWITCHES_FILE)
    env = load_env_config(args.env_config)
    plan = plan_table(
        config,
        env.transition,
        env.controller,
        env.schedule,
        quick=args.quick,
        patterns=_patterns(args.cases),
        source=source,
        switch_steps=args.switch_steps,
    )
    if not plan.tasks:
        raise ConfigError("no case to run")
    steps = f" and at each of the {args.switch_steps - 1} MPC steps after" if args.switch_steps > 1 else ""
    print(
        f"{len(plan.cases)} cases x {len(plan.phase_indices)} phases = {len(plan.tasks)} closed-loop runs "
        f"(switch at {config.switch_time_s:g} s{steps}, {workers} workers) ...",
        flush=True,
    )
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=len(plan.tasks), unit="run", desc="switches")
    try:
        table = run_table(plan, workers, progress=None if bar is None else lambda _record: bar.update())
    finally:
        if bar is not None:
            bar.close()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    write_json(table, out / "switches.json")
    written = [out / "switches.json"]
    if not args.no_plot:
        written.append(plot_table(table, out / "switches.png"))
    print(format_table(table))
    if args.switch_steps > 1:
        print(format_by_switch(table))
    print(format_summary(table))
    print(f"wrote {' and '.join(str(p) for p in written)}")
    return 0


def _num(value: Any, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


def format_table(table: dict[str, Any]) -> str:
    """The cases as a Markdown table: argmin phase and fall, falls, rank correlation, realized range."""
    lines = [
        "| case | speed (m/s) | argmin phase | argmin fell | falls | rank corr. (n) | realized cost range |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in table["cases"]:
        if c["argmin_fell"] is None:
            fell = "not run" if c["argmin_index"] is not None else "-"
        else:
            fell = "**yes**" if c["argmin_fell"] else "no"
        phase = "-" if c["argmin_phase"] is None else f"{c['argmin_phase']:.1f}"
        span = "-" if c["realized_min"] is None else f"{c['realized_min']:.1f} to {c['realized_max']:.1f}"
        note = " (fell before the switch)" if c["fell_before_switch"] else ""
        falls = "-" if c["fell_before_switch"] else f"{c['falls']}/{c['phases_switched']}"
        lines.append(
            f"| {c['name']}{note} | {c['speed_from']:g} to {c['speed_to']:g} | {phase} | {fell} "
            f"| {falls} | {_num(c['spearman'], '+.2f')} ({c['spearman_points']}) "
            f"| {span} |"
        )
    return "\n".join(lines)


def format_by_switch(table: dict[str, Any]) -> str:
    """Per switch over its switch steps, as a Markdown table: argmin falls, phases fallen, the
    median rank correlation."""
    lines = [
        "| switch | steps | argmin fell (steps) | phases fell | median rank corr. |",
        "|---|---|---|---|---|",
    ]
    for row in table["summary"]["by_switch"]:
        at = f" ({', '.join(f'+{k}' for k in row['argmin_fall_steps'])})" if row["argmin_fall_steps"] else ""
        lines.append(
            f"| {row['switch']} | {row['steps']} | {row['argmin_falls']}/{row['argmin_runs']}{at} "
            f"| {row['phases_fell']}/{row['phases_switched']} | {_num(row['spearman_median'], '+.2f')} |"
        )
    return "\n".join(lines)


def format_summary(table: dict[str, Any]) -> str:
    """The summary: argmin falls across the cases, the share of falling phases, the correlations."""
    s = table["summary"]
    which = f" ({', '.join(s['argmin_fall_cases'])})" if s["argmin_fall_cases"] else ""
    lines = [
        f"argmin fell in {s['argmin_falls']} of {s['argmin_run']} cases{which}; "
        f"{s['phases_fell']} of {s['phases_switched']} phases fell after the switch "
        f"({_num(100 * s['fall_share'], '.0f')}%), in {s['cases_with_a_fall']} of {s['cases']} cases; "
        f"rank correlation mean {_num(s['spearman_mean'], '+.2f')}, median "
        f"{_num(s['spearman_median'], '+.2f')}, positive in {s['spearman_positive']} of "
        f"{s['spearman_cases']} cases"
    ]
    if s["fell_before_switch"]:
        lines.append(
            f"fell before the switch (the steady gait, not the switch): {', '.join(s['fell_before_switch'])}"
        )
    timing = table["timing"]
    lines.append(f"{timing['runs']} runs in {timing['wall_s']:.0f} s with {timing['workers']} workers")
    return "\n".join(lines)
