"""``run_in_order``: results in job order for any number of workers, and the per-worker setup."""

from __future__ import annotations

import functools
import os

import pytest

from gait_env.studies.process_pool import run_in_order


def _square(job: int) -> int:
    return job * job


def _make_state(offset: int) -> dict[str, int]:
    """A worker's state: what the setup was given, the process it runs in, a count of its jobs."""
    return {"offset": offset, "pid": os.getpid(), "jobs": 0}


def _with_state(state: dict[str, int], job: int) -> tuple[int, int, int]:
    """(the job's value, the worker's process, how many jobs that worker's state has seen)."""
    state["jobs"] += 1
    return job + state["offset"], state["pid"], state["jobs"]


def _fail_on_three(job: int) -> int:
    if job == 3:
        raise ValueError("job 3")
    return job


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_in_job_order(workers: int) -> None:
    done: list[int] = []
    assert run_in_order(_square, list(range(6)), workers, done.append) == [0, 1, 4, 9, 16, 25]
    assert sorted(done) == [0, 1, 4, 9, 16, 25]


@pytest.mark.parametrize("workers", [1, 2])
def test_the_setup_runs_once_a_worker_and_its_state_serves_every_job(workers: int) -> None:
    results = run_in_order(_with_state, list(range(8)), workers, setup=functools.partial(_make_state, 100))
    assert [value for value, _, _ in results] == [100 + job for job in range(8)]
    by_worker: dict[int, list[int]] = {}
    for _, pid, count in results:
        by_worker.setdefault(pid, []).append(count)
    # One state a worker, built once: its counts run 1, 2, ... over all the jobs it took.
    assert all(sorted(counts) == list(range(1, len(counts) + 1)) for counts in by_worker.values())
    assert sum(len(counts) for counts in by_worker.values()) == 8
    if workers == 1:
        assert list(by_worker) == [os.getpid()]  # run here, in this process
    else:
        assert os.getpid() not in by_worker and 1 <= len(by_worker) <= workers


def test_a_failing_job_raises_its_exception() -> None:
    with pytest.raises(ValueError, match="job 3"):
        run_in_order(_fail_on_three, list(range(5)), 2)
