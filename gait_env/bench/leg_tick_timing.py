"""Bench section ``leg_tick``: the leg-control tick, compiled against its numpy reference.

Per tick, on the same states: while a closed loop runs, each tick's torques are computed by
:func:`gait_env.control.leg_tick_twin.leg_torques_twin` (then clipped into ``ctrl`` as
``apply_leg_torques`` does) and by the compiled :class:`gait_env.control.leg_tick.LegTick` (clipped into
``ctrl`` too), the two in alternating order, each timed; the compiled torques drive the robot.
On a 1.0 m/s trot and a 1.5 m/s bound (whole-body map on). Then the trot's real-time factor
with each tick driving the whole loop, run by run alternating, with the ratio.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from gait_env.bench.closed_loop_timing import WHOLE_BODY_GAIT, WHOLE_BODY_SPEED_M_S, _real_time_factor
from gait_env.bench.recording import BENCH_GAIT, BENCH_SPEED_M_S, BenchContext
from gait_env.control.leg_tick_twin import apply_twin

# Ticks not timed at the start of a run: the kernel's first call loads (or compiles) it.
WARMUP_TICKS = 50


def _timed_ticks(gait: str, speed_m_s: float, duration_s: float) -> dict[str, Any]:
    """Per-tick time of the reference and the compiled torque step on one run's states, us."""
    from gait_env.control.closed_loop import ClosedLoop
    from gait_env.core.planning.reference import Command

    loop = ClosedLoop(gait, command=Command(vx=speed_m_s))
    leg_tick = loop.controller._leg_tick
    compiled = leg_tick.apply
    samples: dict[str, list[float]] = {"reference": [], "compiled": []}
    count = [0]

    def both(controller: Any, stance: np.ndarray) -> None:
        # Alternate which goes first (caches, branch predictors).
        first_ref = count[0] % 2 == 0
        for name in ("reference", "compiled") if first_ref else ("compiled", "reference"):
            start = time.perf_counter()
            (apply_twin if name == "reference" else compiled)(controller, stance)
            if count[0] >= WARMUP_TICKS:
                samples[name].append(time.perf_counter() - start)
        if not first_ref:
            compiled(controller, stance)  # the compiled tick's ctrl drives the run either way
        count[0] += 1

    leg_tick.apply = both
    for _ in range(round(duration_s / loop.leg_dt_s)):
        loop.tick()
    ref_us = 1e6 * float(np.median(samples["reference"]))
    new_us = 1e6 * float(np.median(samples["compiled"]))
    return {
        "gait": gait,
        "speed_cmd_m_s": speed_m_s,
        "duration_s": duration_s,
        "ticks_timed": len(samples["compiled"]),
        "reference_us_per_tick": ref_us,
        "compiled_us_per_tick": new_us,
        "reference_us_p95": 1e6 * float(np.percentile(samples["reference"], 95)),
        "compiled_us_p95": 1e6 * float(np.percentile(samples["compiled"], 95)),
        "speedup": ref_us / new_us,
    }


def section_leg_tick(ctx: BenchContext) -> dict[str, Any]:
    """Reference against compiled tick on the trot's and the bound's states, and the trot's
    real-time factor with each (median runs, alternating)."""
    from gait_env.bench.recording import trot_loop

    duration = ctx.closed_loop_s
    trot = _timed_ticks(BENCH_GAIT, BENCH_SPEED_M_S, duration)
    bound = _timed_ticks(WHOLE_BODY_GAIT, WHOLE_BODY_SPEED_M_S, duration)
    factors: dict[str, list[float]] = {"reference": [], "compiled": []}
    for _ in range(ctx.closed_loop_runs):
        for name in ("reference", "compiled"):
            loop = trot_loop()
            if name == "reference":
                loop.controller._leg_tick.apply = apply_twin
            factors[name].append(_real_time_factor(loop, duration))
    ref_rtf, new_rtf = float(np.median(factors["reference"])), float(np.median(factors["compiled"]))
    return {
        "leg_tick_speedup": trot["speedup"],
        "leg_tick": {
            "trot": trot,
            "bound_whole_body": bound,
            "trot_real_time_factor_reference": ref_rtf,
            "trot_real_time_factor_compiled": new_rtf,
            "trot_real_time_factors_reference": factors["reference"],
            "trot_real_time_factors_compiled": factors["compiled"],
            "runs": ctx.closed_loop_runs,
        },
    }
