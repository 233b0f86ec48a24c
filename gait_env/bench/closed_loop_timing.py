"""Bench sections ``closed_loop`` (the real-time factor of the trot) and ``whole_body`` (what the
whole-body stance map costs a bound), see :mod:`gait_env.bench`."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from gait_env.bench.recording import BENCH_GAIT, BENCH_SPEED_M_S, BenchContext, stats_ms, trot_loop

# The whole_body section's bound: a gait that uses the map, at a speed inside its envelope.
WHOLE_BODY_GAIT = "bound"
WHOLE_BODY_SPEED_M_S = 1.5


def _real_time_factor(loop: Any, duration_s: float) -> float:
    """Simulated s per wall s of ``loop`` ticked for ``duration_s``."""
    ticks = round(duration_s / loop.leg_dt_s)
    start = time.perf_counter()
    for _ in range(ticks):
        loop.tick()
    return ticks * loop.leg_dt_s / (time.perf_counter() - start)


def _load_kernels(gait: Any, command: Any) -> None:
    """Tick a throwaway loop once, so that no timed run pays the first call of the compiled
    kernels (numba loading them from its disk cache: some 0.3 s, a third of a 10 s run)."""
    from gait_env.control.closed_loop import ClosedLoop

    ClosedLoop(gait, command=command).tick()


def section_whole_body(ctx: BenchContext) -> dict[str, Any]:
    """The bound's real-time factor with its whole-body stance map and without, alternating
    run by run in this process, and the map's cost per leg tick (median runs), ms."""
    from dataclasses import replace

    from gait_env.control.closed_loop import ClosedLoop
    from gait_env.core.controller_config import ControllerConfig
    from gait_env.core.gait.gaits import get_gait
    from gait_env.core.planning.reference import Command

    with_map = get_gait(WHOLE_BODY_GAIT)
    without_map = replace(with_map, tuning=replace(with_map.tuning, whole_body=False))
    command = Command(vx=WHOLE_BODY_SPEED_M_S)
    factors: dict[bool, list[float]] = {True: [], False: []}
    _load_kernels(with_map, command)
    for _ in range(ctx.closed_loop_runs):
        for on, gait in ((True, with_map), (False, without_map)):
            factors[on].append(_real_time_factor(ClosedLoop(gait, command=command), ctx.closed_loop_s))
    on, off = float(np.median(factors[True])), float(np.median(factors[False]))
    leg_dt_s = ControllerConfig().leg_dt_s  # the loops' own (default settings)
    return {
        "whole_body_slowdown": off / on,
        "whole_body": {
            "gait": WHOLE_BODY_GAIT,
            "speed_cmd_m_s": WHOLE_BODY_SPEED_M_S,
            "duration_s": ctx.closed_loop_s,
            "runs": ctx.closed_loop_runs,
            "real_time_factor_with_map": on,
            "real_time_factor_without_map": off,
            "map_ms_per_leg_tick": 1e3 * leg_dt_s * (1.0 / on - 1.0 / off),
            "real_time_factors_with_map": factors[True],
            "real_time_factors_without_map": factors[False],
        },
    }


def _piqp_config() -> Any:
    """The default controller settings with the MPC on piqp's dense path instead of daqp's."""
    from dataclasses import replace

    from gait_env.core.controller_config import ControllerConfig

    config = ControllerConfig()
    return replace(config, mpc=replace(config.mpc, solver="piqp"))


def section_closed_loop(ctx: BenchContext) -> dict[str, Any]:
    """Real-time factor of the trot at the bench speed (simulated s per wall s), with the
    default solver (daqp) and, alternating run by run, with piqp's dense path."""
    duration, runs = ctx.closed_loop_s, ctx.closed_loop_runs
    factors, failures, speeds, heights, mpc_ms, piqp_factors = [], 0, [], [], [], []
    piqp_config = _piqp_config()
    trot_loop().tick()  # (see _load_kernels)
    trot_loop(piqp_config).tick()
    for _ in range(runs):
        loop = trot_loop()
        robot, controller = loop.robot, loop.controller
        start_x = robot.base_pos_world()[0]
        solver = controller.config.mpc.solver  # what the timed loops run on
        factors.append(_real_time_factor(loop, duration))
        failures += controller.stats.mpc_failures
        speeds.append((robot.base_pos_world()[0] - start_x) / duration)
        heights.append(float(robot.base_pos_world()[2]))
        mpc_ms.extend(controller.stats.mpc_ms)
        piqp_factors.append(_real_time_factor(trot_loop(piqp_config), duration))
    return {
        "trot_real_time_factor": float(np.median(factors)),
        "trot_real_time_factor_piqp": float(np.median(piqp_factors)),
        "closed_loop": {
            "gait": BENCH_GAIT,
            "speed_cmd_m_s": BENCH_SPEED_M_S,
            "duration_s": duration,
            "runs": runs,
            "solver": solver,
            "solver_of_piqp_runs": piqp_config.mpc.solver,
            "real_time_factors": factors,
            "real_time_factors_piqp": piqp_factors,
            "mean_speed_m_s": speeds,
            "final_height_m": heights,
            "mpc_failures": failures,
            "mpc_ms_in_loop": stats_ms(np.asarray(mpc_ms) / 1e3),
        },
    }
