"""Throughput of the GaitTransition env, in one process and in vec envs, for ``gait-env bench``.

Every variant does the same work: four env streams seeded 0 to 3, the same (seeded, uniformly
random) actions, and on an episode's end a reset that continues the env's own generator (SB3's
autoreset; gymnasium's ``AutoresetMode.SAME_STEP``). "One process" steps the four envs one
after the other in this process; the 2-worker vec envs run streams 0, 1 and then 2, 3; a
4-worker ``SubprocVecEnv`` runs all four at once. So the ratios compare equal work, and each
stream's observations and rewards must agree bit for bit across variants (a digest per
stream). The variants alternate over ``rounds`` rounds; figures are medians over the rounds.

``env_bench()`` returns:

- ``env_decisions_per_s``: env steps (decisions) per wall second in one process;
- ``env_sim_s_per_wall_s``: simulated seconds per wall second there (resets included);
- ``env_subproc2_decisions_per_s``, ``env_async2_decisions_per_s``,
  ``env_subproc4_decisions_per_s``: the same in SB3's ``SubprocVecEnv`` (its default start
  method, forkserver) and gymnasium's ``AsyncVectorEnv`` with 2 workers, and in a
  ``SubprocVecEnv`` with 4; ``env_*_ratio``: each against one process;
- ``env_sync2_ratio_bound``, ``env_sync4_ratio_bound``: the most a synchronous vec env of 2
  (of 4) workers can reach on these steps on this machine's cores, with every worker at full
  speed: a vec step lasts at least as long as its slowest worker and as its work over the
  cores (:func:`sync_ratio_bound`, from the one-process step times). Decisions are uneven
  (0.05 to 2.9 s of simulated time), so with 2 workers on 2 cores one often waits for the other;
- ``env_subproc2_main_cpu_ms_per_decision``: CPU time of this (the main) process per decision
  in the 2-worker ``SubprocVecEnv`` (pickling, pipes);
- ``env_cores_used``: per variant, the CPU seconds its processes (main and workers) spent per
  wall second of stepping: near 1 for one process and near 2 for 2 workers on an idle 2-core
  machine; lower when other work shares the cores;
- ``env_round_wall_s``: per variant, the wall seconds of each round (the medians' inputs);
- ``env_vec_same_episodes``: every variant saw the one-process observations and rewards;
- ``env_load_avg``: the machine's 1-minute load average before and after (other work on a
  shared machine lowers the vec ratios; on an idle machine it is ~0 before).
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
N_STREAMS = 4


def _make(env_id: str) -> Callable[[], Any]:
    """A picklable env factory (for the vec envs' workers)."""

    def make():
        import gymnasium

        from gait_env.envs import register_envs

        register_envs()
        return gymnasium.make(env_id)

    return make


class StreamDigests:
    """One sha256 per env stream, fed (n,) observations and rewards of streams first .. first + n - 1."""

    def __init__(self) -> None:
        self.digests: dict[int, Any] = {}

    def feed(self, first: int, obs: np.ndarray, rewards: np.ndarray | None = None) -> None:
        """``obs`` (n, obs_dim) float32; ``rewards`` (n,) (compared as float32, SB3's dtype)."""
        for i, row in enumerate(np.asarray(obs, dtype=np.float32)):
            digest = self.digests.setdefault(first + i, hashlib.sha256())
            digest.update(np.ascontiguousarray(row).tobytes())
            if rewards is not None:
                digest.update(np.float32(rewards[i]).tobytes())

    def hexdigests(self) -> tuple[str, ...]:
        return tuple(self.digests[i].hexdigest() for i in sorted(self.digests))


def process_cpu_s(pids: list[int]) -> float | None:
    """User + system CPU seconds of processes ``pids`` so far (Linux /proc; None elsewhere)."""
    try:
        ticks = 0
        for pid in pids:
            with open(f"/proc/{pid}/stat") as stat:
                fields = stat.read().rsplit(")", 1)[1].split()
            ticks += int(fields[11]) + int(fields[12])  # utime, stime: fields 14, 15 of proc(5)
        return ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def worker_pids(vec: Any) -> list[int]:
    """The worker processes of an SB3 ``SubprocVecEnv`` or a gymnasium ``AsyncVectorEnv``."""
    return [process.pid for process in vec.processes]


def run_one_process(make: Callable[[], Any], actions: np.ndarray) -> dict[str, Any]:
    """Step n envs (seeded 0 .. n - 1) one after the other on ``actions`` (steps, n).

    Returns wall_s (the steps, resets on episode ends included, first resets not), sim_s,
    step_s (steps, n) each env's wall time per step, and the stream digests.
    """
    envs = [make() for _ in range(actions.shape[1])]
    digests = StreamDigests()
    digests.feed(0, np.array([env.reset(seed=seed)[0] for seed, env in enumerate(envs)]))
    step_s = np.zeros(actions.shape)
    sim_s = 0.0
    cpu = time.process_time()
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
        digests.feed(0, np.array(obs_row), np.array(reward_row))
    cpu_s = time.process_time() - cpu
    sim_s += sum(env.unwrapped.robot.time for env in envs)
    for env in envs:
        env.close()
    wall_s = float(step_s.sum())
    return {
        "wall_s": wall_s,
        "sim_s": sim_s,
        "step_s": step_s,
        "cores_used": cpu_s / wall_s,
        "digests": digests.hexdigests(),
    }


def run_subproc(vec: Any, actions: np.ndarray) -> dict[str, Any]:
    """Run the streams of ``actions`` (steps, n) through an SB3 vec env of ``vec.num_envs`` workers,
    ``num_envs`` streams at a time (seeded first .. first + num_envs - 1); wall_s (stepping only),
    main_cpu_s and the stream digests."""
    digests, wall_s, cpu_s, workers_s = StreamDigests(), 0.0, 0.0, 0.0
    for first in range(0, actions.shape[1], vec.num_envs):
        vec.seed(first)
        digests.feed(first, vec.reset())
        start, cpu, workers = time.perf_counter(), time.process_time(), process_cpu_s(worker_pids(vec))
        for row in actions[:, first : first + vec.num_envs]:
            obs, rewards, _dones, _infos = vec.step(row)
            digests.feed(first, obs, rewards)
        wall_s += time.perf_counter() - start
        cpu_s += time.process_time() - cpu
        workers_s += (process_cpu_s(worker_pids(vec)) or 0.0) - (workers or 0.0)
    return {
        "wall_s": wall_s,
        "main_cpu_s": cpu_s,
        "cores_used": (cpu_s + workers_s) / wall_s,
        "digests": digests.hexdigests(),
    }


def run_gymnasium(vec: Any, actions: np.ndarray) -> dict[str, Any]:
    """:func:`run_subproc` for a gymnasium vector env (same-step autoreset); wall_s and digests."""
    digests, wall_s, cpu_s = StreamDigests(), 0.0, 0.0
    for first in range(0, actions.shape[1], vec.num_envs):
        obs, _ = vec.reset(seed=list(range(first, first + vec.num_envs)))
        digests.feed(first, obs)
        start, cpu, workers = time.perf_counter(), time.process_time(), process_cpu_s(worker_pids(vec))
        for row in actions[:, first : first + vec.num_envs]:
            obs, rewards, _terminated, _truncated, _infos = vec.step(row)
            digests.feed(first, obs, rewards)
        wall_s += time.perf_counter() - start
        cpu_s += time.process_time() - cpu + (process_cpu_s(worker_pids(vec)) or 0.0) - (workers or 0.0)
    return {"wall_s": wall_s, "cores_used": cpu_s / wall_s, "digests": digests.hexdigests()}


def sync_ratio_bound(step_s: np.ndarray, workers: int, cores: int) -> float:
    """The best speedup over one process of a synchronous vec env of ``workers`` workers on
    ``cores`` cores, for steps of these wall times.

    ``step_s`` (steps, n), n a multiple of ``workers``: the streams run ``workers`` at a time.
    One vec step of a group lasts at least its slowest worker's step and its work over
    min(workers, cores) cores (the least makespan of preemptive scheduling, McNaughton's).
    """
    used = min(workers, cores)
    span = 0.0
    for first in range(0, step_s.shape[1], workers):
        group = step_s[:, first : first + workers]
        span += float(np.maximum(group.sum(axis=1) / used, group.max(axis=1)).sum())
    return float(step_s.sum() / span)


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity; os.cpu_count() where there is none)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def env_bench(
    decisions: int = DEFAULT_DECISIONS,
    env_id: str = "GaitTransition-v1",
    rounds: int = DEFAULT_ROUNDS,
    vec: bool = True,
) -> dict[str, Any]:
    """Decisions per second in one process and in vec envs on the same work (module doc)."""
    import gymnasium
    from threadpoolctl import threadpool_limits

    make = _make(env_id)
    steps = max(1, decisions // N_STREAMS)
    probe = make()
    actions = np.random.default_rng(0).integers(probe.action_space.n, size=(steps, N_STREAMS))
    probe.close()
    load_before = os.getloadavg()[0]
    runners: dict[str, Callable[[], dict[str, Any]]] = {"one": lambda: run_one_process(make, actions)}
    closers: list[Callable[[], None]] = []
    if vec:
        from stable_baselines3.common.vec_env import SubprocVecEnv

        subproc2 = SubprocVecEnv([make] * 2)
        closers.append(subproc2.close)
        same_step = gymnasium.vector.AutoresetMode.SAME_STEP
        async2 = gymnasium.vector.AsyncVectorEnv([make] * 2, autoreset_mode=same_step)
        closers.append(async2.close)
        subproc4 = SubprocVecEnv([make] * 4)
        closers.append(subproc4.close)
        runners["subproc2"] = lambda: run_subproc(subproc2, actions)
        runners["async2"] = lambda: run_gymnasium(async2, actions)
        runners["subproc4"] = lambda: run_subproc(subproc4, actions)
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
    total = N_STREAMS * steps
    wall = {name: float(np.median([run["wall_s"] for run in rs])) for name, rs in runs.items()}
    one = runs["one"]
    cores = available_cores()
    result: dict[str, Any] = {
        "env_id": env_id,
        "env_workload": {"streams": N_STREAMS, "seeds": list(range(N_STREAMS)), "decisions": total},
        "env_rounds": rounds,
        "env_cores": cores,
        "env_decisions_per_s": total / wall["one"],
        "env_sim_s_per_wall_s": float(np.median([run["sim_s"] / run["wall_s"] for run in one])),
        "env_sync2_ratio_bound": float(np.median([sync_ratio_bound(run["step_s"], 2, cores) for run in one])),
        "env_sync4_ratio_bound": float(np.median([sync_ratio_bound(run["step_s"], 4, cores) for run in one])),
    }
    for name in runners:
        if name != "one":
            result[f"env_{name}_decisions_per_s"] = total / wall[name]
            result[f"env_{name}_ratio"] = wall["one"] / wall[name]
    if vec:
        cpu = float(np.median([run["main_cpu_s"] for run in runs["subproc2"]]))
        result["env_subproc2_main_cpu_ms_per_decision"] = 1e3 * cpu / total
        result["env_vec_same_episodes"] = len({run["digests"] for rs in runs.values() for run in rs}) == 1
    result["env_cores_used"] = {
        name: round(float(np.median([r["cores_used"] for r in rs])), 3) for name, rs in runs.items()
    }
    result["env_round_wall_s"] = {name: [round(r["wall_s"], 2) for r in rs] for name, rs in runs.items()}
    result["env_load_avg"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]
    return result
