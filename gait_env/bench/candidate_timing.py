"""Benchmark section ``transition``: time to score every transition candidate.

The robot trots in MuJoCo at :data:`BENCH_SPEEDS_M_S` [0] (2 m/s, where the seed code
switched trot to gallop) for :data:`SETTLE_S`; if the trot does not hold there, the next
slower speed is used (the JSON says which). At that real state, at an MPC step
boundary, every grid candidate of the switch to gallop is evaluated repeatedly (one BLAS
thread) at the full and the half horizon; the section reports the median wall time of
one whole evaluation (all candidates), ms, on the controller's path
(:func:`evaluate_candidates`: the switches planned together, the QPs built in one batch)
and on its reference (:func:`evaluate_candidates_reference`: a copied scheduler and one
build per candidate), the two alternating in the same run, with the ratio.
"""

from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from threadpoolctl import threadpool_limits

from gait_env.candidate_eval import evaluate_candidates, evaluate_candidates_reference
from gait_env.closed_loop import ClosedLoop
from gait_env.controller import LocomotionController
from gait_env.core.candidates import EvalHorizon, TransitionConfig, candidate_phases
from gait_env.core.gaits import get_gait
from gait_env.core.reference import Command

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


def measure(controller: LocomotionController, horizon: EvalHorizon, repeats: int) -> tuple[float, float, int]:
    """Median ms of one evaluation of every grid candidate to gallop on the controller's path
    and on the reference path (alternating, so that both see the same machine load), and the
    candidate count."""
    target = get_gait(TO_GAIT)
    config = TransitionConfig(horizon=horizon)
    phases = candidate_phases(target, config)
    paths = (evaluate_candidates, evaluate_candidates_reference)
    times: tuple[list[float], list[float]] = ([], [])
    with threadpool_limits(1):
        for path in paths:
            path(controller, target, phases, config)  # warm-up (caches the evaluation MPC)
        for _ in range(repeats):
            for path, spent in zip(paths, times, strict=True):
                start = time.perf_counter()
                path(controller, target, phases, config)
                spent.append(time.perf_counter() - start)
    fast, reference = (1e3 * float(np.median(spent)) for spent in times)
    return fast, reference, len(phases)


def section_transition(context: BenchContext | None = None) -> dict[str, Any]:
    """``transition_full_ms``, ``transition_half_ms`` (median ms for all candidates), the same
    on the reference path (``*_reference_ms``) and the ratios (``*_speedup``),
    ``transition_candidates`` and the speed of the trot they were measured at."""
    repeats = REPEATS_QUICK if context is not None and context.quick else REPEATS
    controller, upright, speed = None, False, BENCH_SPEEDS_M_S[-1]
    for speed in BENCH_SPEEDS_M_S:
        controller, upright = trot_controller(speed)
        if upright:
            break
    load_before = os.getloadavg()[0]
    full_ms, full_reference_ms, k = measure(controller, EvalHorizon.FULL, repeats)
    half_ms, half_reference_ms, _ = measure(controller, EvalHorizon.HALF, repeats)
    return {
        "transition_full_ms": full_ms,
        "transition_half_ms": half_ms,
        "transition_full_reference_ms": full_reference_ms,
        "transition_half_reference_ms": half_reference_ms,
        "transition_full_speedup": full_reference_ms / full_ms,
        "transition_half_speedup": half_reference_ms / half_ms,
        "transition_candidates": k,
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
