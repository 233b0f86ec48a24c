"""One way to run many independent, deterministic jobs: here for one worker, else in spawned processes.

The envelope and the switch table both run a picklable top-level function over a list of jobs
and want the results in the jobs' order, whatever the number of workers, with a callback as
each one completes (the command draws a progress bar with it).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import TypeVar

Job = TypeVar("Job")
Result = TypeVar("Result")


def run_in_order(
    fn: Callable[[Job], Result],
    jobs: Sequence[Job],
    workers: int,
    on_done: Callable[[Result], None] | None = None,
) -> list[Result]:
    """``[fn(job) for job in jobs]``, in ``workers`` spawned processes (1, or a single job: here).

    ``fn`` must be a top-level function, so that spawned processes can import it. ``on_done`` is
    called with each result as it completes (completion order). A failing job cancels the rest
    and its exception propagates.
    """
    results: list[Result | None] = [None] * len(jobs)
    if workers == 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            results[i] = fn(job)
            if on_done is not None:
                on_done(results[i])
        return results  # type: ignore[return-value]
    # spawn: a forked child would inherit the parent's threads (BLAS, a progress bar) and MuJoCo mid-state.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context) as pool:
        futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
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
