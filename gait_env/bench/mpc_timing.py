"""Bench sections ``mpc`` and ``solvers``: the MPC's build and solve times on recorded QPs, and
the same QPs through every installed solver (see :mod:`gait_env.bench`)."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import qpsolvers
from threadpoolctl import threadpool_limits

from gait_env.bench.recording import (
    BENCH_GAIT,
    BENCH_SPEED_M_S,
    BenchContext,
    RecordedProblem,
    Recording,
    stats_ms,
    timed,
)
from gait_env.core.mpc import SOLVER_OPTIONS, CondensedQP, ConvexMPC, MPCSolution
from gait_env.core.piqp_dense import FORCE_BOUND_N

# qpsolvers names compared in the solvers section (those installed are used).
COMPARED_SOLVERS: tuple[str, ...] = ("piqp", "daqp", "proxqp", "clarabel", "quadprog")
PINNED_SOLVERS: tuple[str, ...] = ("piqp", "quadprog")
# The reference optimum: clarabel at a tolerance tighter than the controller's.
CLARABEL_TIGHT: dict[str, float] = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}


def _violation(
    qp_forces: np.ndarray, g: np.ndarray, h_vec: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> float:
    """Largest violation of G f <= h and lb <= f <= ub, N (0 if all hold)."""
    return float(max(0.0, (g @ qp_forces - h_vec).max(), (lb - qp_forces).max(), (qp_forces - ub).max()))


def _mpc_for(
    recording: Recording, horizon: int, solver: str | None = None, piqp_dense: bool = True
) -> ConvexMPC:
    config = dataclasses.replace(recording.mpc_config, horizon_steps=horizon)
    if solver is not None:
        config = dataclasses.replace(config, solver=solver)
    return ConvexMPC(recording.mass_kg, recording.inertia_body, config, piqp_dense=piqp_dense)


def _with_prediction(solution: MPCSolution) -> MPCSolution:
    solution.predicted_states  # noqa: B018 (made on first access: time it)
    return solution


def _time_both(fast: ConvexMPC, baseline: ConvexMPC, problems: list[RecordedProblem], repeats: int):
    """The dense path (``solve``, timed from outside; its own build/solve split) and the
    qpsolvers+piqp baseline, alternating problem by problem so both see the same machine.

    Both include the predicted states (the dense path makes them on first access, outside
    its solve_ms), so that the two do the same work."""
    total, build, solve, base_build, base_solve, base_total = [], [], [], [], [], []
    failures = base_failures = 0
    for _ in range(repeats):
        for p in problems:
            sol, elapsed = timed(lambda p=p: _with_prediction(fast.solve(p.x0, p.x_ref, p.feet, p.plan)))
            failures += not sol.ok
            total.append(elapsed)
            build.append(1e-3 * sol.build_ms)
            solve.append(1e-3 * sol.solve_ms)
            qp, t_build = timed(lambda p=p: baseline.build(p.x0, p.x_ref, p.feet, p.plan))
            base, t_solve = timed(lambda qp=qp: baseline.solve_qp(qp))
            base_failures += not base.ok
            base_build.append(t_build)
            base_solve.append(t_solve)
            base_total.append(t_build + t_solve)
    fast_stats = {"build_ms": stats_ms(build), "solve_ms": stats_ms(solve), "total_ms": stats_ms(total)}
    base_stats = {
        "build_ms": stats_ms(base_build),
        "solve_ms": stats_ms(base_solve),
        "total_ms": stats_ms(base_total),
    }
    return fast_stats, failures, base_stats, base_failures


def _force_accuracy(mpc: ConvexMPC, problems: list[RecordedProblem]) -> dict[str, Any]:
    """The dense path's forces against clarabel at 1e-12: largest entry and 2-norm differences, N."""
    if "clarabel" not in qpsolvers.available_solvers:
        return {"available": False}
    entry, norm = [], []
    for p in problems:
        if not p.plan.any():
            continue
        qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan)
        reference = _solve_with("clarabel", qp, mpc.constraints(qp.num_forces), CLARABEL_TIGHT)
        if reference is None:
            raise RuntimeError("clarabel found no reference solution for a recorded QP")
        mine = mpc.solve(p.x0, p.x_ref, p.feet, p.plan).forces[p.plan].reshape(-1)
        entry.append(float(np.abs(mine - reference).max()))
        norm.append(float(np.linalg.norm(mine - reference)))
    return {
        "max_force_diff_n": max(entry),
        "max_force_diff_2norm_n": max(norm),
        "stated_bound_2norm_n": FORCE_BOUND_N,
        "problems": len(entry),
    }


