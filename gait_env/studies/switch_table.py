"""The switch table: every switch the env can ask for, at every candidate phase, in MuJoCo.

The paper's selector (its eq. 16) enters the new gait at the candidate phase of least
predicted MPC cost. This module tests that claim over many switches instead of two: for every
case of ``configs/switches.yaml`` (a switch from a steady gait, straight or turning) it runs one
closed loop per candidate phase of the grid, each from the same steady start and each with
:func:`gait_env.studies.switch_run.run_switch`, and sets the predicted cost of each phase beside
what happened in MuJoCo: whether the robot fell, and otherwise the realized cost over the second
after the switch (the MPC's stage cost on the measured state).

Per case: the argmin phase and whether it fell, the share of phases that fell, and Spearman's
rank correlation of predicted against realized cost over the phases that did not fall
(:func:`spearman`). With ``switch_steps`` > 1 each switch is also decided at each of the next
MPC steps (cases ``FROM-TO@+K``), so the gait being left is met at every phase of its cycle, and
:func:`summarize_switches` rolls the steps of a switch up. The runs go to a pool of spawned
processes; every run is deterministic, so
the table does not depend on the number of workers. This module prints nothing; ``gait-env
switches`` (:mod:`gait_env.commands.switches`) prints and plots.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gait_env.config_loader import to_dict
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import get_gait
from gait_env.core.planning.candidates import (
    SpeedGaitSchedule,
    SwitchConfig,
    argmin_candidate,
    candidate_phases,
)
from gait_env.errors import ConfigError
from gait_env.studies.process_pool import run_in_order
from gait_env.studies.switch_cases import (
    SwitchCase,
    SwitchTableConfig,
    check_schedule,
    expand_cases,
    select_cases,
)
from gait_env.studies.switch_run import REALIZED_WINDOW_S, SwitchSpec, run_switch

MIN_RANK_POINTS = 3  # fewer points than this make any rank correlation +-1 or undefined


# ---- rank correlation -----------------------------------------------------------------------------
def average_ranks(values: Sequence[float] | np.ndarray) -> np.ndarray:
    """(n,) ranks 1 .. n of ``values``; tied values share the mean of the ranks they span."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1:
        raise ValueError(f"expected a 1-D sequence, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("ranks of non-finite values")
    _, inverse, counts = np.unique(v, return_inverse=True, return_counts=True)
    first = np.cumsum(counts) - counts  # 0-based rank of each distinct value's first copy
    return (first + (counts + 1) / 2.0)[inverse]


def spearman(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float:
    """Spearman's rank correlation: Pearson's correlation of the average ranks of x and y.

    nan with fewer than :data:`MIN_RANK_POINTS` pairs, or when either side is all ties.
    """
    rx, ry = average_ranks(x), average_ranks(y)
    if rx.shape != ry.shape:
        raise ValueError(f"x and y differ in length: {rx.size} and {ry.size}")
    if rx.size < MIN_RANK_POINTS:
        return math.nan
    dx, dy = rx - rx.mean(), ry - ry.mean()
    denominator = math.sqrt(float(dx @ dx) * float(dy @ dy))
    return float(dx @ dy) / denominator if denominator > 0.0 else math.nan


# ---- runs -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunTask:
    """One closed-loop run: a case at one candidate index (picklable, for the pool)."""

    case_index: int
    phase_index: int
    spec: SwitchSpec
    transition: SwitchConfig
    controller: ControllerConfig


def run_task(task: RunTask) -> dict[str, Any]:
    """Run one task (the pool's worker: top level, so that spawned processes can import it)."""
    result = run_switch(task.spec, task.transition, task.controller)
    switched = result.chosen >= 0
    return {
        "case_index": task.case_index,
        "phase_index": task.phase_index,
        "switched": switched,
        "switch_time_s": round(result.switch_time_s, 9),  # a tick count times 0.002 s
        "predicted": [c.total_cost for c in result.candidates],
        "predicted_status": [c.status.value for c in result.candidates],
        "argmin": argmin_candidate(result.candidates) if switched else None,
        "fell": result.fell,
        "fall_reason": result.fall_reason,
        "fall_time_s": result.fall_time_s,
        "realized_cost": result.realized_cost,
        "realized_steps": result.realized_steps,
        "mpc_failures": result.mpc_failures,
        "wall_time_s": result.wall_time_s,
    }


def _phase_row(run: dict[str, Any], phases: Sequence[float]) -> dict[str, Any]:
    i = run["phase_index"]
    predicted = run["predicted"][i] if run["switched"] else math.nan
    fall_after = run["fall_time_s"] - run["switch_time_s"] if run["fell"] and run["switched"] else None
    return {
        "index": i,
        "switched": bool(run["switched"]),
        "phase": float(phases[i]),
        "predicted_cost": predicted,
        "fell": bool(run["fell"]),
        "fall_reason": run["fall_reason"],
        "fall_after_switch_s": fall_after,
        "realized_cost": math.nan if run["fell"] else run["realized_cost"],
        "realized_steps": run["realized_steps"],
        "mpc_failures": run["mpc_failures"],
    }


def summarize_case(case: SwitchCase, runs: list[dict[str, Any]], phases: Sequence[float]) -> dict[str, Any]:
    """A case's row from its runs (in candidate-index order): per phase and in total."""
    rows = [_phase_row(run, phases) for run in runs]
    switched = [run for run in runs if run["switched"]]
    predicted = switched[0]["predicted"] if switched else []
    consistent = all(
        np.array_equal(np.asarray(r["predicted"]), np.asarray(predicted), equal_nan=True) for r in switched
    )
    argmin = switched[0]["argmin"] if switched else None
    by_index = {row["index"]: row for row in rows}
    argmin_row = by_index.get(argmin) if argmin is not None else None
    kept = [
        row
        for row in rows
        if not row["fell"] and math.isfinite(row["realized_cost"]) and math.isfinite(row["predicted_cost"])
    ]
    realized = [row["realized_cost"] for row in kept]
    rho = spearman([row["predicted_cost"] for row in kept], realized) if kept else math.nan
    # A run that fell before the switch says nothing about the switch: its steady gait failed.
    after = [row for row, run in zip(rows, runs, strict=True) if run["switched"]]
    falls = sum(row["fell"] for row in after)
    return {
        "name": case.name,
        "switch": case.switch_name,
        "switch_step": case.switch_step,
        "from": case.from_gait,
        "to": case.to_gait,
        "speed_from": case.speed_from,
        "speed_to": case.speed_to,
        "yaw_rate": case.yaw_rate,
        "switch_time_s": switched[0]["switch_time_s"] if switched else None,
        "fell_before_switch": len(switched) < len(runs),
        "predicted_costs": predicted,
        "predicted_status": switched[0]["predicted_status"] if switched else [],
        "predicted_consistent": consistent,
        "argmin_index": argmin,
        "argmin_phase": float(phases[argmin]) if argmin is not None else None,
        "argmin_run": argmin_row is not None,
        "argmin_fell": argmin_row["fell"] if argmin_row is not None else None,
        "argmin_realized_cost": argmin_row["realized_cost"] if argmin_row is not None else None,
        "phases_run": len(rows),
        "phases_switched": len(after),
        "falls": falls,
        "fall_share": falls / len(after) if after else math.nan,
        "spearman": rho,
        "spearman_points": len(kept),
        "realized_min": min(realized) if realized else None,
        "realized_max": max(realized) if realized else None,
        "phases": rows,
    }


def summarize_table(cases: list[dict[str, Any]]) -> dict[str, Any]:
    """Totals over the cases: argmin falls, the share of falling phases, the rank correlations.

    The share of falls counts the runs that reached the switch; cases whose steady gait fell
    before it are listed under ``fell_before_switch``.
    """
    argmin_fell = [c["name"] for c in cases if c["argmin_fell"]]
    run = sum(c["phases_run"] for c in cases)
    switched = sum(c["phases_switched"] for c in cases)
    fell = sum(c["falls"] for c in cases)
    rhos = [c["spearman"] for c in cases if math.isfinite(c["spearman"])]
    return {
        "cases": len(cases),
        "argmin_run": sum(c["argmin_run"] for c in cases),
        "argmin_falls": len(argmin_fell),
        "argmin_fall_cases": argmin_fell,
        "phases_run": run,
        "phases_switched": switched,
        "phases_fell": fell,
        "fall_share": fell / switched if switched else math.nan,
        "cases_with_a_fall": sum(c["falls"] > 0 for c in cases),
        "fell_before_switch": [c["name"] for c in cases if c["fell_before_switch"]],
        "spearman_mean": float(np.mean(rhos)) if rhos else math.nan,
        "spearman_median": float(np.median(rhos)) if rhos else math.nan,
        "spearman_cases": len(rhos),
        "spearman_positive": sum(r > 0 for r in rhos),
        "by_switch": summarize_switches(cases),
    }


def summarize_switches(cases: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per switch (a case at every switch step): in how many steps argmin's phase fell, how many
    phases fell in all, and the median rank correlation over the steps, in the cases' order."""
    by_switch: dict[str, list[dict[str, Any]]] = {}
    for case in cases:
        by_switch.setdefault(case["switch"], []).append(case)
    rows = []
    for name, steps in by_switch.items():
        rhos = [c["spearman"] for c in steps if math.isfinite(c["spearman"])]
        rows.append(
            {
                "switch": name,
                "steps": len(steps),
                "argmin_runs": sum(c["argmin_run"] for c in steps),
                "argmin_falls": sum(bool(c["argmin_fell"]) for c in steps),
                "argmin_fall_steps": [c["switch_step"] for c in steps if c["argmin_fell"]],
                "phases_switched": sum(c["phases_switched"] for c in steps),
                "phases_fell": sum(c["falls"] for c in steps),
                "spearman_median": float(np.median(rhos)) if rhos else math.nan,
            }
        )
    return rows


@dataclass(frozen=True)
class TablePlan:
    """What a table run will do, checked before anything runs (see :func:`plan_table`)."""

    cases: tuple[SwitchCase, ...]
    phase_indices: tuple[int, ...]
    phases: tuple[float, ...]
    tasks: tuple[RunTask, ...]
    config: SwitchTableConfig
    transition: SwitchConfig
    controller: ControllerConfig
    schedule: SpeedGaitSchedule


def plan_table(
    config: SwitchTableConfig,
    transition: SwitchConfig,
    controller: ControllerConfig,
    schedule: SpeedGaitSchedule,
    quick: bool = False,
    patterns: Sequence[str] | None = None,
    source: str = "",
    switch_steps: int = 1,
) -> TablePlan:
    """The cases and runs of a table; every bad input is a ConfigError before any run.

    ``quick`` takes ``config.quick``'s cases and candidate indices; ``patterns`` (shell-style)
    then filter the cases by name. Every case must be a switch the env asks for
    (:func:`check_schedule`). Errors about the cases name ``source`` (the config file).
    ``switch_steps`` runs each switch decided at that many successive MPC steps from the
    table's switch time (:attr:`SwitchCase.switch_step`; 10 steps span one 0.26 s gait period).
    """
    where = f"{source}: " if source else ""
    if transition.candidates.value != "grid":
        raise ConfigError("transition.candidates must be 'grid': the table runs every phase of the grid")
    if isinstance(switch_steps, bool) or not isinstance(switch_steps, int) or not 1 <= switch_steps <= 100:
        raise ConfigError(f"--switch-steps {switch_steps!r}: must be a whole number from 1 to 100")
    cases = expand_cases(config.switches, switch_steps)
    try:
        check_schedule(cases, schedule)
    except ConfigError as exc:
        raise ConfigError(f"{where}{exc}") from None
    grid = transition.grid_size
    indices: tuple[int, ...] = tuple(range(grid))
    if quick:
        if not config.quick.cases or not config.quick.phases:
            raise ConfigError(f"{where}--quick: the config's quick section names no cases or no phases")
        cases = [c for c in cases if c.switch_name in config.quick.cases]
        indices = tuple(sorted(config.quick.phases))
        if indices[-1] >= grid:
            raise ConfigError(
                f"{where}quick.phases: index {indices[-1]} is out of range (grid of {grid}: 0 to {grid - 1})"
            )
    if patterns:
        cases = select_cases(cases, patterns)
    tasks = []
    for ci, case in enumerate(cases):
        # Whole MPC steps later: the run moves each to its own step (switch_tick rounds first).
        switch_s = config.switch_time_s + case.switch_step * controller.mpc.dt_s
        duration = switch_s + REALIZED_WINDOW_S + 2.0 * controller.mpc.dt_s
        for k in indices:
            spec = SwitchSpec(
                from_gait=case.from_gait,
                to_gait=case.to_gait,
                speed_from=case.speed_from,
                speed_to=case.speed_to,
                switch_time_s=switch_s,
                phase_choice=k,
                duration_s=duration,
                seed=0,
                yaw_rate=case.yaw_rate,
            )
            spec.check_index(transition)
            tasks.append(RunTask(ci, k, spec, transition, controller))
    # The grid's phases k / K are the same for every target gait.
    phases = (
        tuple(float(p) for p in candidate_phases(get_gait(cases[0].to_gait), transition)) if cases else ()
    )
    return TablePlan(tuple(cases), indices, phases, tuple(tasks), config, transition, controller, schedule)


def run_tasks(
    tasks: Sequence[RunTask], workers: int, progress: Callable[[dict[str, Any]], None] | None = None
) -> list[dict[str, Any]]:
    """Every task's run, in the order of ``tasks``, in ``workers`` spawned processes (1: here).

    ``progress`` is called with each run's record as it completes (completion order).
    """
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    return run_in_order(run_task, tasks, workers, progress)


def run_table(
    plan: TablePlan, workers: int, progress: Callable[[dict[str, Any]], None] | None = None
) -> dict[str, Any]:
    """Run the plan; the whole table, JSON-ready (see ``switches.json``).

    ``cases`` and ``summary`` depend only on the plan, never on ``workers``; wall-clock
    figures are under ``timing``.
    """
    start = time.perf_counter()
    records = run_tasks(plan.tasks, workers, progress)
    wall_s = time.perf_counter() - start
    cases = []
    for ci, case in enumerate(plan.cases):
        runs = sorted((r for r in records if r["case_index"] == ci), key=lambda r: r["phase_index"])
        cases.append(summarize_case(case, runs, plan.phases))
    return {
        "settings": {
            "switch_time_s": plan.config.switch_time_s,
            "switch_steps": 1 + max((c.switch_step for c in plan.cases), default=0),
            "realized_window_s": REALIZED_WINDOW_S,
            "phase_indices": list(plan.phase_indices),
            "phases": plan.phases,
            "transition": to_dict(plan.transition),
            "schedule": to_dict(plan.schedule),
            "reference_max_accel_m_s2": plan.controller.reference.max_accel_m_s2,
            "seed": 0,
        },
        "cases": cases,
        "summary": summarize_table(cases),
        "timing": {
            "workers": workers,
            "runs": len(records),
            "wall_s": wall_s,
            "run_wall_s_total": float(sum(r["wall_time_s"] for r in records)),
        },
    }
