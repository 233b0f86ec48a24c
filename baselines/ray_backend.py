"""``evaluate``'s episodes on a Ray cluster: one actor per worker, each holding its env and policies.

Each actor (one CPU) builds its worker once (:func:`baselines.episode_pool.build_worker`: the
env, and every policy, a PPO model loaded in each) and then runs one episode per call, BLAS at
one thread. With no address, a local Ray is started (with ``workers`` CPUs) and shut down after;
with one, the cluster there is joined (and left after). Ray is imported only here.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from typing import Any

from baselines.episode_pool import Done, EpisodeResult, Job, WorkerArgs, build_worker, worker_episode
from gait_env.errors import UsageError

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
    only after many minutes; this fails in at most ``timeout_s``. (It cannot tell a Ray head from
    another server on that port.)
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


class _RayWorker:
    """A Ray actor's body: its worker built once, then one episode per call."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any], specs: list[Any]) -> None:
        self.worker = build_worker(env_id, env_kwargs, specs)

    def run(self, job: Job) -> Done:
        return worker_episode(self.worker, job)


def run_on_ray(
    jobs: list[Job],
    worker_args: WorkerArgs,
    workers: int | None,
    address: str | None,
    on_done: Callable[[Done], None],
) -> dict[Job, EpisodeResult]:
    """Every job's episode on ``workers`` actors (None: one per CPU of the cluster), ``on_done``
    called as each completes. A Ray already initialized in this process is used as it is (and
    left running); otherwise one is joined at ``address`` or started here, and shut down after."""
    try:
        import ray
        from ray.util import ActorPool
    except ImportError:
        raise UsageError("--backend ray needs ray: pip install gait_env[ray]") from None
    started = not ray.is_initialized()
    if started:
        if address is not None:
            check_address(address)
        local = {} if address is not None or workers is None else {"num_cpus": workers}
        try:
            ray.init(address=address, include_dashboard=False, log_to_driver=False, **local)
        except ConnectionError as exc:  # address "auto" with no cluster on this machine
            raise UsageError(f"--address {address}: {exc}") from None
    try:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        actors_n = workers if workers is not None else max(1, cpus)
        if actors_n > cpus:
            # Each actor holds one CPU for the whole run: the ones beyond the cluster's CPUs would
            # never start, and the episodes queued on them would wait forever.
            raise UsageError(f"--workers {actors_n}: the Ray cluster has {cpus} CPUs")
        runner = ray.remote(num_cpus=1)(_RayWorker)
        actors = [runner.remote(*worker_args) for _ in range(min(actors_n, len(jobs)))]
        results: dict[Job, EpisodeResult] = {}
        pool = ActorPool(actors)
        for job, result in pool.map_unordered(lambda actor, job: actor.run.remote(job), jobs):
            results[tuple(job)] = result
            on_done((tuple(job), result))
        return results
    finally:
        if started:
            ray.shutdown()
