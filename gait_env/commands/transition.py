"""``gait-env transition``: one gait transition at a chosen candidate phase, in MuJoCo.

Writes ``DIR/transition.json`` (every candidate's phase, total and mean cost and
evaluation time, the chosen one, whether the robot fell, and the realized tracking
cost over the second after the switch), ``contacts.png`` (planned and actual contact
sequence around the switch) and ``forces.png`` (the MPC's normal foot forces). Every
input is checked before the directory is created.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from gait_env.commands.options import finite_float
from gait_env.config_loader import load
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.planning.candidates import CandidateMode, EvalHorizon, load_switch_settings
from gait_env.errors import ConfigError
from gait_env.io import write_json
from gait_env.studies.switch_run import (
    REALIZED_WINDOW_S,
    SwitchSpec,
    min_duration_s,
    parse_phase_choice,
    run_switch,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument(
        "--from", dest="from_gait", required=True, metavar="GAIT", help="gait before the switch"
    )
    parser.add_argument("--to", dest="to_gait", required=True, metavar="GAIT", help="gait after the switch")
    parser.add_argument(
        "--speed-from", type=finite_float, required=True, metavar="V1", help="forward speed before, m/s"
    )
    parser.add_argument(
        "--speed-to",
        type=finite_float,
        required=True,
        metavar="V2",
        help="forward speed from the switch, m/s",
    )
    parser.add_argument("--at", type=finite_float, required=True, metavar="T", help="switch time, s")
    parser.add_argument(
        "--horizon", choices=[h.value for h in EvalHorizon], help="evaluation horizon (default full)"
    )
    parser.add_argument(
        "--phase", default="best", metavar="best|worst|INDEX", help="candidate to switch to (default best)"
    )
    parser.add_argument(
        "--candidates", choices=[m.value for m in CandidateMode], help="candidate phases (default grid)"
    )
    parser.add_argument(
        "--method",
        choices=["qp", "rollout"],
        help="candidate score: QP cost or closed-loop rollout (default qp)",
    )
    parser.add_argument(
        "--duration",
        type=finite_float,
        metavar="S",
        help="simulated time, s (default 2 x --at, and at least 1 s past the switch's MPC step)",
    )
    parser.add_argument("--seed", type=int, default=0, help="0: exact home start; else a perturbed start")
    parser.add_argument(
        "--transitions", type=Path, metavar="FILE", help="transitions YAML (configs/transitions.yaml)"
    )
    parser.add_argument("--config", type=Path, metavar="FILE", help="ControllerConfig YAML override")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNGs")


def build_spec(args: argparse.Namespace, controller_config: ControllerConfig) -> SwitchSpec:
    """The run from the arguments (a ConfigError for any bad value).

    The switch happens at the first MPC step at or after ``--at``; the run must go on for
    the whole second after it (the realized cost's window). The default duration, twice
    ``--at``, is lengthened to that; a ``--duration`` that falls short is an error.
    """
    if args.at < 0:
        raise ConfigError(f"--at {args.at:g}: the switch time must be >= 0 s")
    needed = min_duration_s(args.at, controller_config)
    if args.duration is None:
        duration = max(2.0 * args.at, needed)
    else:
        duration = args.duration
        if duration <= 0:
            raise ConfigError(f"--duration {duration:g}: must be positive")
        if duration < needed - 1e-9:
            raise ConfigError(
                f"--duration {duration:g} s must reach at least {REALIZED_WINDOW_S:g} s past the switch, "
                f"which falls on the MPC step at {needed - REALIZED_WINDOW_S:.3f} s for --at {args.at:g}: "
                f"give at least {needed:.3f} s (the realized cost covers the second after the switch)"
            )
    return SwitchSpec(
        from_gait=args.from_gait,
        to_gait=args.to_gait,
        speed_from=args.speed_from,
        speed_to=args.speed_to,
        switch_time_s=args.at,
        phase_choice=parse_phase_choice(args.phase),
        duration_s=duration,
        seed=args.seed,
    )


def run(args: argparse.Namespace) -> int:
    """Validate, run, write the outputs; 0 on success (a fall is reported, not an error)."""
    settings = load_switch_settings(args.transitions)
    config = settings.transition
    changes = {
        name: value
        for name, value in (
            ("horizon", args.horizon),
            ("candidates", args.candidates),
            ("method", args.method),
        )
        if value is not None
    }
    config = dataclasses.replace(config, **changes)
    controller_config = load(ControllerConfig, args.config)
    spec = build_spec(args, controller_config)
    spec.check_index(config)
    result = run_switch(spec, config, controller_config)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    write_json(summary, out / "transition.json")
    if not args.no_plot:
        from gait_env.plots.plotting import plot_switch_contacts, plot_switch_forces

        plot_switch_contacts(result, out / "contacts.png")
        plot_switch_forces(result, out / "forces.png")
    print(format_summary(summary))
    print(f"wrote {out / 'transition.json'}")
    return 0


def format_summary(summary: dict[str, Any]) -> str:
    """A short plain-text table: the candidates, the choice and the outcome."""
    lines = [
        f"{summary['from']} at {summary['speed_from']:g} m/s -> "
        f"{summary['to']} at {summary['speed_to']:g} m/s, "
        f"switch at {summary['switch_time_s']:.3f} s ({summary['horizon']} horizon, "
        f"{summary['eval_horizon_steps']} steps, {summary['method']})",
        f"{'':3}{'phase':>7}{'total cost':>12}{'mean cost':>11}{'eval ms':>9}",
    ]
    for i, c in enumerate(summary["candidates"]):
        mark = "*" if i == summary["chosen"] else " "
        total = "failed" if c["total_cost"] is None else f"{c['total_cost']:.3f}"
        mean = "-" if c["mean_cost"] is None else f"{c['mean_cost']:.3f}"
        lines.append(f"{mark}{i:2d}{c['phase']:7.3f}{total:>12}{mean:>11}{c['eval_ms']:9.3f}")
    realized = summary["realized_cost"]
    fell = f"yes at {summary['fall_time_s']:.2f} s ({summary['fall_reason']})" if summary["fell"] else "no"
    lines.append(f"evaluation {summary['eval_ms']:.2f} ms in total; fell: {fell}")
    lines.append(
        "realized cost over the second after the switch: " + ("-" if realized is None else f"{realized:.3f}")
    )
    return "\n".join(lines)
