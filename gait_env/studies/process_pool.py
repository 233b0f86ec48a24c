"""One way to run many independent, deterministic jobs: here for one worker, else in spawned processes.

The envelope, the switch table and ``evaluate`` all run a picklable top-level function over a
list of jobs and want the results in the jobs' order, whatever the number of workers, with a
callback as each one completes (the command draws a progress bar with it). ``evaluate`` also
needs a per-worker setup: each worker builds its env and policies once and keeps them for all
its episodes.
"""

from __future__ import annotations

import functools
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, TypeVar

Job = TypeVar("Job")
Result = TypeVar("Result")

# What this spawned worker's setup built, passed to every job it runs (see run_in_order).
_WORKER_STATE: dict[str, Any] = {}


def _start_worker(setup: Callable[[], Any]) -> None:
    """A spawned worker's initializer: build its state once, before its first job."""
    _WORKER_STATE["state"] = setup()


def _with_worker_state(fn: Callable[[Any, Job], Result], job: Job) -> Result:
    """``fn(state, job)`` with the state this worker's setup built."""
    return fn(_WORKER_STATE["state"], job)


def run_in_order(
    fn: Callable[..., Result],
    jobs: Sequence[Job],
    workers: int,
    on_done: Callable[[Result], None] | None = None,
    setup: Callable[[], Any] | None = None,
) -> list[Result]:
    """``[fn(job) for job in jobs]``, in ``workers`` spawned processes (1, or a single job: here).

    ``fn`` must be a top-level function, so that spawned processes can import it. ``on_done`` is
    called with each result as it completes (completion order). A failing job cancels the rest
    and its exception propagates.

    ``setup``, if given, builds what every job of a worker shares (an env, a loaded model): it
    is called once in each worker process, before that worker's first job, and the jobs run as
    ``fn(state, job)`` with what it returned. Run here, it is called once, here. In a pool it
    must pickle: a top-level function, or a ``functools.partial`` of one.
    """
    results: list[Result | None] = [None] * len(jobs)
    if workers == 1 or len(jobs) <= 1:
        call = fn if setup is None else functools.partial(fn, setup())
        for i, job in enumerate(jobs):
            results[i] = call(job)
            if on_done is not None:
                on_done(results[i])
        return results  # type: ignore[return-value]
    # spawn: a forked child would inherit the parent's threads (BLAS, a progress bar) and MuJoCo mid-state.
    context = multiprocessing.get_context("spawn")
    start = {} if setup is None else {"initializer": _start_worker, "initargs": (setup,)}
    task, first = (fn, ()) if setup is None else (_with_worker_state, (fn,))
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context, **start) as pool:
        futures = {pool.submit(task, *first, job): i for i, job in enumerate(jobs)}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    results[futures[future]] = future.result()
                    if on_done is not None:
                        on_done(results[futures[future]])
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results  # type: ignore[return-value]
