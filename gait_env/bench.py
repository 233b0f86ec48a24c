"""Benchmarks: the MPC, the QP solvers and the closed loop, on one BLAS thread.

The MPC figures are measured on QPs recorded from a real closed-loop trot: the
controller trots at 1.0 m/s and every MPC step's inputs (x0, x_ref, feet, contact
plan) are stored at horizon 10 (what the controller solves) and at horizon 16 (the
same instant planned further ahead by the scheduler and the reference). The
problems are then replayed:

- ``mpc``: build and solve time of :class:`ConvexMPC` per iteration, ms (median, p95),
  at horizons 10 and 16; plus the build time with 2 BLAS threads, once, to show why
  every loop runs on one.
- ``solvers``: the same horizon-10 QPs through qpsolvers with piqp, daqp, proxqp,
  clarabel and quadprog (time per solve, largest friction-pyramid or bound violation,
  largest objective difference from clarabel at a tight tolerance, failures); piqp's
  dense solver called directly (no qpsolvers conversions); and the "pinned" form (all
  4 feet as variables at every step, swing forces bounded to zero: 120 variables).
- ``closed_loop``: real-time factor of a 1.0 m/s trot (simulated time / wall time).

Sections are functions ``fn(context) -> dict`` registered by name with
:func:`register_section`; their dicts are merged into the top level of the JSON
file, which keeps every key it already holds from other sections or other tools.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import qpsolvers
from threadpoolctl import threadpool_info, threadpool_limits

from gait_env.core.mpc import SOLVER_OPTIONS, CondensedQP, ConvexMPC, MPCConfig
from gait_env.errors import ConfigError
from gait_env.io import write_json

BENCH_GAIT = "trot"
BENCH_SPEED_M_S = 1.0
RECORD_S = 3.0
RECORD_QUICK_S = 1.0
LONG_HORIZON = 16
CLOSED_LOOP_S = 10.0
CLOSED_LOOP_RUNS = 3
CLOSED_LOOP_QUICK_S = 3.0
# qpsolvers names compared in the solvers section (those installed are used).
COMPARED_SOLVERS: tuple[str, ...] = ("piqp", "daqp", "proxqp", "clarabel", "quadprog")
PINNED_SOLVERS: tuple[str, ...] = ("piqp", "quadprog")
# The reference optimum: clarabel at a tolerance tighter than the controller's.
CLARABEL_TIGHT: dict[str, float] = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}


# --- recorded problems -----------------------------------------------------------------------------


@dataclass
class RecordedProblem:
    """One MPC step of a closed-loop run: x0 (13,), x_ref (h, 13), feet (h, 4, 3), plan (h, 4)."""

    x0: np.ndarray
    x_ref: np.ndarray
    feet: np.ndarray
    plan: np.ndarray


@dataclass
class Recording:
    """The problems of a closed-loop run at the controller's horizon and at a longer one."""

    mass_kg: float
    inertia_body: np.ndarray
    mpc_config: MPCConfig
    problems: dict[int, list[RecordedProblem]] = field(default_factory=dict)


def _trot_loop():
    """A robot at home and a trot controller commanded to the bench speed (imports MuJoCo)."""
    from gait_env.closed_loop import ClosedLoop
    from gait_env.core.reference import Command

    return ClosedLoop(BENCH_GAIT, command=Command(vx=BENCH_SPEED_M_S))


