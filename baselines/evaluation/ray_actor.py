"""The Ray actor that runs ``evaluate``'s episodes, shipped to the cluster's workers by value.

:mod:`baselines.evaluation.ray_backend` registers this module with cloudpickle to be pickled by value, so
that a worker can load the actor even where gait_env is missing or is other code than the
driver's. The actor then says why (:meth:`EpisodeActor.problem`: one line naming the node)
instead of dying in its creation with a traceback (``No module named ...``). For that, only
the standard library is imported at module level; gait_env and baselines inside the methods.
The check (:func:`load_on_node`) is also that of ``train``'s Ray tasks (:mod:`baselines.rl.ray_training`).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import pickle
import socket
from typing import Any

PACKAGES = ("gait_env", "baselines")
# What decides an episode: the code, the MJCF and the packaged configs.
SUFFIXES = (".py", ".xml", ".yaml")


def code_fingerprint() -> tuple[str, str]:
    """(a 16-hex-digit sha256 of the packages' files of ``SUFFIXES``, gait_env's folder) as this
    Python finds them; an ImportError if one is missing. The same in a checkout and its wheel:
    the paths are relative to each package, and ``gait_env/configs`` (a link in the checkout) is
    followed."""
    digest = hashlib.sha256()
    folders = []
    for name in PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            raise ImportError(f"No module named {name!r}")
        root = next(iter(spec.submodule_search_locations))
        folders.append(root)
        for folder, subfolders, files in os.walk(root, followlinks=True):
            subfolders.sort()  # os.walk's order is the file system's: fix it
            for file in sorted(f for f in files if f.endswith(SUFFIXES)):
                path = os.path.join(folder, file)
                digest.update(f"{name}/{os.path.relpath(path, root)}\0".encode())
                with open(path, "rb") as handle:
                    digest.update(handle.read())
    return digest.hexdigest()[:16], folders[0]


def load_on_node(payload: bytes, driver_code: tuple[str, str]) -> tuple[Any, str | None]:
    """``(pickle.loads(payload), None)`` if this node's gait_env is the driver's (``driver_code``:
    its :func:`code_fingerprint`); else ``(None, why)``, one line naming the node. ``payload`` is
    unpickled only after the check, so that a node without gait_env (or without a package the
    payload's classes import) says so rather than failing in the unpickling."""
    node = socket.gethostname()
    fix = "install the same gait_env as the command's on every node"
    try:
        fingerprint, folder = code_fingerprint()
        if fingerprint != driver_code[0]:
            return None, (
                f"the Ray worker on {node} runs other gait_env code ({folder}, {fingerprint}) "
                f"than the command ({driver_code[1]}, {driver_code[0]}): {fix}"
            )
        return pickle.loads(payload), None
    except ImportError as exc:
        return None, f"the Ray worker on {node} cannot import gait_env ({exc}): {fix}"


class EpisodeActor:
    """One actor's body: its node's gait_env checked against the driver's, its worker (env and
    policies) built once, then one episode per :meth:`run`."""

    def __init__(self, worker_args_pickled: bytes, driver_code: tuple[str, str]) -> None:
        """``worker_args_pickled``: ``pickle.dumps`` of (env id, env kwargs, policy specs[, the
        oracle's workers]). Bytes, unpickled here, so that a node without gait_env fails in this
        check (the specs are baselines' classes, pickled by reference) rather than before
        ``__init__`` runs."""
        self.worker: Any = None
        worker_args, self.error = load_on_node(worker_args_pickled, driver_code)
        if self.error is not None:
            return
        from baselines.evaluation.episode_worker import build_worker
        from gait_env.errors import ConfigError, UsageError

        try:
            self.worker = build_worker(*worker_args)
        except (ConfigError, UsageError, OSError) as exc:  # e.g. a ppo:PATH model not on this node
            self.error = f"the Ray worker on {socket.gethostname()}: {exc}"

    def problem(self) -> str | None:
        """Why this actor cannot run episodes (one line), or None."""
        return self.error

    def run(self, job: tuple[int, int]) -> Any:
        """``(job, EpisodeResult)`` of the episode of ``job`` = (policy index, seed)."""
        from baselines.evaluation.episode_worker import worker_episode

        return worker_episode(self.worker, job)
