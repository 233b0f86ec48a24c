"""One worker of ``evaluate``'s episodes: its env and policies, built once, and one episode a call.

Apart from :mod:`baselines.evaluation.episode_pool`, which dispatches the episodes, so that the Ray actor
(:mod:`baselines.evaluation.ray_actor`) can import it with no import cycle through the pool.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from baselines.evaluation.episode_runner import EpisodeResult, run_episode
from baselines.selection.policies import PolicySpec, make_policy

Job = tuple[int, int]  # (policy index, seed)
Done = tuple[Job, EpisodeResult]
# (env id, env kwargs, policies, the oracle's worker processes)
WorkerArgs = tuple[str, dict[str, Any], list[PolicySpec], int]


@dataclass
class Worker:
    """One worker's env and its policies (in the order of the specs), kept for all its episodes."""

    env: Any
    policies: list[Any]


def build_worker(
    env_id: str, env_kwargs: dict[str, Any], specs: list[PolicySpec], oracle_workers: int = 1
) -> Worker:
    """A fresh env of ``env_id`` and every policy of ``specs`` acting in it (a UsageError if a
    model does not load or does not fit the env); an oracle tries its candidates in
    ``oracle_workers`` processes (started at its first decision)."""
    import gymnasium

    from gait_env.envs import register_envs

    register_envs()
    env = gymnasium.make(env_id, **env_kwargs)
    return Worker(env, [make_policy(spec, env, oracle_workers) for spec in specs])


def worker_episode(worker: Worker, job: Job) -> Done:
    """The episode of ``job`` in ``worker``, BLAS at one thread (top level, so that spawned
    processes can import it)."""
    from threadpoolctl import threadpool_limits

    policy_index, seed = job
    with threadpool_limits(1):
        return job, run_episode(worker.env, worker.policies[policy_index], seed)