def record_trot(duration_s: float, horizons: Sequence[int] = (10, LONG_HORIZON)) -> Recording:
    """Run the trot for ``duration_s`` and record every MPC step's problem at ``horizons``.

    The controller's own horizon is recorded as it is posed (the controller's
    ``problem_hook``); the others are planned at the same instant with ``plan_horizon`` and
    ``reference.trajectory``.
    """
    loop = _trot_loop()
    controller = loop.controller
    cfg = controller.config.mpc
    recording = Recording(controller.mass_kg, controller.inertia_body.copy(), cfg, {h: [] for h in horizons})

    def record(x0, x_ref, feet, plan):
        for h in horizons:
            if h == cfg.horizon_steps:
                problem = RecordedProblem(x0.copy(), np.array(x_ref), np.array(feet), np.array(plan))
            else:
                plan_h, feet_h, _ = controller.plan_horizon(controller.scheduler, h)
                problem = RecordedProblem(
                    x0.copy(), controller.reference.trajectory(h, cfg.dt_s), feet_h, plan_h
                )
            recording.problems[h].append(problem)

    controller.problem_hook = record
    for _ in range(round(duration_s / loop.leg_dt_s)):
        loop.tick()
    return recording


# --- statistics and helpers ------------------------------------------------------------------------


def _stats_ms(samples_s: Iterable[float]) -> dict[str, float]:
    """Median, p95 and max of durations given in s, in ms."""
    ms = 1e3 * np.asarray(list(samples_s), dtype=float)
    return {"median": float(np.median(ms)), "p95": float(np.percentile(ms, 95)), "max": float(ms.max())}


