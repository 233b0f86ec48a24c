"""``gait-env gaitmap``: the gait each selector runs against commanded speed, from a GaitChoice evaluation.

    gait-env gaitmap --evaluation eval/evaluation.json --out maps
    gait-env gaitmap --evaluation baselines/evaluation.json,ppo/evaluation.json --out maps

reads an ``evaluation.json`` of ``gait-env evaluate --env GaitChoice-v1`` (or the Blind id), or
several, comma-separated, of the same env id and settings on the same seeds, and
writes ``maps/gait_map.json`` (:func:`baselines.analysis.gait_map.gait_map`: per policy and speed
bin the share of its decisions in each gait), ``maps/gait_map.md`` (the gait run most per bin)
and ``maps/gait_map.png`` (one panel per policy, with the speed schedule's switch speeds and the
least-CoT crossovers marked, and each policy's switching speeds read off its map); it prints
the markdown. An evaluation written before evaluate
recorded the commanded speed per decision has it rebuilt from the seeds' command profiles (the
env is made, no step is taken). Bad input (a missing file, not an evaluation, a GaitTransition
evaluation, evaluations of other seeds, env ids or settings, a bin width that is not a positive
number) ends with one error line and exit status
2, before anything is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gait_env.commands.options import finite_float
from gait_env.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from baselines.analysis.gait_map import DEFAULT_BIN_WIDTH_M_S

    parser.add_argument(
        "--evaluation",
        required=True,
        help="evaluation.json of gait-env evaluate on GaitChoice (several: comma-separated, same seeds)",
    )
    parser.add_argument(
        "--bin-width",
        type=finite_float,
        default=DEFAULT_BIN_WIDTH_M_S,
        metavar="M_S",
        help=f"width of the commanded-speed bins, m/s (default {DEFAULT_BIN_WIDTH_M_S})",
    )
    parser.add_argument("--out", type=Path, required=True, help="output directory")


def merged_evaluation(paths: list[Path]) -> dict:
    """One evaluation dict of the policies of ``paths`` (one file: as it is). Several must be of
    the same env id and env settings on the same seeds (a UsageError naming the first that is not)."""
    from baselines.analysis.comparison import combine_evaluations, read_evaluation

    if not paths:
        raise UsageError("--evaluation names no file")
    named = [(str(p), read_evaluation(p)) for p in paths]
    if len(named) == 1:
        return named[0][1]
    first_name, first = named[0]
    for name, other in named[1:]:
        if other.get("env_id") != first.get("env_id") or other.get("env_config") != first.get("env_config"):
            raise UsageError(
                f"{name} is not of {first_name}'s env id and settings: their gait maps do not compare"
            )
    combined = combine_evaluations(named)
    policies = {label: {"episodes": entry["episodes"]} for label, entry in combined["policies"].items()}
    return {**first, "seeds": combined["seeds"], "policies": policies}


def run(args: argparse.Namespace) -> int:
    from baselines.analysis.gait_map import gait_map, markdown_table

    if args.bin_width <= 0:
        raise UsageError(f"--bin-width must be a positive number of m/s, got {args.bin_width}")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    paths = [Path(p.strip()) for p in args.evaluation.split(",") if p.strip()]
    evaluation = merged_evaluation(paths)
    result = gait_map(evaluation, args.bin_width)
    result["settings"]["source"] = ",".join(map(str, paths))
    # Everything is computed: only now is anything written (each file through a rename).
    from baselines.analysis.gait_map_plot import plot_gait_map
    from gait_env.commands.report_files import write_report

    write_report(args.out, "gait_map", result, markdown_table(result), plot_gait_map, "gait_map.png")
    return 0
