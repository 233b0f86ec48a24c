"""``evaluate``'s episodes on a Ray cluster: one actor per worker, each holding its env and policies.

Each actor (:class:`baselines.evaluation.ray_actor.EpisodeActor`, one CPU) checks that its node has the
driver's gait_env, builds its worker once (:func:`baselines.evaluation.episode_worker.build_worker`: the env,
and every policy, a PPO model loaded in each) and then runs one episode per call, BLAS at one
thread. With no address, a local Ray is started (with ``workers`` CPUs) and shut down after;
with one, the cluster there is joined (and left after). Ray is imported only here; the address
check and the Ray session are shared with ``train --backend ray`` (:mod:`baselines.rl.ray_training`).
"""

from __future__ import annotations

import contextlib
import pickle
import socket
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from baselines.evaluation import ray_actor
from gait_env.errors import UsageError

if TYPE_CHECKING:  # annotations only, no import at run time
    from baselines.evaluation.episode_worker import Done, EpisodeResult, Job, WorkerArgs

# How long the address check waits for a TCP connection, s. A head on the same network answers in
# milliseconds; ray.init itself, pointed at a port nobody listens on, retries for many minutes.
CONNECT_TIMEOUT_S = 5.0
RAY_CLIENT_PREFIX = "ray://"


def parse_address(address: str) -> tuple[str, int] | None:
    """(host, port) of ``HOST:PORT`` or ``ray://HOST:PORT``; None for ``auto`` (Ray finds a
    cluster started on this machine). A UsageError for anything else."""
    if address == "auto":
        return None
    hostport = address.removeprefix(RAY_CLIENT_PREFIX)
    host, sep, port = hostport.rpartition(":")
    host = host.strip("[]")  # an IPv6 literal, [::1]:6379
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        expected = "HOST:PORT (e.g. HEAD:6379), ray://HOST:PORT or auto"
        raise UsageError(f"--address {address}: expected {expected}")
    return host, int(port)


def check_address(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """A UsageError naming ``address`` unless something accepts a TCP connection there.

    Ray's own connect, pointed at a closed port, logs a warning every few seconds and gives up
    only after many minutes; here the connect waits at most ``timeout_s``, after the host name's
    lookup, which that bound does not cover (a slow DNS server can take longer). (It cannot tell a
    Ray head from another server on that port.)
    """
    hostport = parse_address(address)
    if hostport is None:
        return
    try:
        with socket.create_connection(hostport, timeout=timeout_s):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__  # a timeout has no strerror
        raise UsageError(f"--address {address}: no Ray cluster answers there ({reason})") from None


def import_ray() -> Any:
    """The ``ray`` module; a UsageError saying how to install it if it is missing."""
    try:
        import ray
    except ImportError:
        raise UsageError("--backend ray needs ray: pip install gait_env[ray]") from None
    return ray


@contextlib.contextmanager
def ray_session(address: str | None, num_cpus: int | None, log_to_driver: bool = False) -> Iterator[Any]:
    """``ray`` for the block. A Ray already initialized in this process is used as it is (and left
    running); otherwise the cluster at ``address`` is joined, or with None a local Ray of
    ``num_cpus`` CPUs (None: Ray's count) is started, and shut down after. ``log_to_driver``: the
    workers' output printed here. ``address`` is not checked here (:func:`check_address`)."""
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        local = {} if address is not None or num_cpus is None else {"num_cpus": num_cpus}
        # "local": a new Ray here. With None, ray.init joins a cluster that `ray start` left on this
        # machine (or fails on its stale address file), and then refuses num_cpus.
        try:
            ray.init(
                address=address or "local", include_dashboard=False, log_to_driver=log_to_driver, **local
            )
        except ConnectionError as exc:  # address "auto" with no cluster on this machine
            raise UsageError(f"--address {address}: {exc}") from None
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def run_on_ray(
    jobs: list[Job],
    worker_args: WorkerArgs,
    workers: int | None,
    address: str | None,
    on_done: Callable[[Done], None],
) -> tuple[dict[Job, EpisodeResult], int]:
    """Every job's episode on ``workers`` actors (None: one per CPU of the cluster), ``on_done``
    called as each completes; and that number of actors. Ray as :func:`ray_session` gives it
    (a local one of ``workers`` CPUs if none runs and ``address`` is None). A UsageError if an
    actor's node lacks this gait_env. ``address`` is not checked here: the caller does
    (:func:`check_address`, as :func:`baselines.evaluation.evaluate.evaluate` does before it
    builds any env)."""
    with ray_session(address, workers) as ray:
        from ray.util import ActorPool

        cpus = int(ray.cluster_resources().get("CPU", 0))
        actors_n = workers if workers is not None else max(1, cpus)
        if actors_n > cpus:
            # Each actor holds one CPU for the whole run: the ones beyond the cluster's CPUs would
            # never start, and the episodes queued on them would wait forever.
            if workers is None:
                raise UsageError(f"the Ray cluster has {cpus} CPUs: no actor can run there")
            raise UsageError(f"--workers {actors_n}: the Ray cluster has {cpus} CPUs")
        # By value: a node without this gait_env can still load the actor, and say so (ray_actor).
        ray.cloudpickle.register_pickle_by_value(ray_actor)
        runner = ray.remote(num_cpus=1)(ray_actor.EpisodeActor)
        driver_code = ray_actor.code_fingerprint()
        # As bytes: the policy specs (baselines') are pickled by reference, and would fail to
        # unpickle on a node without gait_env before the actor could say so; it unpickles them
        # after its check.
        payload = pickle.dumps(worker_args)
        actors = [runner.remote(payload, driver_code) for _ in range(min(actors_n, len(jobs)))]
        problems = [p for p in ray.get([actor.problem.remote() for actor in actors]) if p is not None]
        if problems:
            more = f" ({len(problems)} actors say so)" if len(problems) > 1 else ""
            raise UsageError(problems[0] + more)
        results: dict[Job, EpisodeResult] = {}
        pool = ActorPool(actors)
        for job, result in pool.map_unordered(lambda actor, job: actor.run.remote(job), jobs):
            results[tuple(job)] = result
            on_done((tuple(job), result))
        return results, actors_n
