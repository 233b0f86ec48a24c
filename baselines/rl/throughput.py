"""Decisions per second of a training run: the default number of envs and the rate's accounting.

- :func:`default_n_envs`: the number of training envs that measured fastest on a 2-core machine
  (:data:`ENVS_PER_CORE` per core, for the lockstep and the asynchronous collector);
- :func:`single_process_rate`: decisions per second of one env stepping alone in this process
  (the figure a training run's vec env is measured against);
- :class:`VecStepTimer`: a transparent ``VecEnvWrapper`` that adds up the wall time spent in the
  vec env's steps (the workers simulating, plus pickling and pipes);
- :class:`DecisionRateCallback`: after every rollout, logs ``time/decisions_per_s`` (decisions
  over the run's wall time so far, updates included) and ``time/env_decisions_per_s``
  (decisions over the time inside the env steps) to SB3's logger, so that they appear in the
  progress table, and keeps both for the run's summary.
"""

from __future__ import annotations

import os
import time
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity; os.cpu_count() where there is none)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


# Training envs per core by default, per collector. A decision lasts 0.05 to 2.9 s of simulated
# time (and an episode's end adds a reset), so a synchronous vec env waits for its slowest worker.
# Measured on this 2-core machine with random actions (40 s per variant, env steps only): one
# process 18.4 decisions/s, lockstep SubprocVecEnv with 4 envs 30.8 (1.67x), 8 envs 30.8, 12 envs
# 29.9: two per core fill most of its idle time, more gain nothing. The asynchronous collector
# (baselines.rl.async_rollouts: each worker steps its own envs a whole rollout) waits only at the
# rollout's end: python -m baselines.rl.rollout_bench --seconds 25 --rounds 3 (medians of the rounds,
# untrained policy): one env 14.5 decisions/s, lockstep 4 envs 1.40x, async 2 workers x 1 env
# 1.86x, 2 x 2 envs 1.65x. So one env per core there.
ENVS_PER_CORE: dict[str, int] = {"lockstep": 2, "async": 1}


def default_n_envs(collector: str = "lockstep") -> int:
    """``ENVS_PER_CORE[collector]`` training envs per available core (at most 64, the bound)."""
    return max(1, min(ENVS_PER_CORE[collector] * available_cores(), 64))


def single_process_rate(env: Any, seconds: float, seed: int) -> float:
    """Decisions per second of ``env`` stepping alone here for ``seconds`` with uniformly random
    actions (seeded ``seed``), an episode's end followed by a reset from the env's own generator
    (as SB3's vec envs do); the env is closed afterwards."""
    import numpy as np

    rng = np.random.default_rng(seed)
    try:
        env.reset(seed=seed)
        decisions = 0
        start = time.perf_counter()
        while time.perf_counter() - start < seconds:
            _, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
            decisions += 1
            if terminated or truncated:
                env.reset()
        return decisions / (time.perf_counter() - start)
    finally:
        env.close()


class VecStepTimer(VecEnvWrapper):
    """Counts the wall seconds spent in ``step_async`` + ``step_wait`` (``step_s``) and the
    decisions stepped (``decisions``: steps x ``num_envs``); changes nothing it passes on."""

    def __init__(self, venv: Any) -> None:
        super().__init__(venv)
        self.step_s = 0.0
        self.decisions = 0
        self._start = 0.0

    def reset(self) -> Any:
        return self.venv.reset()

    def step_async(self, actions: Any) -> None:
        self._start = time.perf_counter()
        self.venv.step_async(actions)

    def step_wait(self) -> Any:
        result = self.venv.step_wait()
        self.step_s += time.perf_counter() - self._start
        self.decisions += self.num_envs
        return result


class DecisionRateCallback(BaseCallback):
    """Logs the run's decisions per second after every rollout (see the module docstring).

    Args:
        timer: the :class:`VecStepTimer` in the training env's wrapper stack.
    """

    def __init__(self, timer: VecStepTimer) -> None:
        super().__init__()
        self.timer = timer
        self._start = 0.0
        self._first_timestep = 0

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()
        self._first_timestep = self.num_timesteps

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        # Recorded here, before PPO dumps its logs for this iteration: the same table shows them.
        rates = self.rates()
        self.logger.record("time/decisions_per_s", round(rates["decisions_per_s"], 2))
        self.logger.record("time/env_decisions_per_s", round(rates["env_decisions_per_s"], 2))

    def rates(self) -> dict[str, float]:
        """decisions_per_s (run wall time so far) and env_decisions_per_s (time in env steps)."""
        elapsed = time.perf_counter() - self._start
        done = self.num_timesteps - self._first_timestep
        return {
            "decisions_per_s": done / elapsed if elapsed > 0 else 0.0,
            "env_decisions_per_s": self.timer.decisions / self.timer.step_s if self.timer.step_s > 0 else 0.0,
        }