def _timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def _violation(
    qp_forces: np.ndarray, g: np.ndarray, h_vec: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> float:
    """Largest violation of G f <= h and lb <= f <= ub, N (0 if all hold)."""
    return float(max(0.0, (g @ qp_forces - h_vec).max(), (lb - qp_forces).max(), (qp_forces - ub).max()))


def _mpc_for(recording: Recording, horizon: int, solver: str | None = None) -> ConvexMPC:
    config = dataclasses.replace(recording.mpc_config, horizon_steps=horizon)
    if solver is not None:
        config = dataclasses.replace(config, solver=solver)
    return ConvexMPC(recording.mass_kg, recording.inertia_body, config)


class BenchContext:
    """What the sections share: the budget (``quick``) and the recorded trot (made once, on demand)."""

    def __init__(
        self,
        quick: bool = False,
        record_s: float | None = None,
        repeats: int | None = None,
        closed_loop_s: float | None = None,
        closed_loop_runs: int | None = None,
    ) -> None:
        self.quick = quick
        self.record_s = record_s if record_s is not None else (RECORD_QUICK_S if quick else RECORD_S)
        self.repeats = repeats if repeats is not None else (1 if quick else 5)
        default_s = CLOSED_LOOP_QUICK_S if quick else CLOSED_LOOP_S
        self.closed_loop_s = closed_loop_s if closed_loop_s is not None else default_s
        default_runs = 1 if quick else CLOSED_LOOP_RUNS
        self.closed_loop_runs = closed_loop_runs if closed_loop_runs is not None else default_runs

    @cached_property
    def recording(self) -> Recording:
        return record_trot(self.record_s)


# --- sections --------------------------------------------------------------------------------------


def _time_build_solve(mpc: ConvexMPC, problems: list[RecordedProblem], repeats: int):
    build_s, solve_s, total_s, failures = [], [], [], 0
    for _ in range(repeats):
        for p in problems:
            qp, t_build = _timed(lambda p=p: mpc.build(p.x0, p.x_ref, p.feet, p.plan))
            sol, t_solve = _timed(lambda qp=qp: mpc.solve_qp(qp))
            failures += not sol.ok
            build_s.append(t_build)
            solve_s.append(t_solve)
            total_s.append(t_build + t_solve)
    return _stats_ms(build_s), _stats_ms(solve_s), _stats_ms(total_s), failures


def section_mpc(ctx: BenchContext) -> dict[str, Any]:
    """Build and solve time of the MPC per iteration at horizons 10 and 16 (ms)."""
    rec = ctx.recording
    out: dict[str, Any] = {}
    details: dict[str, Any] = {}
    for horizon in sorted(rec.problems):
        problems = rec.problems[horizon]
        mpc = _mpc_for(rec, horizon)
        build, solve, total, failures = _time_build_solve(mpc, problems, ctx.repeats)
        key = f"mpc_h{horizon}"
        out[f"{key}_ms"] = total["median"]
        out[f"{key}_build_ms"] = build["median"]
        out[f"{key}_solve_ms"] = solve["median"]
        out[f"{key}_p95_ms"] = total["p95"]
        details[f"h{horizon}"] = {
            "problems": len(problems),
            "mean_stance_forces": float(np.mean([p.plan.sum() for p in problems])),
            "build_ms": build,
            "solve_ms": solve,
            "total_ms": total,
            "failures": failures,
        }
    if 10 in rec.problems:
        mpc = _mpc_for(rec, 10)
        problems = rec.problems[10]
        with threadpool_limits(2):
            build2, _, total2, _ = _time_build_solve(mpc, problems, ctx.repeats)
        out["mpc_h10_build_ms_2threads"] = build2["median"]
        details["h10"]["build_ms_2threads"] = build2
        details["h10"]["total_ms_2threads"] = total2
    out["mpc"] = {
        "solver": rec.mpc_config.solver,
        "gait": BENCH_GAIT,
        "speed_m_s": BENCH_SPEED_M_S,
        **details,
    }
    return out


def _solve_with(solver: str, qp: CondensedQP, constraints, options: dict[str, Any]):
    g, h_vec, lb, ub = constraints
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return qpsolvers.solve_qp(
                qp.hessian, qp.gradient, g, h_vec, lb=lb, ub=ub, solver=solver, **options
            )
    except Exception:  # a solver error is a counted failure
        return None


def _piqp_direct(qp: CondensedQP, constraints, options: dict[str, Any]) -> np.ndarray | None:
    """piqp's dense solver without qpsolvers (the same settings as the controller)."""
    import piqp

    g, h_vec, lb, ub = constraints
    solver = piqp.DenseSolver()
    for key, value in options.items():
        if key != "backend":
            setattr(solver.settings, key, value)
    solver.setup(qp.hessian, qp.gradient, None, None, g, None, h_vec, lb, ub)
    status = solver.solve()
    return solver.result.x.copy() if status == piqp.PIQP_SOLVED else None


def _compare(
    solve: Callable[[CondensedQP, tuple], np.ndarray | None],
    qps: list[tuple[CondensedQP, tuple]],
    references: list[tuple[np.ndarray, float]],
    repeats: int,
    to_reference: Callable[[np.ndarray, CondensedQP], np.ndarray] | None = None,
) -> dict[str, Any]:
    times, violations, cost_diffs, force_diffs, failures = [], [], [], [], 0
    for rep in range(repeats):
        for (qp, constraints), (ref_forces, ref_cost) in zip(qps, references, strict=True):
            forces, elapsed = _timed(lambda qp=qp, c=constraints: solve(qp, c))
            times.append(elapsed)
            if rep:
                continue
            if forces is None or not np.all(np.isfinite(forces)):
                failures += 1
                continue
            violations.append(_violation(forces, *constraints))
            cost = qp.cost(forces)
            cost_diffs.append(abs(cost - ref_cost) / max(abs(ref_cost), 1.0))
            mine = forces if to_reference is None else to_reference(forces, qp)
            force_diffs.append(float(np.abs(mine - ref_forces).max()))
    result: dict[str, Any] = {
        "solve_ms": _stats_ms(times),
        "failures": failures,
        "problems": len(qps),
    }
    if violations:
        result["max_violation_n"] = max(violations)
        result["max_objective_rel_diff"] = max(cost_diffs)
        result["max_force_diff_n"] = max(force_diffs)
    return result


def section_solvers(ctx: BenchContext) -> dict[str, Any]:
    """piqp against the other solvers of qpsolvers, and the dropped against the pinned form."""
    rec = ctx.recording
    problems = rec.problems[rec.mpc_config.horizon_steps]
    mpc = _mpc_for(rec, rec.mpc_config.horizon_steps)
    qps = []
    for p in problems:
        qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan)
        if qp.num_forces:
            qps.append((qp, mpc.constraints(qp.num_forces)))
    references = []
    for qp, constraints in qps:
        forces = _solve_with("clarabel", qp, constraints, CLARABEL_TIGHT)
        if forces is None:
            raise RuntimeError("clarabel found no reference solution for a recorded QP")
        references.append((forces, qp.cost(forces)))
    available = set(qpsolvers.available_solvers)
    results: dict[str, Any] = {}
    for name in COMPARED_SOLVERS:
        if name not in available:
            results[name] = {"available": False}
            continue
        options = SOLVER_OPTIONS[name]
        results[name] = _compare(
            lambda qp, c, n=name, o=options: _solve_with(n, qp, c, o), qps, references, ctx.repeats
        )
    if "piqp" in available:
        results["piqp_direct"] = _compare(
            lambda qp, c: _piqp_direct(qp, c, SOLVER_OPTIONS["piqp"]), qps, references, ctx.repeats
        )

    # The pinned form: every (step, foot) owns a force; swing forces are bounded to zero.
    h = rec.mpc_config.horizon_steps
    pinned_qps, build_s = [], []
    for p in problems:
        qp, elapsed = _timed(lambda p=p: mpc.build(p.x0, p.x_ref, p.feet, np.ones((h, 4), dtype=bool)))
        build_s.append(elapsed)
        g, h_vec, lb, ub = mpc.constraints(4 * h)
        swing = np.repeat(~p.plan.reshape(-1), 3)
        lb, ub = lb.copy(), ub.copy()
        lb[swing] = 0.0
        ub[swing] = 0.0
        pinned_qps.append((qp, (g, h_vec, lb, ub), p.plan))
    kept = [(qp, c) for qp, c, plan in pinned_qps if plan.any()]
    plans = [plan for _, _, plan in pinned_qps if plan.any()]
    dropped_of = {id(qp): plan for (qp, _), plan in zip(kept, plans, strict=True)}

    def pinned_to_dropped(forces: np.ndarray, qp: CondensedQP) -> np.ndarray:
        return forces.reshape(h, 4, 3)[dropped_of[id(qp)]].reshape(-1)

    for name in PINNED_SOLVERS:
        if name not in available:
            continue
        options = SOLVER_OPTIONS[name]
        results[f"{name}_pinned"] = _compare(
            lambda qp, c, n=name, o=options: _solve_with(n, qp, c, o),
            kept,
            references,  # the same problems: both lists skip those with no foot in stance
            ctx.repeats,
            to_reference=pinned_to_dropped,
        )
        results[f"{name}_pinned"]["variables"] = 12 * h
        results[f"{name}_pinned"]["build_ms"] = _stats_ms(build_s)
    results["dropped_mean_variables"] = float(np.mean([3 * qp.num_forces for qp, _ in qps]))
    results["reference"] = "clarabel " + ", ".join(f"{k}={v:g}" for k, v in CLARABEL_TIGHT.items())
    return {"solvers": results}


