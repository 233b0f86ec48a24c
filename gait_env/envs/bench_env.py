"""Throughput of the GaitTransition env, in one process and in 2-worker vec envs, for ``gait-env bench``.

Every variant runs the same work: two env streams seeded 0 and 1, the same (seeded, uniformly
random) actions, and on an episode's end a reset that continues the env's own generator (SB3's
autoreset; gymnasium's ``AutoresetMode.SAME_STEP``). "One process" steps the two envs one
after the other in this process; the vec envs step them in two worker processes. So the
ratios compare equal work, and the observations must agree bit for bit (a hash of them).
The variants alternate over ``rounds`` rounds; figures are medians over the rounds.

``env_bench()`` returns:

- ``env_decisions_per_s``: env steps (decisions) per wall second in one process;
- ``env_sim_s_per_wall_s``: simulated seconds per wall second there (resets included);
- ``env_subproc2_decisions_per_s``, ``env_async2_decisions_per_s``: the same in SB3's
  ``SubprocVecEnv`` (its default start method, forkserver) and gymnasium's ``AsyncVectorEnv``
  with 2 workers, and ``env_subproc2_ratio``, ``env_async2_ratio`` against one process;
- ``env_sync2_ratio_bound``: the most a synchronous 2-worker vec env can reach on these steps
  even with both workers at full speed: sum(t_a + t_b) / sum(max(t_a, t_b)) over the steps'
  wall times in one process (a vec step waits for the slower worker; decisions are uneven,
  0.1 to 2 s of simulated time);
- ``env_subproc2_main_cpu_ms_per_decision``: CPU time of this (the main) process per decision
  in the ``SubprocVecEnv`` run (pickling, pipes);
- ``env_vec_same_episodes``: every variant saw the observations and rewards of one process;
- ``env_load_avg``: the machine's 1-minute load average before and after (a shared machine's
  other work lowers the vec ratios; on an idle 2-core machine it is ~0 before).
"""

from __future__ import annotations

import hashlib
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

DEFAULT_DECISIONS = 40
DEFAULT_ROUNDS = 3
N_WORKERS = 2


def _make(env_id: str) -> Callable[[], Any]:
    """A picklable env factory (for the vec envs' workers)."""

    def make():
        import gymnasium

        from gait_env.envs import register_envs

        register_envs()
        return gymnasium.make(env_id)

    return make


def _digest(digest: Any, obs: np.ndarray, rewards: np.ndarray) -> None:
    """Feed (n, obs) float32 observations and (n,) rewards (as float32, SB3's dtype) to ``digest``."""
    digest.update(np.ascontiguousarray(obs, dtype=np.float32).tobytes())
    digest.update(np.asarray(rewards, dtype=np.float32).tobytes())


def run_one_process(make: Callable[[], Any], actions: np.ndarray) -> dict[str, Any]:
    """Step n envs (seeded 0 .. n - 1) one after the other on ``actions`` (steps, n).

    Returns wall_s (the steps, resets on episode ends included, first resets not), sim_s,
    step_s (steps, n) each env's wall time per step, and the digest.
    """
    envs = [make() for _ in range(actions.shape[1])]
    digest = hashlib.sha256()
    first = [env.reset(seed=seed)[0] for seed, env in enumerate(envs)]
    _digest(digest, np.array(first), np.zeros(0))
    step_s = np.zeros(actions.shape)
    sim_s = 0.0
    for k, row in enumerate(actions):
        obs_row, reward_row = [], []
        for i, (env, action) in enumerate(zip(envs, row, strict=True)):
            start = time.perf_counter()
            obs, reward, terminated, truncated, info = env.step(int(action))
            if terminated or truncated:
                sim_s += info["time_s"]
                obs, _ = env.reset()
            step_s[k, i] = time.perf_counter() - start
            obs_row.append(obs)
            reward_row.append(reward)
        _digest(digest, np.array(obs_row), np.array(reward_row))
    sim_s += sum(env.unwrapped.robot.time for env in envs)
    for env in envs:
        env.close()
    return {"wall_s": float(step_s.sum()), "sim_s": sim_s, "step_s": step_s, "digest": digest.hexdigest()}


