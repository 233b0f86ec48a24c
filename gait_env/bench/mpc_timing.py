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
from gait_env.core.mpc.convex_mpc import SOLVER_OPTIONS, CondensedQP, ConvexMPC, MPCSolution
from gait_env.core.mpc.daqp_dense import DAQP_PRIMAL_TOL_N, DaqpDense
from gait_env.core.mpc.piqp_dense import FORCE_BOUND_N, PiqpDense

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


def _mpc_for(recording: Recording, horizon: int, solver: str | None = None, dense: bool = True) -> ConvexMPC:
    config = dataclasses.replace(recording.mpc_config, horizon_steps=horizon)
    if solver is not None:
        config = dataclasses.replace(config, solver=solver)
    return ConvexMPC(recording.mass_kg, recording.inertia_body, config, dense=dense)


def _with_prediction(solution: MPCSolution) -> MPCSolution:
    solution.predicted_states  # noqa: B018 (made on first access: time it)
    return solution


def _time_alternating(
    mpcs: dict[str, ConvexMPC], problems: list[RecordedProblem], repeats: int
) -> dict[str, dict[str, Any]]:
    """Build and solve time of each MPC on the same problems, alternating problem by problem so
    that all see the same machine: ``{name: {build_ms, solve_ms, total_ms, failures}}``.

    Timed from outside (``total_ms``), with each solution's own build/solve split. Every one
    includes the predicted states (the dense path makes them on first access, outside its
    solve_ms), so that all do the same work."""
    samples = {name: ([], [], []) for name in mpcs}
    failures = dict.fromkeys(mpcs, 0)
    for _ in range(repeats):
        for p in problems:
            for name, mpc in mpcs.items():
                sol, elapsed = timed(
                    lambda p=p, mpc=mpc: _with_prediction(mpc.solve(p.x0, p.x_ref, p.feet, p.plan))
                )
                failures[name] += not sol.ok
                build, solve, total = samples[name]
                build.append(1e-3 * sol.build_ms)
                solve.append(1e-3 * sol.solve_ms)
                total.append(elapsed)
    return {
        name: {
            "build_ms": stats_ms(build),
            "solve_ms": stats_ms(solve),
            "total_ms": stats_ms(total),
            "failures": failures[name],
        }
        for name, (build, solve, total) in samples.items()
    }


def _force_accuracy(mpc: ConvexMPC, problems: list[RecordedProblem]) -> dict[str, Any]:
    """A dense path's forces against clarabel at 1e-12: largest entry and 2-norm differences, N."""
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
        # piqp stops on a duality gap that bounds the forces; daqp ends on an exact optimum of
        # its active set, held to a primal tolerance.
        **({"stated_bound_2norm_n": FORCE_BOUND_N} if isinstance(mpc.dense_solver, PiqpDense) else {}),
        **({"primal_tol_n": DAQP_PRIMAL_TOL_N} if isinstance(mpc.dense_solver, DaqpDense) else {}),
        "problems": len(entry),
    }


def section_mpc(ctx: BenchContext) -> dict[str, Any]:
    """Build and solve time of the MPC per iteration at horizons 10 and 16 (ms): the controller's
    path (daqp's dense path, the default), piqp's dense path, and qpsolvers+piqp from
    :meth:`ConvexMPC.build`, measured alternately in the same run, with the ratios; the dense
    paths' force accuracy against clarabel."""
    rec = ctx.recording
    out: dict[str, Any] = {}
    details: dict[str, Any] = {}
    for horizon in sorted(rec.problems):
        problems = rec.problems[horizon]
        variants = {
            "controller": _mpc_for(rec, horizon),
            "piqp_dense": _mpc_for(rec, horizon, solver="piqp"),
            "qpsolvers_piqp": _mpc_for(rec, horizon, solver="piqp", dense=False),
        }
        timing = _time_alternating(variants, problems, ctx.repeats)
        fast, piqp_fast, base = timing["controller"], timing["piqp_dense"], timing["qpsolvers_piqp"]
        key = f"mpc_h{horizon}"
        out[f"{key}_ms"] = fast["total_ms"]["median"]
        out[f"{key}_build_ms"] = fast["build_ms"]["median"]
        out[f"{key}_solve_ms"] = fast["solve_ms"]["median"]
        out[f"{key}_p95_ms"] = fast["total_ms"]["p95"]
        out[f"{key}_piqp_ms"] = piqp_fast["total_ms"]["median"]
        out[f"{key}_piqp_solve_ms"] = piqp_fast["solve_ms"]["median"]
        out[f"{key}_qpsolvers_ms"] = base["total_ms"]["median"]
        out[f"{key}_speedup"] = base["total_ms"]["median"] / fast["total_ms"]["median"]
        out[f"{key}_piqp_speedup"] = base["total_ms"]["median"] / piqp_fast["total_ms"]["median"]
        details[f"h{horizon}"] = {
            "problems": len(problems),
            "mean_stance_forces": float(np.mean([p.plan.sum() for p in problems])),
            **fast,
        }
        piqp_solver = variants["piqp_dense"].dense_solver  # fresh: its counts are this timing's
        piqp_fast["second_solve_share"] = piqp_solver.second_solves / max(piqp_solver.solves, 1)
        details[f"h{horizon}_piqp_dense"] = piqp_fast
        details[f"h{horizon}_qpsolvers_piqp"] = base
        details[f"h{horizon}_accuracy"] = _force_accuracy(variants["controller"], problems)
        details[f"h{horizon}_piqp_accuracy"] = _force_accuracy(variants["piqp_dense"], problems)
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
    solver = rec.mpc_config.solver
    out["mpc"] = {
        "solver": solver,
        "path": f"{solver} dense (gait_env.core.mpc.mpc_dense)" if _mpc_for(rec, 10).dense else "qpsolvers",
        "baseline": "qpsolvers + piqp from ConvexMPC.build, alternating with the dense paths",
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
    mpc = _mpc_for(rec, rec.mpc_config.horizon_steps, dense=False)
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
    # The dense paths on the same built QPs: friction coordinates, the solver called directly
    # (daqp's is the controller's).
    for name in ("daqp", "piqp"):
        dense = _mpc_for(rec, rec.mpc_config.horizon_steps, solver=name)
        results[f"{name}_dense_path"] = _compare(
            lambda qp, c, d=dense: d.solve_qp(qp).forces[qp.active].reshape(-1), qps, references, ctx.repeats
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
