"""Bench section ``closed_loop``: the real-time factor of the trot (see :mod:`gait_env.bench`)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from gait_env.bench.recording import BENCH_GAIT, BENCH_SPEED_M_S, BenchContext, stats_ms, trot_loop


def section_closed_loop(ctx: BenchContext) -> dict[str, Any]:
    """Real-time factor of the trot at the bench speed (simulated s per wall s)."""
    duration, runs = ctx.closed_loop_s, ctx.closed_loop_runs
    factors, failures, speeds, heights, mpc_ms = [], 0, [], [], []
    for _ in range(runs):
        loop = trot_loop()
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
            "mpc_ms_in_loop": stats_ms(np.asarray(mpc_ms) / 1e3),
        },
    }