def section_closed_loop(ctx: BenchContext) -> dict[str, Any]:
    """Real-time factor of the trot at the bench speed (simulated s per wall s)."""
    duration, runs = ctx.closed_loop_s, ctx.closed_loop_runs
    factors, failures, speeds, heights, mpc_ms = [], 0, [], [], []
    for _ in range(runs):
        loop = _trot_loop()
        robot, controller = loop.robot, loop.controller
        ticks = round(duration / loop.leg_dt_s)
        start_x = robot.base_pos_world()[0]
        start = time.perf_counter()
        for _ in range(ticks):
            loop.tick()
        wall = time.perf_counter() - start
        factors.append(ticks * loop.leg_dt_s / wall)
        failures += controller.stats.mpc_failures
        speeds.append((robot.base_pos_world()[0] - start_x) / duration)
        heights.append(float(robot.base_pos_world()[2]))
        mpc_ms.extend(controller.stats.mpc_ms)
    return {
        "trot_real_time_factor": float(np.median(factors)),
        "closed_loop": {
            "gait": BENCH_GAIT,
            "speed_cmd_m_s": BENCH_SPEED_M_S,
            "duration_s": duration,
            "runs": runs,
            "real_time_factors": factors,
            "mean_speed_m_s": speeds,
            "final_height_m": heights,
            "mpc_failures": failures,
            "mpc_ms_in_loop": _stats_ms(np.asarray(mpc_ms) / 1e3),
        },
    }


