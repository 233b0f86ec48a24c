"""Where ``evaluate``'s episodes run: here or in a local pool of spawned processes
(:func:`gait_env.studies.process_pool.run_in_order`), or on a Ray cluster
(:mod:`baselines.evaluation.ray_backend`).

Each worker builds its env and its policies once
(:func:`baselines.evaluation.episode_worker.build_worker`; a PPO model is loaded
in each) and runs its episodes with BLAS at one thread. Every episode depends only on its seed,
so where it runs changes no result, only the timings.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

from baselines.evaluation.episode_runner import EpisodeResult
from baselines.evaluation.episode_worker import Done, Job, WorkerArgs, build_worker, worker_episode
from gait_env.studies.process_pool import run_in_order

__all__ = ["Done", "Job", "WorkerArgs", "build_worker", "run_jobs", "worker_episode"]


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
        from baselines.evaluation.ray_backend import run_on_ray  # imports ray only when asked for

        return run_on_ray(jobs, worker_args, workers, address, on_done)
    setup = functools.partial(build_worker, *worker_args)
    return dict(run_in_order(worker_episode, jobs, workers, on_done, setup=setup)), workers
