"""Throughput of the GaitTransition env, for ``gait-env bench``.

``env_bench()`` measures, with BLAS limited to one thread:

- ``env_decisions_per_s``: env steps (decisions) per wall second in one process;
- ``env_sim_s_per_wall_s``: simulated seconds per wall second in that run (resets included);
- ``env_subproc2_decisions_per_s``: decisions per wall second of two envs in an SB3
  ``SubprocVecEnv`` (both processes stepping together).

The policy is uniformly random (seeded), on the registered ``GaitTransition-v0``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

DEFAULT_DECISIONS = 40


def _make(env_id: str):
    def make():
        import gymnasium

        from gait_env.envs import register_envs

        register_envs()
        return gymnasium.make(env_id)

    return make


def env_bench(
    decisions: int = DEFAULT_DECISIONS, env_id: str = "GaitTransition-v0", subproc: bool = True
) -> dict[str, Any]:
    """Decisions per second (one process, two in a SubprocVecEnv) and simulated s per wall s."""
    from threadpoolctl import threadpool_limits

    rng = np.random.default_rng(0)
    with threadpool_limits(1):
        env = _make(env_id)()
        seed = 0
        start = time.perf_counter()
        sim_s = 0.0
        env.reset(seed=seed)
        for _ in range(decisions):
            _, _, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
            if terminated or truncated:
                sim_s += info["time_s"]
                seed += 1
                env.reset(seed=seed)
        wall_s = time.perf_counter() - start
        sim_s += env.unwrapped.robot.time
        env.close()
    result: dict[str, Any] = {
        "env_id": env_id,
        "env_decisions_per_s": decisions / wall_s,
        "env_sim_s_per_wall_s": sim_s / wall_s,
    }
    if subproc:
        from stable_baselines3.common.vec_env import SubprocVecEnv

        vec = SubprocVecEnv([_make(env_id), _make(env_id)])
        try:
            vec.seed(0)
            vec.reset()
            steps = max(1, decisions // 2)
            start = time.perf_counter()
            for _ in range(steps):
                vec.step(rng.integers(vec.action_space.n, size=2))
            result["env_subproc2_decisions_per_s"] = 2 * steps / (time.perf_counter() - start)
        finally:
            vec.close()
    return result