def section_mpc(ctx: BenchContext) -> dict[str, Any]:
    """Build and solve time of the MPC per iteration at horizons 10 and 16 (ms): piqp's dense
    path (the controller's) and qpsolvers+piqp from :meth:`ConvexMPC.build`, measured
    alternately in the same run, with the ratio; the dense path's force accuracy."""
    rec = ctx.recording
    out: dict[str, Any] = {}
    details: dict[str, Any] = {}
    for horizon in sorted(rec.problems):
        problems = rec.problems[horizon]
        mpc = _mpc_for(rec, horizon)
        baseline = _mpc_for(rec, horizon, piqp_dense=False)
        fast, failures, base, base_failures = _time_both(mpc, baseline, problems, ctx.repeats)
        key = f"mpc_h{horizon}"
        out[f"{key}_ms"] = fast["total_ms"]["median"]
        out[f"{key}_build_ms"] = fast["build_ms"]["median"]
        out[f"{key}_solve_ms"] = fast["solve_ms"]["median"]
        out[f"{key}_p95_ms"] = fast["total_ms"]["p95"]
        out[f"{key}_qpsolvers_ms"] = base["total_ms"]["median"]
        out[f"{key}_speedup"] = base["total_ms"]["median"] / fast["total_ms"]["median"]
        details[f"h{horizon}"] = {
            "problems": len(problems),
            "mean_stance_forces": float(np.mean([p.plan.sum() for p in problems])),
            **fast,
            "failures": failures,
        }
        if mpc.dense_solver is not None:  # a fresh MPC: its counts are this timing's
            share = mpc.dense_solver.second_solves / max(mpc.dense_solver.solves, 1)
            details[f"h{horizon}"]["second_solve_share"] = share
        details[f"h{horizon}_qpsolvers_piqp"] = {**base, "failures": base_failures}
        details[f"h{horizon}_accuracy"] = _force_accuracy(mpc, problems)
    if 10 in rec.problems:
        mpc = _mpc_for(rec, 10)
        builds, totals = [], []
        with threadpool_limits(2):
            for _ in range(ctx.repeats):
                for p in rec.problems[10]:
                    sol, elapsed = timed(lambda p=p: mpc.solve(p.x0, p.x_ref, p.feet, p.plan))
                    builds.append(1e-3 * sol.build_ms)
                    totals.append(elapsed)
        out["mpc_h10_build_ms_2threads"] = stats_ms(builds)["median"]
        details["h10"]["build_ms_2threads"] = stats_ms(builds)
        details["h10"]["total_ms_2threads"] = stats_ms(totals)
    out["mpc"] = {
        "solver": rec.mpc_config.solver,
        "path": "piqp dense (gait_env.core.mpc_dense)" if _mpc_for(rec, 10).piqp_dense else "qpsolvers",
        "baseline": "qpsolvers + piqp from ConvexMPC.build, alternating with the dense path",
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
            forces, elapsed = timed(lambda qp=qp, c=constraints: solve(qp, c))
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
        "solve_ms": stats_ms(times),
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
    mpc = _mpc_for(rec, rec.mpc_config.horizon_steps, piqp_dense=False)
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
        # The controller's path on the same built QPs: friction coordinates, one solver updated.
        dense = _mpc_for(rec, rec.mpc_config.horizon_steps, solver="piqp")
        results["piqp_dense_path"] = _compare(
            lambda qp, c: dense.solve_qp(qp).forces[qp.active].reshape(-1), qps, references, ctx.repeats
        )

    # The pinned form: every (step, foot) owns a force; swing forces are bounded to zero.
    h = rec.mpc_config.horizon_steps
    pinned_qps, build_s = [], []
    for p in problems:
        qp, elapsed = timed(lambda p=p: mpc.build(p.x0, p.x_ref, p.feet, np.ones((h, 4), dtype=bool)))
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
        results[f"{name}_pinned"]["build_ms"] = stats_ms(build_s)
    results["dropped_mean_variables"] = float(np.mean([3 * qp.num_forces for qp, _ in qps]))
    results["reference"] = "clarabel " + ", ".join(f"{k}={v:g}" for k, v in CLARABEL_TIGHT.items())
    return {"solvers": results}
