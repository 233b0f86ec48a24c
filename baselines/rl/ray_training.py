"""``train --seeds ... --backend ray``: each seed's training run a Ray task, on whichever node Ray picks.

Each run (:func:`baselines.rl.training.train`) is one task that holds as many CPUs as it has training
envs, capped at the largest node's CPUs (a task asking for more than any node has would never
be placed). The task first checks that its node has the driver's gait_env
(:func:`baselines.evaluation.ray_actor.load_on_node`): a node with other code would train another model,
and a node without it says so in one line. The runs give the models of serial runs: ``train``
is deterministic for a seed and a number of envs, and the number of envs is fixed here, on the
driver, because the default follows the machine's cores and a node's may differ from the driver's.

Where the run directories end up: each task writes ``OUT/seed<S>`` on the node that runs it, at
the path the driver gave (made absolute here, like the paths of the config files, which the node
reads too). On a local Ray that is this machine. On a cluster, ``--out`` (and any ``--config`` or
``--env-config``) must be on a file system every node mounts at the same path (NFS, for
example): nothing is copied back. If the driver cannot see a finished run, that is an error
naming the node and directory, and the run stays on that node.

With no address, a local Ray with this machine's cores is started and shut down after. With an
address, the cluster there is joined, after a check that something answers
(:func:`baselines.evaluation.ray_backend.check_address`), and left after. A Ray already initialized in this
process is used as it is (:func:`baselines.evaluation.ray_backend.ray_session`).
"""

from __future__ import annotations

import dataclasses
import pickle
import socket
import sys
from pathlib import Path
from typing import Any

from baselines.evaluation import ray_actor
from baselines.evaluation.ray_actor import load_on_node
from baselines.evaluation.ray_backend import check_address, ray_session
from baselines.rl.hyperparams import load_hyperparams
from baselines.rl.throughput import available_cores, default_n_envs
from baselines.rl.training import MODEL_FILE, TrainArgs
from gait_env.errors import UsageError


def absolute(path: Path | None) -> Path | None:
    """``path`` made absolute against the driver's working directory, which a Ray worker does not share."""
    return None if path is None else path.absolute()


def for_the_node(run: TrainArgs) -> TrainArgs:
    """``run`` in the form a node needs: absolute paths, and the number of envs fixed.

    The number is fixed only when it would otherwise be the machine's default, so that the
    hyperparameters resolve on the node exactly as they do here."""
    n_envs = run.n_envs
    hyper = load_hyperparams(run.env_id, run.hyperparams_file, run.algo)
    if n_envs is None and hyper.n_envs is None:
        n_envs = default_n_envs(getattr(hyper, "collector", "lockstep"))
    return dataclasses.replace(
        run,
        out_dir=absolute(run.out_dir),
        hyperparams_file=absolute(run.hyperparams_file),
        env_config=absolute(run.env_config),
        splits_file=absolute(run.splits_file),
        n_envs=n_envs,
    )


def envs_of(run: TrainArgs) -> int:
    """The number of training envs of a :func:`for_the_node` run (the YAML's when it gives one)."""
    if run.n_envs is not None:
        return run.n_envs
    return load_hyperparams(run.env_id, run.hyperparams_file, run.algo).n_envs


def largest_node_cpus(ray: Any) -> int:
    """The CPUs of the cluster's largest live node: the most one task can be given."""
    return int(max((n["Resources"].get("CPU", 0) for n in ray.nodes() if n["Alive"]), default=0))


def train_task(run_pickled: bytes, driver_code: tuple[str, str]) -> dict[str, Any]:
    """On the node: ``{"node", "summary"}`` of the run, or ``{"node", "problem"}`` (one line).

    Ray ships this function by value, so it must reach only the standard library and
    :mod:`baselines.evaluation.ray_actor` (also shipped by value) before the node check. ``run_pickled`` is
    ``pickle.dumps`` of the TrainArgs, a baselines class that is unpickled only after the check."""
    node = socket.gethostname()
    run, problem = load_on_node(run_pickled, driver_code)
    if problem is not None:
        return {"node": node, "problem": problem}
    from baselines.rl.training import train
    from gait_env.errors import ConfigError, UsageError

    try:
        return {"node": node, "summary": train(run)}
    except (ConfigError, UsageError, OSError) as exc:  # e.g. an --env-config path missing on this node
        return {"node": node, "problem": f"the Ray worker on {node}, seed {run.seed}: {exc}"}


def collect(ray: Any, refs: list[Any]) -> list[dict[str, Any]]:
    """The tasks' outcomes in the order of ``refs``. The first problem is raised as a UsageError
    as soon as its task reports it, and the other tasks are cancelled, so that no one waits hours
    for runs that cannot all succeed."""
    index = {ref: i for i, ref in enumerate(refs)}
    outcomes: list[dict[str, Any] | None] = [None] * len(refs)
    pending = list(refs)
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            outcome = ray.get(done[0])
            if "problem" in outcome:
                raise UsageError(outcome["problem"])
            outcomes[index[done[0]]] = outcome
    finally:
        for ref in pending:  # after an error or an interrupt: stop the runs still going
            ray.cancel(ref, force=True)
    return outcomes


def unseen_runs(runs: list[TrainArgs], outcomes: list[dict[str, Any]]) -> list[str]:
    """The finished runs whose model this machine cannot see, as ``node:directory`` (seed order)."""
    pairs = zip(runs, outcomes, strict=True)
    return [f"{o['node']}:{r.out_dir}" for r, o in pairs if not (r.out_dir / MODEL_FILE).is_file()]


def train_on_ray(runs: list[TrainArgs], address: str | None) -> list[dict]:
    """Each run a Ray task (:func:`train_task`), on the cluster at ``address`` (None: a local Ray
    with this machine's cores); the summaries in the order of ``runs``. A UsageError, one line,
    for a bad address, for a node without the driver's gait_env, for a run that fails on bad
    input, and for a finished run that this machine cannot see."""
    if address is not None:
        check_address(address)  # a closed port fails in seconds; ray.init would retry for minutes
    node_runs = [for_the_node(run) for run in runs]
    # log_to_driver: the runs' SB3 tables are printed here, each line tagged with its worker.
    with ray_session(address, available_cores(), log_to_driver=True) as ray:
        cpus = largest_node_cpus(ray)
        if cpus < 1:
            raise UsageError("the Ray cluster has no CPUs: no run can be placed there")
        # By value: a node without this gait_env can still load the task and say so (ray_actor).
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
        ray.cloudpickle.register_pickle_by_value(ray_actor)
        # No retries: a retried run would find its half-written directory and refuse it.
        task = ray.remote(max_retries=0)(train_task)
        driver_code = ray_actor.code_fingerprint()
        refs = [
            task.options(num_cpus=min(envs_of(run), cpus)).remote(pickle.dumps(run), driver_code)
            for run in node_runs
        ]
        outcomes = collect(ray, refs)
    unseen = unseen_runs(node_runs, outcomes)
    if unseen:
        raise UsageError(
            f"the runs finished, but this machine cannot see {', '.join(unseen)}: give --out on a "
            "file system that every node mounts at the same path, or copy the directories back"
        )
    return [outcome["summary"] for outcome in outcomes]
