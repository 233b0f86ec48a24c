"""Where ``evaluate``'s episodes run: here or in a local pool of spawned processes
(:func:`gait_env.process_pool.run_in_order`), or on a Ray cluster (:mod:`baselines.ray_backend`).

Each worker builds its env and its policies once (:func:`build_worker`; a PPO model is loaded
in each) and runs its episodes with BLAS at one thread. Every episode depends only on its seed,
so where it runs changes no result, only the timings.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from baselines.episode_runner import EpisodeResult, run_episode
from baselines.policies import PolicySpec, make_policy
from gait_env.process_pool import run_in_order

Job = tuple[int, int]  # (policy index, seed)
Done = tuple[Job, EpisodeResult]
WorkerArgs = tuple[str, dict[str, Any], list[PolicySpec]]  # (env id, env kwargs, policies)


@dataclass
class Worker:
    """One worker's env and its policies (in the order of the specs), kept for all its episodes."""

    env: Any
    policies: list[Any]


def build_worker(env_id: str, env_kwargs: dict[str, Any], specs: list[PolicySpec]) -> Worker:
    """A fresh env of ``env_id`` and every policy of ``specs`` acting in it (a UsageError if a
    model does not load or does not fit the env)."""
    import gymnasium

    from gait_env.envs import register_envs

    register_envs()
    env = gymnasium.make(env_id, **env_kwargs)
    return Worker(env, [make_policy(spec, env) for spec in specs])


def worker_episode(worker: Worker, job: Job) -> Done:
    """The episode of ``job`` in ``worker``, BLAS at one thread (top level, so that spawned
    processes can import it)."""
    from threadpoolctl import threadpool_limits

    policy_index, seed = job
    with threadpool_limits(1):
        return job, run_episode(worker.env, worker.policies[policy_index], seed)


def run_jobs(
    jobs: list[Job],
    worker_args: WorkerArgs,
    workers: int | None,
    on_done: Callable[[Done], None],
    backend: str = "process",
    address: str | None = None,
) -> tuple[dict[Job, EpisodeResult], int]:
    """Every job's episode, ``on_done`` called as each completes; and the number of workers.

    ``backend="process"``: here (``workers`` 1) or in a pool of ``workers`` spawned processes;
    ``"ray"``: ``workers`` actors on the Ray cluster at ``address`` (None: a local one; ``workers``
    None: one actor per CPU of the cluster, the number returned).
    """
    if backend == "ray":
        from baselines.ray_backend import run_on_ray  # imports ray only when asked for

        return run_on_ray(jobs, worker_args, workers, address, on_done)
    setup = functools.partial(build_worker, *worker_args)
    return dict(run_in_order(worker_episode, jobs, workers, on_done, setup=setup)), workers