def run_subproc(vec: Any, actions: np.ndarray) -> dict[str, Any]:
    """Step an SB3 vec env (seeded 0, 1, ...) on ``actions``; wall_s, main_cpu_s and the digest."""
    digest = hashlib.sha256()
    vec.seed(0)
    _digest(digest, vec.reset(), np.zeros(0))
    start, cpu = time.perf_counter(), time.process_time()
    for row in actions:
        obs, rewards, _dones, _infos = vec.step(row)
        _digest(digest, obs, rewards)
    return {
        "wall_s": time.perf_counter() - start,
        "main_cpu_s": time.process_time() - cpu,
        "digest": digest.hexdigest(),
    }


def run_gymnasium(vec: Any, actions: np.ndarray) -> dict[str, Any]:
    """Step a gymnasium vector env (same-step autoreset) on ``actions``; wall_s and the digest."""
    digest = hashlib.sha256()
    obs, _ = vec.reset(seed=list(range(vec.num_envs)))
    _digest(digest, obs, np.zeros(0))
    start = time.perf_counter()
    for row in actions:
        obs, rewards, _terminated, _truncated, _infos = vec.step(row)
        _digest(digest, obs, rewards)
    return {"wall_s": time.perf_counter() - start, "digest": digest.hexdigest()}


def sync_ratio_bound(step_s: np.ndarray) -> float:
    """The best speedup of a synchronous vec env over one process on steps of these wall times.

    ``step_s`` (steps, n): each vec step lasts as long as its slowest worker.
    """
    return float(step_s.sum() / step_s.max(axis=1).sum())


def env_bench(
    decisions: int = DEFAULT_DECISIONS,
    env_id: str = "GaitTransition-v0",
    rounds: int = DEFAULT_ROUNDS,
    vec: bool = True,
) -> dict[str, Any]:
    """Decisions per second in one process and in 2-worker vec envs on the same work (module doc)."""
    import gymnasium
    from threadpoolctl import threadpool_limits

    make = _make(env_id)
    steps = max(1, decisions // N_WORKERS)
    probe = make()
    actions = np.random.default_rng(0).integers(probe.action_space.n, size=(steps, N_WORKERS))
    probe.close()
    load_before = os.getloadavg()[0]
    runners: dict[str, Callable[[], dict[str, Any]]] = {"one": lambda: run_one_process(make, actions)}
    closers: list[Callable[[], None]] = []
    if vec:
        from stable_baselines3.common.vec_env import SubprocVecEnv

        subproc = SubprocVecEnv([make] * N_WORKERS)
        closers.append(subproc.close)
        same_step = gymnasium.vector.AutoresetMode.SAME_STEP
        async_vec = gymnasium.vector.AsyncVectorEnv([make] * N_WORKERS, autoreset_mode=same_step)
        closers.append(async_vec.close)
        runners["subproc2"] = lambda: run_subproc(subproc, actions)
        runners["async2"] = lambda: run_gymnasium(async_vec, actions)
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in runners}
    try:
        # The main process at one thread too (run_benchmark does it; a direct call may not).
        with threadpool_limits(1):
            for r in range(rounds):
                order = list(runners) if r % 2 == 0 else list(runners)[::-1]
                for name in order:
                    runs[name].append(runners[name]())
    finally:
        for close in closers:
            close()
    wall = {name: float(np.median([run["wall_s"] for run in rs])) for name, rs in runs.items()}
    one = runs["one"]
    result: dict[str, Any] = {
        "env_id": env_id,
        "env_workload": {"envs": N_WORKERS, "seeds": list(range(N_WORKERS)), "decisions": 2 * steps},
        "env_rounds": rounds,
        "env_decisions_per_s": N_WORKERS * steps / wall["one"],
        "env_sim_s_per_wall_s": float(np.median([run["sim_s"] / run["wall_s"] for run in one])),
        "env_sync2_ratio_bound": float(np.median([sync_ratio_bound(run["step_s"]) for run in one])),
    }
    for name in runners:
        if name == "one":
            continue
        result[f"env_{name}_decisions_per_s"] = N_WORKERS * steps / wall[name]
        result[f"env_{name}_ratio"] = wall["one"] / wall[name]
    if vec:
        cpu = float(np.median([run["main_cpu_s"] for run in runs["subproc2"]]))
        result["env_subproc2_main_cpu_ms_per_decision"] = 1e3 * cpu / (N_WORKERS * steps)
        digests = {run["digest"] for rs in runs.values() for run in rs}
        result["env_vec_same_episodes"] = len(digests) == 1
    result["env_load_avg"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]
    return result
