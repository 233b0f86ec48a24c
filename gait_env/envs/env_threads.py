"""One BLAS/OpenMP thread while the env computes, wherever the env runs.

The env's numeric work is small dense algebra (6 x 6 to ~120 x 120: the MPC's condensed QP,
the candidates' QPs, the whole-body map), for which a second BLAS thread only adds
synchronization. Worse, two vec-env workers on a 2-core machine that each start with
OpenBLAS's default of one thread per core oversubscribe the cores: OpenBLAS's threads
spin-wait after each threaded call and steal the other worker's core. The project's loops
limit BLAS with ``threadpool_limits(1)``, but a vec-env worker (SB3's ``SubprocVecEnv``
starts its workers by forkserver, with a fresh numpy at the default thread count) runs none
of that code. So the env limits itself, for the duration of each call only:

- the limit is scoped (entered and left around ``reset``, ``step`` and the other calls that
  simulate), so that constructing or stepping an env never changes the thread settings of
  the caller's process (a learner's torch or numpy keeps its own);
- the controller of the loaded thread pools is built once per env constructed (building one
  scans the loaded libraries, far dearer than entering its limit, which is small against a
  step), so that it sees the pools loaded before the env was made;
- nested calls (``step`` asks for the candidate costs) enter the limit once.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import Any, TypeVar

from threadpoolctl import ThreadpoolController

F = TypeVar("F", bound=Callable[..., Any])

_controller: ThreadpoolController | None = None
_depth = threading.local()


def _get_controller() -> ThreadpoolController:
    """The process's controller of the loaded BLAS/OpenMP pools (built on first use)."""
    global _controller
    if _controller is None:
        # Built lazily, so that it sees the libraries the env has loaded by its first call.
        _controller = ThreadpoolController()
    return _controller


def rescan_thread_pools() -> None:
    """Have the next limited call rebuild the controller, so that it sees the pools loaded
    since it was built (each env's constructor calls this: a learner may load torch, and its
    OpenMP pool, after an earlier env's first call)."""
    global _controller
    _controller = None


def one_blas_thread(method: F) -> F:
    """Decorate ``method`` to run with every BLAS/OpenMP pool of the process at one thread."""

    @functools.wraps(method)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        depth = getattr(_depth, "value", 0)
        if depth:
            return method(*args, **kwargs)
        _depth.value = 1
        try:
            with _get_controller().limit(limits=1):
                return method(*args, **kwargs)
        finally:
            _depth.value = 0

    return wrapper  # type: ignore[return-value]
