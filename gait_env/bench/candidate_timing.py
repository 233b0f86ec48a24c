"""Benchmark section ``transition``: time to score every switch candidate.

The robot trots in MuJoCo at :data:`BENCH_SPEEDS_M_S` [0] (2 m/s, where the paper's code
switched trot to gallop) for :data:`SETTLE_S`; if the trot does not hold there, the next
slower speed is used (the JSON says which). At that real state, at an MPC step
boundary, every grid candidate of the switch to gallop is evaluated repeatedly (one BLAS
thread) at the full and the half horizon; the section reports the median wall time of
one whole evaluation (all candidates), ms, on the controller's path
(:func:`evaluate_candidates`: the switches planned together, the QPs built in one batch)
and on its reference (:func:`evaluate_candidates_twin`: a copied scheduler and one
build per candidate), the two alternating in the same run, with the ratio; also their thread
CPU times (the machine is shared: what other work takes shows in the wall time only) and the
time of the fast path's QP solves alone.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from threadpoolctl import threadpool_limits

from gait_env.control.candidate_eval import (
    coming_reference,
    evaluate_candidates,
    evaluate_candidates_twin,
    evaluation_mpc,
    plan_switches,
)
from gait_env.control.closed_loop import ClosedLoop
from gait_env.control.controller import LocomotionController
from gait_env.core.gait.gaits import Gait, get_gait
from gait_env.core.mpc import mpc_dense
from gait_env.core.mpc.mpc_dense_batch import plan_problems
from gait_env.core.planning.candidates import EvalHorizon, SwitchConfig, candidate_phases, horizon_steps
from gait_env.core.planning.reference import Command

if TYPE_CHECKING:
    from gait_env.bench.recording import BenchContext

BENCH_SPEEDS_M_S: tuple[float, ...] = (2.0, 1.5, 1.0)
FROM_GAIT, TO_GAIT = "trot", "gallop"
SETTLE_S = 3.0
REPEATS, REPEATS_QUICK = 100, 20


def trot_controller(speed_m_s: float, settle_s: float = SETTLE_S) -> tuple[LocomotionController, bool]:
    """A controller trotting at ``speed_m_s`` for ``settle_s`` (ended on an MPC step boundary),
    and whether the robot is still up."""
    loop = ClosedLoop(FROM_GAIT, command=Command(vx=speed_m_s))
    every = loop.mpc_every_ticks
    ticks = int(np.ceil(settle_s / loop.leg_dt_s / every)) * every
    with threadpool_limits(1):
        for _ in range(ticks):
            loop.tick()
    return loop.controller, loop.fall_check() is None


@dataclass
class Timing:
    """Medians over the repeats, ms: wall and thread CPU time of one whole evaluation on the
    controller's path (``fast``) and the reference path, and of the candidates' QP solves alone."""

    fast_ms: float
    reference_ms: float
    fast_cpu_ms: float
    reference_cpu_ms: float
    solves_ms: float
    solves_cpu_ms: float
    candidates: int


def measure(controller: LocomotionController, horizon: EvalHorizon, repeats: int) -> Timing:
    """Time one evaluation of every grid candidate to gallop on the controller's path and on the
    reference path, alternating (so that both see the same machine load), then the candidates'
    QPs' solves alone (the MPC's cost solver; the QPs built once). The CPU times leave out what the machine's
    other work takes from the wall time."""
    target = get_gait(TO_GAIT)
    config = SwitchConfig(horizon=horizon)
    phases = candidate_phases(target, config)
    paths = (evaluate_candidates, evaluate_candidates_twin)
    wall: tuple[list[float], list[float]] = ([], [])
    cpu: tuple[list[float], list[float]] = ([], [])
    steps = horizon_steps(target, controller.config.mpc.dt_s, horizon)
    with threadpool_limits(1):
        for path in paths:
            path(controller, target, phases, config)  # warm-up (caches the evaluation MPC)
        for _ in range(repeats):
            for path, spent, spent_cpu in zip(paths, wall, cpu, strict=True):
                start, start_cpu = time.perf_counter(), time.thread_time()
                path(controller, target, phases, config)
                spent.append(time.perf_counter() - start)
                spent_cpu.append(time.thread_time() - start_cpu)
        solves, solves_cpu = _time_solves(controller, target, phases, steps, repeats)
    fast, reference, fast_cpu, reference_cpu = (1e3 * float(np.median(t)) for t in (*wall, *cpu))
    return Timing(fast, reference, fast_cpu, reference_cpu, solves, solves_cpu, len(phases))


def _time_solves(
    controller: LocomotionController, target: Gait, phases: np.ndarray, steps: int, repeats: int
) -> tuple[float, float]:
    """Median wall and CPU ms of the K candidates' solves (the MPC's cost solver), their QPs built once."""
    mpc = evaluation_mpc(controller, steps)
    x_ref, ref_vel, ref_yaw_rate = coming_reference(controller, steps)
    terms = mpc_dense.step_terms(mpc.horizon_tables(steps), controller.measured_state(), x_ref)
    plans, feet = plan_switches(controller, target, phases, steps, ref_vel, ref_yaw_rate)
    problems = [p for p in plan_problems(terms, feet, plans) if p.num_forces > 0]
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.thread_time()
        for problem in problems:
            mpc.cost_solver.solve(problem.hessian, problem.gradient)
        wall.append(time.perf_counter() - start)
        cpu.append(time.thread_time() - start_cpu)
    return 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu))


def section_transition(context: BenchContext | None = None) -> dict[str, Any]:
    """``transition_full_ms``, ``transition_half_ms`` (median wall ms for all candidates), the
    same on the reference path (``*_reference_ms``), the ratios (``*_speedup``), the thread CPU
    times (``*_cpu_ms``, ``*_reference_cpu_ms``), the QP solves alone (``*_solves_ms``,
    ``*_solves_cpu_ms``),
    ``transition_candidates`` and the speed of the trot they were measured at."""
    repeats = REPEATS_QUICK if context is not None and context.quick else REPEATS
    controller, upright, speed = None, False, BENCH_SPEEDS_M_S[-1]
    for speed in BENCH_SPEEDS_M_S:
        controller, upright = trot_controller(speed)
        if upright:
            break
    load_before = os.getloadavg()[0]
    out: dict[str, Any] = {}
    for horizon in (EvalHorizon.FULL, EvalHorizon.HALF):
        timing = measure(controller, horizon, repeats)
        key = f"transition_{horizon.value}"
        out[f"{key}_ms"] = timing.fast_ms
        out[f"{key}_reference_ms"] = timing.reference_ms
        out[f"{key}_speedup"] = timing.reference_ms / timing.fast_ms
        out[f"{key}_cpu_ms"] = timing.fast_cpu_ms
        out[f"{key}_reference_cpu_ms"] = timing.reference_cpu_ms
        out[f"{key}_solves_ms"] = timing.solves_ms
        out[f"{key}_solves_cpu_ms"] = timing.solves_cpu_ms
    return {
        **out,
        "transition_candidates": timing.candidates,
        "transition_bench": {
            "from": FROM_GAIT,
            "to": TO_GAIT,
            "trot_speed_m_s": speed,
            "upright": upright,
            "repeats": repeats,
            "solver": controller.config.mpc.solver,
            # The machine's 1-minute load average before and after the timing (2 cores here).
            "load_average": [load_before, os.getloadavg()[0]],
        },
    }
