"""``gait-env run``: one gait at a commanded velocity in MuJoCo.

Writes ``summary.json``, ``config.yaml`` (the resolved controller config) and
``tracking.png`` to the output directory, and prints the summary. Every input is
checked before the directory is created.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from gait_env.commands.options import finite_float
from gait_env.config_loader import load, write_resolved
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.planning.reference import Command
from gait_env.errors import ConfigError
from gait_env.io import format_value as fmt
from gait_env.io import write_json
from gait_env.studies.gait_run import RunSpec, run_gait

PROGRESS_MIN_DURATION_S = 5.0  # shorter runs get no progress bar, s


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("--gait", required=True, help="gait name from configs/gaits.yaml (e.g. trot)")
    parser.add_argument(
        "--speed", type=finite_float, required=True, metavar="VX", help="forward speed, m/s (body frame)"
    )
    parser.add_argument(
        "--lateral", type=finite_float, default=0.0, metavar="VY", help="lateral speed, m/s (left +)"
    )
    parser.add_argument(
        "--yaw-rate", type=finite_float, default=0.0, metavar="WZ", help="yaw rate, rad/s (CCW +)"
    )
    parser.add_argument(
        "--duration", type=finite_float, default=10.0, metavar="S", help="simulated time, s (default 10)"
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="0: exact home start; else a perturbed start (default 0)"
    )
    parser.add_argument("--config", type=Path, metavar="FILE", help="ControllerConfig YAML override")
    parser.add_argument("--solver", help="QP solver of the MPC (overrides mpc.solver)")
    parser.add_argument(
        "--out", type=Path, metavar="DIR", help="output directory (default runs/run_<gait>_<speed>)"
    )
    parser.add_argument("--no-plot", action="store_true", help="skip tracking.png")


def resolve_config(config_path: Path | None, solver: str | None) -> ControllerConfig:
    """The controller config: defaults, the YAML override, then ``--solver``."""
    config = load(ControllerConfig, config_path)
    if solver is not None:
        try:
            config = dataclasses.replace(config, mpc=dataclasses.replace(config.mpc, solver=solver))
        except ConfigError as exc:
            raise ConfigError(f"--solver: {exc}") from None
    return config


def format_summary(summary: dict[str, Any]) -> str:
    """A compact, aligned plain-text table of a run's summary."""
    mpc = summary["mpc_solve_ms"]
    rows = [
        ("gait", summary["gait"]),
        (
            "command",
            f"vx {summary['speed_cmd']:g} m/s, vy {summary['lateral_cmd']:g} m/s, "
            f"yaw rate {summary['yaw_rate_cmd']:g} rad/s",
        ),
        (
            "simulated",
            f"{fmt(summary['duration_s'], '.2f')} s of {summary['duration_cmd_s']:g} s, "
            f"seed {summary['seed']}",
        ),
        ("fell", fmt(summary["fell"]) + (f" ({summary['fall_reason']})" if summary["fell"] else "")),
        (
            "mean speed",
            f"{fmt(summary['mean_speed'])} m/s (|error| {fmt(summary['mean_speed_error'])} m/s)",
        ),
        ("lateral |error|", f"{fmt(summary['mean_lateral_error'])} m/s"),
        ("yaw rate |error|", f"{fmt(summary['mean_yaw_rate_error'])} rad/s"),
        (
            "mean height",
            f"{fmt(summary['mean_height_m'])} m (nominal {fmt(summary['nominal_height_m'])} m)",
        ),
        ("max tilt", f"{fmt(summary['max_tilt_deg'], '.1f')} deg"),
        (
            "cost of transport",
            f"{fmt(summary['cost_of_transport'], '.2f')} ({fmt(summary['mean_positive_power_w'], '.1f')} W)",
        ),
        (
            f"MPC ({summary['solver']})",
            f"{fmt(mpc['median'], '.2f')} ms median, {fmt(mpc['p95'], '.2f')} ms p95 "
            f"(build {fmt(summary['mpc_build_ms'], '.2f')}, QP {fmt(summary['mpc_qp_ms'], '.2f')}); "
            f"{summary['mpc_failures']} failed of {summary['mpc_solves']}",
        ),
        (
            "real-time factor",
            f"{fmt(summary['real_time_factor'], '.1f')} x ({fmt(summary['wall_time_s'], '.1f')} s wall)",
        ),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


@contextlib.contextmanager
def _sim_time_bar(duration_s: float) -> Iterator[Callable[[float], None] | None]:
    """A tqdm bar over simulated time, as a progress callback; None for runs too short to need it."""
    if duration_s <= PROGRESS_MIN_DURATION_S:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(
        total=duration_s,
        unit="sim s",
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
    )
    try:
        yield lambda sim_time_s: bar.update(sim_time_s - bar.n)
    finally:
        bar.close()


def run(args: argparse.Namespace) -> int:
    """Validate, simulate, write the outputs, print the summary."""
    config = resolve_config(args.config, args.solver)
    spec = RunSpec(args.gait, Command(args.speed, args.lateral, args.yaw_rate), args.duration, args.seed)
    out = args.out if args.out is not None else Path("runs") / f"run_{spec.gait}_{args.speed:g}"
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} exists and is not a directory")

    with _sim_time_bar(spec.duration_s) as progress:
        result = run_gait(spec, config, progress=progress)
    summary = result.summary()
    out.mkdir(parents=True, exist_ok=True)
    write_resolved(config, out / "config.yaml")
    write_json(summary, out / "summary.json")
    if not args.no_plot:
        from gait_env.plots.plotting import plot_tracking

        plot_tracking(result, out / "tracking.png")
    print(format_summary(summary))
    if result.fell:
        print(f"The robot FELL at t = {result.sim_time_s:.2f} s ({result.fall_reason}).")
    print(f"wrote {out}/")
    return 0
