"""The oracle's tries of one decision, spread over a pool of spawned worker processes.

Each worker builds a :class:`~gait_env.envs.gait_transition.GaitTransitionEnv` once, from the
config of the env the oracle acts in, and keeps it. At each decision the parent sends every
try a :class:`~gait_env.envs.portable_snapshot.PortableSnapshot` of its env (~16 kB, pickled
once per decision) and one candidate index; a worker loads a snapshot once per decision (a
try restores the env exactly after itself, so the next try of the same decision starts from
it again) and returns ``env.rollout_cost(k, window_s)``. The tries are handed out one at a
time, so that a worker whose try ended early (a fall) takes the next one.

The costs are the serial oracle's to the bit: the same snapshot, the same code, one BLAS
thread in every worker as in the env's own calls (``tests/test_oracle_pool.py``).

Processes start by ``spawn`` (as :mod:`gait_env.studies.process_pool`'s: a forked child would inherit
the parent's threads and MuJoCo mid-state). :meth:`OraclePool.close` (or ``with``) shuts them
down; so does the pool's garbage collection and the exit of its process (a worker process
of ``evaluate --workers N`` included). A worker that dies
(killed, out of memory) breaks the pool: the call raises :class:`OracleWorkerError` and the
pool is closed.
"""

from __future__ import annotations

import itertools
import multiprocessing
import pickle
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import util
from typing import Any

import numpy as np

from gait_env.envs.env_config import EnvConfig
from gait_env.envs.portable_snapshot import PortableSnapshot, import_snapshot


class OracleWorkerError(RuntimeError):
    """A worker process of the oracle's pool died; the pool is closed."""


class OraclePool:
    """``workers`` spawned processes, each with an env of ``config``, that try candidates.

    Args:
        config: the env's settings (the attached env's ``config``: every override applied).
        workers: processes (at least 2; one is the serial oracle, which needs no pool).
    """

    def __init__(self, config: EnvConfig, workers: int) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 2:
            raise ValueError(f"an oracle pool needs at least 2 workers, got {workers!r}")
        self.config = config
        self.workers = workers
        self._decisions = itertools.count()  # one token per decision: a worker loads each once
        self._executor: ProcessPoolExecutor | None = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_worker,
            initargs=(config,),
        )
        # Shut the processes down if the pool is dropped without close(), and at the exit of the
        # process that holds it. multiprocessing's Finalize, not weakref.finalize: a process that
        # is itself a pool worker (an oracle inside an `evaluate --workers N` worker, kept there
        # for all its episodes) ends in multiprocessing's exit function, which runs such
        # finalizers (highest priority first), then joins every child process, and runs no
        # atexit hook. Priority 20: before the call queue's own finalizer (10) stops the thread
        # that would carry the shutdown to the workers; otherwise the exit waits forever.
        self._finalizer = util.Finalize(self, _shutdown, args=(self._executor,), exitpriority=20)

    @property
    def closed(self) -> bool:
        return self._executor is None

    def rollout_costs(
        self, snapshot: PortableSnapshot, actions: Sequence[int], window_s: float | None
    ) -> np.ndarray:
        """(len(actions),) ``env.rollout_cost(k, window_s)`` of each action k from ``snapshot``, in order."""
        if self._executor is None:
            raise OracleWorkerError("the oracle's pool is closed")
        token, payload = next(self._decisions), pickle.dumps(snapshot, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            futures = [self._executor.submit(_try, token, payload, int(k), window_s) for k in actions]
            return np.array([future.result() for future in futures], dtype=float)
        except BrokenProcessPool as exc:
            self.close()
            raise OracleWorkerError(
                f"a worker process of the oracle's pool ({self.workers} workers) died while trying "
                f"candidates ({exc}); the pool is closed: make a new selector, or use workers=1 "
                "to try them in this process"
            ) from exc

    def close(self) -> None:
        """Shut the worker processes down (waits for them; safe to call twice)."""
        if self._executor is not None:
            self._executor = None
            self._finalizer()  # runs _shutdown once, and unregisters it

    def __enter__(self) -> OraclePool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _shutdown(executor: ProcessPoolExecutor) -> None:
    executor.shutdown(wait=True, cancel_futures=True)


# ---- in a worker process ---------------------------------------------------------------------
# This worker's env, the MjData its snapshots load into, and the decision it holds.
_WORKER: dict[str, Any] = {}


def _start_worker(config: EnvConfig) -> None:
    """A worker's initializer: one BLAS thread for good, and the env built once."""
    import mujoco
    from threadpoolctl import threadpool_limits

    from gait_env.envs.gait_transition import GaitTransitionEnv

    # The worker is ours alone: limit its BLAS/OpenMP pools for its lifetime (the env limits
    # its own calls anyway; this also covers the snapshot's loading). Kept referenced so that
    # the limit is never undone.
    _WORKER["threads"] = threadpool_limits(1)
    env = GaitTransitionEnv(config)
    _WORKER.update(env=env, scratch=mujoco.MjData(env.robot.model), token=None)


def _try(token: int, payload: bytes, action: int, window_s: float | None) -> float:
    """The realized cost of ``action`` from the snapshot of decision ``token`` (loaded if new)."""
    env = _WORKER["env"]
    if _WORKER["token"] != token:
        _WORKER["token"] = None  # a failed load must not count as loaded
        env.restore(import_snapshot(pickle.loads(payload), env.robot, _WORKER["scratch"]))
        _WORKER["token"] = token
    return env.rollout_cost(action, window_s)