SECTIONS: dict[str, Callable[[BenchContext], dict[str, Any]]] = {}


def register_section(name: str, fn: Callable[[BenchContext], dict[str, Any]]) -> None:
    """Add (or replace) a named section; ``fn(context)`` returns top-level JSON keys."""
    SECTIONS[name] = fn


def section_transition(context: BenchContext) -> dict[str, Any]:
    """Time to evaluate every transition candidate (see :mod:`gait_env.bench_transition`)."""
    from gait_env.bench_transition import section_transition as run

    return run(context)


def section_env(context: BenchContext) -> dict[str, Any]:
    """Throughput of the Gymnasium env (see :mod:`gait_env.envs.bench_env`)."""
    from gait_env.envs.bench_env import env_bench

    return env_bench(decisions=10 if context.quick else 60, subproc=True)


register_section("mpc", section_mpc)
register_section("solvers", section_solvers)
register_section("closed_loop", section_closed_loop)
register_section("transition", section_transition)
register_section("env", section_env)


# --- output ----------------------------------------------------------------------------------------


def machine_info() -> dict[str, Any]:
    """CPU count and the versions the figures depend on."""
    import mujoco
    import piqp

    return {
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "piqp": piqp.__version__,
        "qpsolvers": qpsolvers.__version__,
    }


def read_existing(path: Path) -> dict[str, Any]:
    """The JSON object already at ``path`` ({} if there is none); anything else is a ConfigError."""
    if not path.exists():
        return {}
    try:
        content = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc}); move it away or choose another --out") from None
    if not isinstance(content, dict):
        raise ConfigError(f"{path}: expected a JSON object at the top level")
    return content


def merge_results(existing: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """``existing`` updated by ``new``; the per-section ``sections`` record is merged by name."""
    merged = dict(existing)
    for key, value in new.items():
        if key == "sections" and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def check_sections(names: Sequence[str] | None) -> list[str]:
    """The section names to run (all when None); an unknown one is a ConfigError."""
    if names is None:
        return list(SECTIONS)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        raise ConfigError(f"unknown bench section(s) {', '.join(unknown)}; known: {', '.join(SECTIONS)}")
    return list(names)


def run_benchmark(
    out_path: str | Path,
    quick: bool = False,
    sections: Sequence[str] | None = None,
    context: BenchContext | None = None,
) -> dict[str, Any]:
    """Run the chosen sections on one BLAS thread and merge their figures into the JSON file.

    Returns the figures of this run (the file may hold more keys from earlier runs).
    """
    out_path = Path(out_path)
    names = check_sections(sections)
    existing = read_existing(out_path)  # fail on a broken file before spending minutes
    ctx = context or BenchContext(quick=quick)
    results: dict[str, Any] = {}
    record: dict[str, Any] = {}
    with threadpool_limits(1):
        for name in names:
            start = time.perf_counter()
            results.update(SECTIONS[name](ctx))
            record[name] = {
                "quick": ctx.quick,
                "seconds": round(time.perf_counter() - start, 2),
                "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            }
    results["machine"] = machine_info()
    results["threads"] = {
        "blas_threads": 1,
        "comparison_blas_threads": 2,
        "libraries": [
            {k: lib.get(k) for k in ("internal_api", "num_threads", "version")} for lib in threadpool_info()
        ],
    }
    results["sections"] = record
    out_path.parent.mkdir(parents=True, exist_ok=True)
    write_json(merge_results(existing, results), out_path)
    return results
