"""``gait-env envelope``: the command envelope of every gait, as tables, a JSON and heat maps.

Runs every grid point of ``configs/envelope.yaml`` from several perturbed starts in a process
pool (see :mod:`gait_env.studies.envelope`), prints one table per gait and the total falls, and writes
``envelope.json`` and ``envelope_<gait>.png`` to the output directory. It reports falls; it does
not fail on them (exit 0). Every input is checked before the directory is created.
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
from gait_env.errors import ConfigError, UsageError
from gait_env.io import format_value as fmt

if TYPE_CHECKING:
    from gait_env.studies.envelope import EnvelopeConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("runs/envelope"),
        metavar="DIR",
        help="output directory (default runs/envelope)",
    )
    parser.add_argument(
        "--config", type=Path, metavar="FILE", help="envelope YAML (default configs/envelope.yaml)"
    )
    parser.add_argument("--gaits", metavar="LIST", help="comma-separated gaits to run (default: every gait)")
    parser.add_argument("--seeds", type=int, metavar="N", help="perturbed starts per point, seeds 1..N")
    parser.add_argument("--duration", type=finite_float, metavar="S", help="simulated time per run, s")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a smoke test: each axis's ends and value nearest 0, the config's quick seeds and duration",
    )
    add_sweep_arguments(parser)


def gait_table(gait: str, entry: dict[str, Any]) -> str:
    """A Markdown table of one gait's grid points (means over each point's runs)."""
    lines = [
        f"| {gait}: v_x (m/s) | v_y (m/s) | yaw rate (rad/s) | falls | mean abs. v_x error (m/s) "
        "| lateral drift (m/s) | mean abs. roll (deg) | RMS roll (deg) | RMS pitch (deg) | peak pitch (deg) "
        "| mean abs. yaw-rate error (rad/s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in entry["points"]:
        a = p["aggregate"]
        falls = f"**{a['falls']}** of {a['runs']}" if a["falls"] else f"0 of {a['runs']}"
        lines.append(
            f"| {p['vx_m_s']:g} | {p['vy_m_s']:g} | {p['yaw_rate_rad_s']:g} | {falls} "
            f"| {fmt(a['mean_abs_vx_error_m_s'], '.3f')} | {fmt(a['mean_lateral_drift_m_s'], '+.3f')} "
            f"| {fmt(a['mean_abs_roll_deg'], '.1f')} | {fmt(a['rms_roll_deg'], '.1f')} "
            f"| {fmt(a['rms_pitch_deg'], '.1f')} | {fmt(a['peak_abs_pitch_deg'], '.1f')} "
            f"| {fmt(a['mean_abs_yaw_rate_error_rad_s'], '.3f')} |"
        )
    return "\n".join(lines)


def _resolve(args: argparse.Namespace) -> EnvelopeConfig:
    """The envelope to run, from the config and the options; any bad input raises here."""
    from gait_env.studies.envelope import load_envelope_config

    check_sweep_arguments(args)
    if args.seeds is not None and args.seeds < 1:
        raise UsageError(f"--seeds must be at least 1, got {args.seeds}")
    config = load_envelope_config(args.config)
    if args.gaits is not None:
        names = [g.strip() for g in args.gaits.split(",") if g.strip()]
        if not names:
            raise UsageError(f"--gaits needs at least one gait name, got {args.gaits!r}")
        try:
            config = config.select(names)
        except ConfigError as exc:
            raise UsageError(f"--gaits: {exc}") from None
    if args.quick:
        config = config.quick_version()
    return apply_options(
        config,
        [("--seeds", "seeds", args.seeds), ("--duration", "duration_s", args.duration)],
    )


def run(args: argparse.Namespace) -> int:
    """Validate, run the envelope, write the JSON and the heat maps, print the tables."""
    from gait_env.io import write_json
    from gait_env.plots.envelope_plot import plot_gait_envelope
    from gait_env.studies.envelope import jobs, run_envelope

    config = _resolve(args)
    source = str(args.config) if args.config is not None else "configs/envelope.yaml"
    n_runs = len(jobs(config))
    announce = (
        f"envelope: {', '.join(config.gaits)}; {n_runs} runs of {config.duration_s:g} s "
        f"({config.seeds} starts per point) in {args.workers} processes ..."
    )
    data = run_sweep(
        args,
        "envelope",
        announce,
        n_runs,
        lambda on_done: run_envelope(config, args.workers, on_done, source=source),
    )
    write_json(data, args.out / "envelope.json")
    pngs = [plot_gait_envelope(data, gait, args.out / f"envelope_{gait}.png") for gait in data["gaits"]]
    for gait, entry in data["gaits"].items():
        print(f"\n## {gait}: {entry['falls']} falls in {entry['runs']} runs\n")
        print(gait_table(gait, entry))
    total = data["total"]
    wall_s = data["timing"]["wall_time_s"]
    maps = f"{len(pngs)} heat map" + ("s" if len(pngs) != 1 else "")
    print(f"\nwrote {args.out / 'envelope.json'} and {maps} ({wall_s:.0f} s)")
    print(
        f"total falls: {total['falls']} of {total['runs']} runs "
        f"({total['points_with_falls']} of {total['points']} grid points with a fall)"
    )
    return 0
