"""``gait-env survey``: the acceptance cases of the gaits and transitions, as Markdown tables.

The tables hold what the robot does; timings are the benchmark's (``gait-env bench``), measured
on a quiet machine, and are in the JSON only.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gait_env.errors import UsageError
from gait_env.io import format_value as fmt
from gait_env.io import write_json, write_text_atomic


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("runs/survey"), help="output directory")
    parser.add_argument("--jobs", type=int, default=2, help="processes to run the cases in (default 2)")
    parser.add_argument("--only", choices=("gaits", "transitions"), help="run one of the two case lists")


def gait_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| gait | command | fell | mean abs. v_x error (m/s) | mean abs. v_y error (m/s) | mean height (m) "
        "| max tilt (deg) | cost of transport |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        command = f"{r['speed_cmd']:g} m/s" + (f", {r['yaw_rate_cmd']:g} rad/s" if r["yaw_rate_cmd"] else "")
        fell = f"**fell** at {r['duration_s']:.1f} s" if r["fell"] else "no"
        lines.append(
            f"| {r['gait']} | {command} | {fell} "
            f"| {fmt(r['mean_speed_error'], '.3f')} | {fmt(r['mean_lateral_error'], '.3f')} "
            f"| {fmt(r['mean_height_m'], '.3f')} | {fmt(r['max_tilt_deg'], '.1f')} "
            f"| {fmt(r['cost_of_transport'], '.2f')} |"
        )
    return "\n".join(lines)


def transition_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| transition | speed (m/s) | chosen phase | fell | realized cost, 1 s after |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        fell = f"**fell** at {r['fall_time_s']:.1f} s" if r["fell"] else "no"
        lines.append(
            f"| {r['from']} to {r['to']} | {r['speed_from']:g} to {r['speed_to']:g} "
            f"| {r['chosen_phase']:.1f} | {fell} | {fmt(r['realized_cost'], '.1f')} |"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from gait_env.studies.survey import run_survey

    if args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    print("running the survey cases (20 s each) ...", flush=True)
    rows = run_survey(args.jobs, gaits=args.only != "transitions", transitions=args.only != "gaits")
    gaits = [r for r in rows if r["kind"] == "gait"]
    transitions = [r for r in rows if r["kind"] == "transition"]
    parts = []
    if gaits:
        parts += ["## Gaits, 20 s from the home keyframe", "", gait_table(gaits), ""]
    if transitions:
        parts += [
            "## Transitions at the least-cost phase, switch at 10 s of 20 s",
            "",
            transition_table(transitions),
            "",
        ]
    text = "\n".join(parts)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(rows, args.out / "survey.json")
    write_text_atomic(args.out / "survey.md", text)
    print(f"wrote {args.out / 'survey.json'} and {args.out / 'survey.md'}")
    falls = sum(bool(r["fell"]) for r in rows)
    print(f"{len(rows) - falls} of {len(rows)} cases held without a fall")
    return 0
