"""``gait-env cot``: cost of transport against speed for every gait, as tables, a JSON and a figure.

Runs every gait of ``configs/cot.yaml`` at every commanded speed from several perturbed starts in
a process pool (see :mod:`gait_env.studies.cost_of_transport`), prints the table of each measure
(mechanical and electrical estimate) with the least-CoT gait per speed and the crossovers, and
writes ``cot.json`` and ``cot.png`` to the output directory (each atomically). It reports falls; it
does not fail on them (exit 0). Every input is checked before the directory is created.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gait_env.commands.options import finite_float
from gait_env.commands.sweep_progress import (
    add_sweep_arguments,
    apply_options,
    check_sweep_arguments,
    run_sweep,
)
from gait_env.errors import UsageError
from gait_env.io import format_value as fmt

if TYPE_CHECKING:
    from gait_env.studies.cost_of_transport import CotConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("runs/cot"),
        metavar="DIR",
        help="output directory (default runs/cot)",
    )
    parser.add_argument("--config", type=Path, metavar="FILE", help="sweep YAML (default configs/cot.yaml)")
    parser.add_argument("--gaits", metavar="LIST", help="comma-separated gaits (default: the config's)")
    parser.add_argument(
        "--speeds", metavar="LIST", help="comma-separated forward speeds, m/s (default: the config's)"
    )
    parser.add_argument("--starts", type=int, metavar="N", help="perturbed starts per point, seeds 1..N")
    parser.add_argument("--duration", type=finite_float, metavar="S", help="simulated time per run, s")
    parser.add_argument(
        "--yaw-rate", type=finite_float, metavar="RAD_S", help="commanded yaw rate, rad/s (default 0)"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a smoke test: the config's quick gaits, speeds, starts and duration",
    )
    add_sweep_arguments(parser)


def _speeds(text: str) -> tuple[float, ...]:
    values = []
    for item in (t.strip() for t in text.split(",")):
        if item:
            try:
                values.append(finite_float(item))
            except argparse.ArgumentTypeError as exc:
                raise UsageError(f"--speeds: {exc}") from None
    if not values:
        raise UsageError(f"--speeds needs at least one speed, got {text!r}")
    return tuple(values)


def _resolve(args: argparse.Namespace) -> CotConfig:
    """The sweep to run, from the config and the options; any bad input raises here."""
    from gait_env.studies.cost_of_transport import load_cot_config

    check_sweep_arguments(args)
    config = load_cot_config(args.config)
    if args.quick:
        config = config.quick_version()
    changes: list[tuple[str, str, Any]] = [
        ("--starts", "starts", args.starts),
        ("--duration", "duration_s", args.duration),
        ("--yaw-rate", "yaw_rate_rad_s", args.yaw_rate),
    ]
    if args.gaits is not None:
        names = tuple(g.strip() for g in args.gaits.split(",") if g.strip())
        if not names:
            raise UsageError(f"--gaits needs at least one gait name, got {args.gaits!r}")
        changes.append(("--gaits", "gaits", names))
    if args.speeds is not None:
        changes.append(("--speeds", "speeds_m_s", _speeds(args.speeds)))
    return apply_options(config, changes)


def cot_table(data: dict[str, Any], measure: str) -> str:
    """A Markdown table of one measure: a row per speed, a column per gait (mean, +- sample std
    over the starts that held; ``fell`` where all fell, ``k/n fell`` before the mean where some
    did, ``*`` where the point does not count), and the least-CoT gait."""
    gaits = list(data["gaits"])
    hip = data["settings"]["hip_height_m"]
    lines = [
        f"| {measure}: speed (m/s) | Froude | " + " | ".join(gaits) + " | least |",
        "|---|---|" + "---|" * len(gaits) + "---|",
    ]
    for i, row in enumerate(data["least"]):
        cells = []
        for gait in gaits:
            a = data["gaits"][gait]["points"][i]["aggregate"]
            s = a[measure]
            if a["status"] == "fallen":
                cells.append("fell")
                continue
            text = fmt(s["mean"], ".3f")
            if s["std"] is not None:
                text += f" \u00b1 {s['std']:.3f}"
            if a["status"] == "some fell":
                text = f"{a['falls']}/{a['starts']} fell, {text}"
            if not a["counts"]:
                text += " *"
            cells.append(text)
        least = row[measure]["gait"] or "-"
        lines.append(
            f"| {row['speed_cmd_m_s']:g} | {row['speed_cmd_m_s'] ** 2 / (9.81 * hip):.2f} | "
            + " | ".join(cells)
            + f" | {least} |"
        )
    return "\n".join(lines)


def crossover_lines(data: dict[str, Any], measure: str) -> str:
    """One line per crossover of ``measure``."""
    found = data["crossovers"][measure]
    if not found:
        return f"{measure}: no crossover (one gait is least wherever a gait counts)"
    return "\n".join(
        f"{measure}: {c['from']} -> {c['to']} at {c['speed_m_s']:.2f} m/s (Froude {c['froude']:.2f}; "
        f"between {c['bracket_m_s'][0]:g} and {c['bracket_m_s'][1]:g} m/s, {c['method']})"
        for c in found
    )


def run(args: argparse.Namespace) -> int:
    """Validate, run the sweep, write the JSON and the figure, print the tables."""
    from gait_env.io import write_json
    from gait_env.plots.cot_plot import plot_cot
    from gait_env.studies.cost_of_transport import jobs, run_cot

    config = _resolve(args)
    source = str(args.config) if args.config is not None else "configs/cot.yaml"
    n_runs = len(jobs(config))
    announce = (
        f"cot: {', '.join(config.gaits)} at {len(config.speeds_m_s)} speeds; {n_runs} runs of "
        f"{config.duration_s:g} s ({config.starts} starts per point) in {args.workers} processes ..."
    )
    data = run_sweep(
        args,
        "cot",
        announce,
        n_runs,
        lambda on_done: run_cot(config, args.workers, on_done, source=source),
    )
    write_json(data, args.out / "cot.json")
    plot_cot(data, args.out / "cot.png")
    for measure in ("mechanical", "electrical"):
        print(f"\n## cost of transport, {measure}\n")
        print(cot_table(data, measure))
    print("\n* does not count for the least CoT (some starts fell, or the gait did not hold the command)\n")
    for measure in ("mechanical", "electrical"):
        print(crossover_lines(data, measure))
    total, wall_s = data["total"], data["timing"]["wall_time_s"]
    print(f"\nwrote {args.out / 'cot.json'} and {args.out / 'cot.png'} ({wall_s:.0f} s)")
    print(f"total falls: {total['falls']} of {total['runs']} runs")
    return 0
