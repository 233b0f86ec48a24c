"""Benchmark section ``oracle``: the oracle's wall seconds per decision, serial and over 2 workers.

One env (``GaitTransition-v1``'s settings unless given) runs seeded episodes; at every decision
both oracles choose at the same state: the serial one (the K tries one after another here) and
one with a pool of :data:`WORKERS` processes (:mod:`baselines.selection.oracle_pool`), in alternating
order from one decision to the next so that both meet the same machine load. The env then
steps with the choice (both must choose alike, with the same costs: ``same_costs``). The pool
starts, and its workers build their envs, on an untimed first try.

Returns ``oracle_serial_s_per_decision`` and ``oracle_workers2_s_per_decision`` (medians over
the decisions, s), ``oracle_workers2_speedup`` (median over the decisions of serial / pooled,
the two timed at the same state), and ``oracle_bench``: the settings, the per-decision times,
the main process's CPU seconds per pooled decision (snapshot and pickling; its wait costs
none), and the 1-minute load average before and after (on a 2-core machine shared with other
work, the pool cannot have both cores: compare the load with ~0 of an idle machine).
"""

from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from gait_env.bench.recording import BenchContext
    from gait_env.envs.env_config import EnvConfig

WORKERS = 2
WINDOW_S = 1.0  # the oracle's default window (baselines.selection.selectors.DEFAULT_ORACLE_WINDOW_S)
DECISIONS, DECISIONS_QUICK = 16, 3
FIRST_SEED = 0


def oracle_bench(
    decisions: int = DECISIONS,
    config: EnvConfig | None = None,
    window_s: float = WINDOW_S,
    workers: int = WORKERS,
) -> dict[str, Any]:
    """Time the serial and the pooled oracle on the same ``decisions`` decisions (module doc)."""
    from threadpoolctl import threadpool_limits

    from baselines.selection.selectors import OracleSelector
    from gait_env.envs.bench_env import available_cores
    from gait_env.envs.gait_transition import GaitTransitionEnv

    env = GaitTransitionEnv(config)
    serial = OracleSelector(env, window_s=window_s)
    pooled = OracleSelector(env, window_s=window_s, workers=workers)
    load_before = os.getloadavg()[0]
    serial_s: list[float] = []
    pooled_s: list[float] = []
    pooled_cpu_s: list[float] = []
    same = True
    seeds: list[int] = []
    try:
        with threadpool_limits(1):  # as run_benchmark does; a direct call may not
            seed = FIRST_SEED
            env.reset(seed=seed)
            seeds.append(seed)
            pooled.choose()  # untimed: the pool starts and its workers build their envs
            while len(serial_s) < decisions:
                if env.pending_decision is None:  # an episode ended before any decision
                    seed += 1
                    env.reset(seed=seed)
                    seeds.append(seed)
                    continue
                order = (serial, pooled) if len(serial_s) % 2 == 0 else (pooled, serial)
                for oracle in order:
                    wall, cpu = time.perf_counter(), time.process_time()
                    oracle.choose()
                    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
                    if oracle is serial:
                        serial_s.append(wall)
                    else:
                        pooled_s.append(wall)
                        pooled_cpu_s.append(cpu)
                same = same and serial.last_costs.tobytes() == pooled.last_costs.tobytes()
                _obs, _reward, terminated, truncated, _info = env.step(int(np.argmin(serial.last_costs)))
                if terminated or truncated:
                    seed += 1
                    env.reset(seed=seed)
                    seeds.append(seed)
    finally:
        pooled.close()
        env.close()
    serial_arr, pooled_arr = np.array(serial_s), np.array(pooled_s)
    return {
        "oracle_serial_s_per_decision": float(np.median(serial_arr)),
        f"oracle_workers{workers}_s_per_decision": float(np.median(pooled_arr)),
        f"oracle_workers{workers}_speedup": float(np.median(serial_arr / pooled_arr)),
        "oracle_bench": {
            "env": "GaitTransition-v1" if config is None else "given config",
            "candidates": env.num_candidates,
            "window_s": window_s,
            "workers": workers,
            "cores": available_cores(),
            "decisions": decisions,
            "seeds": seeds,
            "same_costs": bool(same),
            "serial_s": [round(s, 3) for s in serial_s],
            "pooled_s": [round(s, 3) for s in pooled_s],
            "pooled_main_cpu_s_per_decision": float(np.median(pooled_cpu_s)),
            "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        },
    }


def section_oracle(context: BenchContext) -> dict[str, Any]:
    """The ``oracle`` section: :func:`oracle_bench` on the default env."""
    return oracle_bench(DECISIONS_QUICK if context.quick else DECISIONS)
