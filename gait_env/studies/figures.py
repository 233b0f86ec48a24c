"""The paper's figures from closed-loop MuJoCo runs, and a report of its claims.

:func:`make_figures` runs every scenario, writes ``figN.png`` and ``figN.json`` (the
numbers behind the plot) for N = 1 .. 11 into a directory, and ``REPORT.md``, which sets
each claim of the paper beside what the simulation shows. A run that falls is kept and
said so (``fell`` in the JSON, stated in the report); nothing is hidden.

Figures (legs labelled FR, FL, HR, HL; time in s):
    1, 2   trot and bound contact schedules (planned and measured)
    3      single-gait tracking, trot and bound
    4      contact sequences of the lowest- and highest-cost trot to gallop transitions
    5, 6   the switch moment on the trot schedule; the candidate phases on the bound schedule
    7      position tracking error against gait period
    8      trot to bound contact sequence (the chosen candidate)
    9      foot forces of that transition
    10, 11 MPC time per control step through a transition, full and half horizon
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import Gait, get_gait
from gait_env.core.legs import LEG_NAMES
from gait_env.core.planning.candidates import EvalHorizon, SwitchConfig, candidate_phases
from gait_env.io import write_json
from gait_env.plots.plotting import (
    AROUND_SWITCH_S,
    fell_note,
    plot_contacts,
    plot_switch_contacts,
    plot_switch_forces,
    save_figure,
    time_window,
)
from gait_env.studies.figure_scenarios import (
    QUICK,
    FiguresConfig,
    ScenarioRuns,
    around_switch,
    last_window,
    run_period,
    switch_record,
    tracking_stats,
)
from gait_env.studies.figures_report import FIGURE_IDS, build_report


def _plt():
    import matplotlib.pyplot as plt

    return plt


# --- the figures -----------------------------------------------------------------------------------


def _fig_schedule(runs: ScenarioRuns, gait: str, out: Path, number: int) -> dict[str, Any]:
    plt = _plt()
    result = runs.single(gait)
    w = last_window(result)
    log = result.log
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 5.0), sharex=True, layout="constrained")
    if w.any():
        plot_contacts(log.time_s[w], log.contacts_planned[w], ax=axes[0], title="planned (scheduler)")
        plot_contacts(log.time_s[w], log.contacts_actual[w], ax=axes[1], title="measured (MuJoCo)")
    note = f" - FELL at {result.sim_time_s:.2f} s ({result.fall_reason})" if result.fell else ""
    fig.suptitle(f"Fig. {number}: {gait} contact schedule at {result.spec.command.vx:g} m/s{note}")
    save_figure(fig, out / f"fig{number}.png")
    agree = float(np.mean(log.contacts_planned[w] == log.contacts_actual[w])) if w.any() else math.nan
    return {
        "gait": gait,
        "speed_m_s": result.spec.command.vx,
        "fell": result.fell,
        "fall_reason": result.fall_reason,
        "simulated_s": result.sim_time_s,
        "time_s": log.time_s[w],
        "contacts_planned": log.contacts_planned[w].astype(int),
        "contacts_actual": log.contacts_actual[w].astype(int),
        "planned_equals_measured_fraction": agree,
        "legs": LEG_NAMES,
    }


def _fig3(runs: ScenarioRuns, out: Path) -> dict[str, Any]:
    plt = _plt()
    fig, axes = plt.subplots(4, 2, figsize=(13.0, 10.0), sharex="col", layout="constrained")
    data: dict[str, Any] = {}
    colors = ("tab:red", "tab:green", "tab:blue")
    for col, gait in enumerate(("trot", "bound")):
        result = runs.single(gait)
        log = result.log
        t = log.time_s
        rows = [
            (np.degrees(log.rpy), np.degrees(log.rpy_ref), ("roll", "pitch", "yaw"), "angle (deg)"),
            (log.pos - log.pos_ref, None, ("x err", "y err", "z err"), "position error (m)"),
            (log.ang_vel_world, log.ang_vel_ref, ("ωx", "ωy", "ωz"), "angular velocity (rad/s)"),
            (log.lin_vel_world, log.lin_vel_ref, ("vx", "vy", "vz"), "linear velocity (m/s)"),
        ]
        for row, (values, ref, labels, ylabel) in enumerate(rows):
            ax = axes[row, col]
            for k in range(3):
                ax.plot(t, values[:, k], color=colors[k], lw=1.0, label=labels[k])
                if ref is not None:
                    ax.plot(t, ref[:, k], color=colors[k], lw=0.8, ls="--", alpha=0.8)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize=7)
        axes[-1, col].set_xlabel("time (s)")
        note = f" - FELL at {result.sim_time_s:.2f} s ({result.fall_reason})" if result.fell else ""
        axes[0, col].set_title(f"{gait} at {result.spec.command.vx:g} m/s{note}")
        data[gait] = {
            "fell": result.fell,
            "fall_reason": result.fall_reason,
            "simulated_s": result.sim_time_s,
            **tracking_stats(result, runs.config.settle_s),
            "time_s": t,
            "pos_err": log.pos - log.pos_ref,
            "rpy": log.rpy,
            "lin_vel": log.lin_vel_world,
        }
    fig.suptitle("Fig. 3: single-gait tracking (dashed: reference)")
    save_figure(fig, out / "fig3.png")
    return data


def _fig4(runs: ScenarioRuns, out: Path) -> dict[str, Any]:
    plt = _plt()
    best, worst = runs.transition("gallop", "best"), runs.transition("gallop", "worst")
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 5.5), sharex=True, layout="constrained")
    data = {}
    for ax, (name, result) in zip(axes, (("lowest cost", best), ("highest cost", worst)), strict=True):
        t = result.log.time_s
        w = time_window(
            t, result.switch_time_s - AROUND_SWITCH_S[0], result.switch_time_s + AROUND_SWITCH_S[1]
        )
        cost = result.candidates[result.chosen].total_cost if result.chosen >= 0 else math.nan
        title = f"{name}: phase {result.chosen_phase:.2f}, MPC cost {cost:.3g}{fell_note(result)}"
        if w.any():
            plot_contacts(
                t[w],
                result.log.contacts_planned[w],
                ax=ax,
                title=title,
                markers=[(result.switch_time_s, "switch")],
            )
        data[name.replace(" ", "_")] = switch_record(result)
    fig.suptitle("Fig. 4: trot to gallop, planned contacts of the lowest- and highest-cost candidates")
    save_figure(fig, out / "fig4.png")
    return data


def _fig5(runs: ScenarioRuns, out: Path) -> dict[str, Any]:
    plt = _plt()
    result = runs.transition("bound", "best")
    t = result.log.time_s
    w = time_window(t, result.switch_time_s - 2 * AROUND_SWITCH_S[0], result.switch_time_s - 1e-6)
    fig, ax = plt.subplots(figsize=(9.0, 3.0), layout="constrained")
    if w.any():
        plot_contacts(
            t[w], result.log.contacts_planned[w], ax=ax, markers=[(result.switch_time_s, "transition")]
        )
        ax.set_xlim(t[w][0], result.switch_time_s + 0.05)
    ax.set_title(
        f"Fig. 5: trot schedule up to the transition at {result.switch_time_s:.3f} s{fell_note(result)}"
    )
    save_figure(fig, out / "fig5.png")
    return {
        "switch_time_s": result.switch_time_s,
        "time_s": t[w],
        "contacts_planned": result.log.contacts_planned[w].astype(int),
    }


def _gait_schedule(gait: Gait, samples: int = 200) -> tuple[np.ndarray, np.ndarray]:
    phases = np.arange(samples) / samples
    return phases * gait.period_s, gait.contacts(phases)


def _fig6(runs: ScenarioRuns, out: Path) -> dict[str, Any]:
    plt = _plt()
    result = runs.transition("bound", "best")
    bound = get_gait("bound")
    times, contacts = _gait_schedule(bound)
    fig, ax = plt.subplots(figsize=(9.0, 3.2), layout="constrained")
    markers = []
    for i, c in enumerate(result.candidates):
        label = f"{c.phase:.1f}" + ("*" if i == result.chosen else "")
        markers.append((c.phase * bound.period_s, label))
    plot_contacts(times, contacts, ax=ax, markers=markers)
    ax.set_title("Fig. 6: bound schedule (one period) with the candidate entry phases (* = chosen)")
    save_figure(fig, out / "fig6.png")
    return {
        "period_s": bound.period_s,
        "candidates": [c.to_dict() for c in result.candidates],
        "chosen": result.chosen,
        "candidate_phases": candidate_phases(bound, SwitchConfig()),
    }


def _fig7(runs: ScenarioRuns, out: Path) -> dict[str, Any]:
    plt = _plt()
    c = runs.config
    trot = get_gait("trot")
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.0), layout="constrained")
    data: dict[str, Any] = {"speed_m_s": c.trot_speed_m_s, "runs": []}
    for period in c.periods_s:
        run = run_period(
            trot.with_period(period), c.trot_speed_m_s, c.period_duration_s, runs.controller_config
        )
        t, err = run["time_s"], run["pos_err"]
        norm = np.linalg.norm(err, axis=1) if len(err) else np.zeros(0)
        label = f"T = {period:g} s" + (" (fell)" if run["fell"] else "")
        axes[0].plot(t, norm, lw=1.0, label=label)
        settled = t >= c.settle_s
        rms = float(np.sqrt(np.mean(norm[settled] ** 2))) if settled.any() else math.nan
        z_rms = float(np.sqrt(np.mean(err[settled, 2] ** 2))) if settled.any() else math.nan
        data["runs"].append(
            {
                "period_s": period,
                "pos_err_rms_m": rms,
                "height_err_rms_m": z_rms,
                "fell": run["fell"],
                "fall_reason": run["fall_reason"],
                "time_s": t,
                "pos_err_norm_m": norm,
            }
        )
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("|position error| (m)")
    axes[0].legend(fontsize=8)
    axes[0].grid(True, alpha=0.3)
    periods = [r["period_s"] for r in data["runs"]]
    axes[1].plot(periods, [r["pos_err_rms_m"] for r in data["runs"]], "o-", label="3D position")
    axes[1].plot(periods, [r["height_err_rms_m"] for r in data["runs"]], "s--", label="height")
    for r in data["runs"]:
        if r["fell"]:
            axes[1].annotate(
                "fell", (r["period_s"], r["pos_err_rms_m"] if math.isfinite(r["pos_err_rms_m"]) else 0.0)
            )
    axes[1].set_xlabel("gait period (s)")
    axes[1].set_ylabel(f"RMS error after {c.settle_s:g} s (m)")
    axes[1].legend(fontsize=8)
    axes[1].grid(True, alpha=0.3)
    fig.suptitle(f"Fig. 7: trot at {c.trot_speed_m_s:g} m/s, position tracking error against gait period")
    save_figure(fig, out / "fig7.png")
    return data


def _fig8(runs: ScenarioRuns, out: Path) -> dict[str, Any]:
    result = runs.transition("bound", "best")
    plot_switch_contacts(result, out / "fig8.png")
    return switch_record(result)


def _fig9(runs: ScenarioRuns, out: Path) -> dict[str, Any]:
    result = runs.transition("bound", "best")
    plot_switch_forces(result, out / "fig9.png")
    t = result.log.time_s
    w = around_switch(result)
    before = w & (t < result.switch_time_s)
    after = (t >= result.switch_time_s) & (t < result.switch_time_s + 0.3)
    fz = result.log.stance_forces[..., 2]
    return {
        "switch_time_s": result.switch_time_s,
        "chosen_phase": result.chosen_phase,
        "fell": result.fell,
        "time_s": t[w],
        "forces_n": result.log.stance_forces[w],
        "peak_fz_before_n": float(fz[before].max()) if before.any() else None,
        "peak_fz_after_n": float(fz[after].max()) if after.any() else None,
        "legs": LEG_NAMES,
    }


def _fig_timing(runs: ScenarioRuns, out: Path, number: int, horizon: EvalHorizon) -> dict[str, Any]:
    plt = _plt()
    result = runs.transition("gallop", "best", horizon)
    t, ms = result.log.time_s[: len(result.step_ms)], result.step_ms
    fig, ax = plt.subplots(figsize=(9.0, 3.5), layout="constrained")
    ax.plot(t, ms, lw=0.8, color="tab:blue")
    ax.axvline(result.switch_time_s, color="tab:red", ls=":", lw=1.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("MPC time per control step (ms)")
    ax.grid(True, alpha=0.3)
    k = len(result.candidates)
    ax.set_title(
        f"Fig. {number}: trot to gallop, {horizon.value} horizon "
        f"({result.eval_horizon_steps} steps, {k} candidates): "
        f"spike {result.eval_ms:.1f} ms{fell_note(result)}"
    )
    save_figure(fig, out / f"fig{number}.png")
    at = np.flatnonzero(np.abs(t - result.switch_time_s) < 1e-9)
    return {
        "horizon": horizon.value,
        "eval_horizon_steps": result.eval_horizon_steps,
        "candidates": k,
        "eval_ms": result.eval_ms,
        "step_ms_at_switch": float(ms[at[0]]) if len(at) else None,
        "step_ms_median": float(np.median(ms)) if len(ms) else None,
        "step_ms_p99_excluding_switch": float(np.percentile(np.delete(ms, at), 99)) if len(ms) > 1 else None,
        "fell": result.fell,
        "time_s": t,
        "step_ms": ms,
    }


def make_figures(
    out: Path,
    quick: bool = False,
    controller_config: ControllerConfig | None = None,
    only: tuple[int, ...] | None = None,
) -> dict[int, dict[str, Any]]:
    """Run the scenarios and write ``figN.png`` + ``figN.json`` (and ``REPORT.md`` if all figures)."""
    config = QUICK if quick else FiguresConfig()
    runs = ScenarioRuns(config, controller_config or ControllerConfig())
    makers = {
        1: lambda: _fig_schedule(runs, "trot", out, 1),
        2: lambda: _fig_schedule(runs, "bound", out, 2),
        3: lambda: _fig3(runs, out),
        4: lambda: _fig4(runs, out),
        5: lambda: _fig5(runs, out),
        6: lambda: _fig6(runs, out),
        7: lambda: _fig7(runs, out),
        8: lambda: _fig8(runs, out),
        9: lambda: _fig9(runs, out),
        10: lambda: _fig_timing(runs, out, 10, EvalHorizon.FULL),
        11: lambda: _fig_timing(runs, out, 11, EvalHorizon.HALF),
    }
    chosen = FIGURE_IDS if only is None else only
    data: dict[int, dict[str, Any]] = {}
    for number in chosen:
        data[number] = makers[number]()
        write_json(data[number], out / f"fig{number}.json")
    if only is None:
        data["bound_worst"] = switch_record(runs.transition("bound", "worst"))  # type: ignore[index]
        report = build_report(data, config, quick)
        tmp = out / f".REPORT.md.{os.getpid()}.tmp"
        tmp.write_text(report)
        tmp.replace(out / "REPORT.md")
    return data
