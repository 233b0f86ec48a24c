"""One evaluator for every policy: the analytic selectors and trained SB3 agents, on the same episodes.

Each policy runs on the same held-out seeded episodes (seeds S .. S+N-1: the env draws the
command profile and the start from the seed, so every policy meets the same commands), and
the evaluator reports, per policy, the mean and the spread (standard deviation over the
episodes) of:

- ``return``: the sum of the env's rewards;
- ``tracking_cost``: the realized tracking cost, sum over MPC steps of e^T Q e;
- ``falls``: the fraction of episodes that ended in a fall (and ``fall_count``);
- ``cost_of_transport``: the episode's positive joint work / (m g distance);
- ``wall_ms_per_decision``: wall time of ``predict`` + ``step`` per decision, ms (the oracle's
  tries count). A timing: it is listed in the JSON's ``timing_keys``.

and the counts ``fall_count``, ``decisions``, ``mpc_failures`` (failed MPC solves in the loop)
and ``candidate_failures`` (switch candidates whose QP the solver failed on; argmin and
the cost observation treat them as the worst).

Policies are named ``argmin``, ``oracle``, ``random``, ``fixed`` or ``ppo:PATH`` (a model saved
by stable-baselines3's ``PPO.save``: a ``.zip`` file, or a directory holding ``best_model.zip``
or ``model.zip``; a ``vecnormalize.pkl`` next to it normalizes the observations).

The parts, each in its own module, and importable from here too: the policies
(:mod:`baselines.selection.policies`), one episode (:mod:`baselines.evaluation.episode_runner`),
where the episodes run (:mod:`baselines.evaluation.episode_pool`) and what is reported of them
(:mod:`baselines.evaluation.evaluation_report`).

With ``workers`` > 1 the episodes run in a pool of spawned processes, each holding its own env
and policies (a PPO model is loaded in each) with BLAS at one thread. Every episode depends only
on its seed, so the results are those of one worker, seed for seed and ordered by seed, whatever
the completion order; only the timings differ: the metrics named in ``timing_keys`` and the
``timing`` block (backend, workers, oracle workers, wall time). :func:`without_timings` drops
both, for comparisons.

``oracle_workers`` > 1 has the oracle try each decision's candidates in that many processes of
its own (:mod:`baselines.selection.oracle_pool`), for the same results; None gives it the cores the
episodes leave free: cores // ``workers``, so that an evaluation whose episodes use every core
keeps the oracle serial (and 1 with Ray, whose actors each hold one CPU).

``backend="ray"`` spreads the episodes over a Ray cluster instead (``pip install gait_env[ray]``):
one actor per worker, each holding its env and policies; ``address`` names the cluster (None:
start a local one with ``workers`` CPUs). Every node needs gait_env installed, and a ``ppo:PATH``
model at the same path.
"""

from __future__ import annotations

import time
from typing import Any

from baselines.evaluation.episode_pool import Done, Job, build_worker, run_jobs
from baselines.evaluation.episode_runner import EpisodeResult, run_episode
from baselines.evaluation.evaluation_report import (
    METRICS,
    TIMING_KEYS,
    episode_metrics,
    episode_record,
    summarize,
    without_timings,
    write_outputs,
)
from baselines.selection.policies import (
    PPO_MODEL_FILES,
    PPO_PREFIX,
    VECNORMALIZE_FILE,
    PolicySpec,
    SB3Policy,
    make_policy,
    parse_policies,
    ppo_label,
    resolve_model_path,
)
from gait_env.config_loader import to_dict
from gait_env.envs.bench_env import available_cores
from gait_env.errors import UsageError
from gait_env.io import json_ready

__all__ = [
    "BACKENDS",
    "METRICS",
    "PPO_MODEL_FILES",
    "PPO_PREFIX",
    "TIMING_KEYS",
    "VECNORMALIZE_FILE",
    "EpisodeResult",
    "PolicySpec",
    "SB3Policy",
    "default_oracle_workers",
    "episode_metrics",
    "episode_record",
    "evaluate",
    "make_policy",
    "parse_policies",
    "ppo_label",
    "resolve_model_path",
    "run_episode",
    "summarize",
    "without_timings",
    "write_outputs",
]

BACKENDS: tuple[str, ...] = ("process", "ray")


def default_oracle_workers(workers: int | None, backend: str = "process") -> int:
    """The oracle's processes when none are asked for: the cores ``workers`` episode processes
    leave free (cores // workers, at least 1); 1 with Ray (each actor holds one CPU)."""
    if backend == "ray" or workers is None:
        return 1
    return max(1, available_cores() // workers)


def evaluate(
    specs: list[PolicySpec],
    env_id: str = "GaitTransition-v1",
    episodes: int = 5,
    seed: int = 1000,
    env_kwargs: dict[str, Any] | None = None,
    progress: bool = True,
    workers: int | None = 1,
    backend: str = "process",
    address: str | None = None,
    oracle_workers: int | None = 1,
) -> dict[str, Any]:
    """Run every policy on episodes ``seed .. seed + episodes - 1`` of ``env_id``; JSON-ready results.

    ``workers``: processes (1: every episode here, one after another; None: 1, or with Ray one
    per CPU of the cluster). ``backend``: ``"process"`` (a local pool) or ``"ray"`` (``address``:
    the cluster; None: a local one). ``oracle_workers``: processes of each oracle's own pool
    (None: :func:`default_oracle_workers`). The results depend on none of them, apart from the
    keys of ``timing_keys`` and the ``timing`` block.
    """
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise UsageError("--address is for --backend ray")
    if workers is None and backend == "process":
        workers = 1
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise UsageError(f"--workers must be an integer of at least 1, got {workers!r}")
    if oracle_workers is None:
        oracle_workers = default_oracle_workers(workers, backend)
    if isinstance(oracle_workers, bool) or not isinstance(oracle_workers, int) or oracle_workers < 1:
        raise UsageError(f"--oracle-workers must be an integer of at least 1, got {oracle_workers!r}")
    if backend == "ray" and address is not None:
        from baselines.evaluation.ray_backend import check_address

        check_address(address)  # before the env is built: a closed port fails in seconds, not minutes
    seeds = list(range(seed, seed + episodes))
    kwargs = dict(env_kwargs or {})
    # Load (and check) every model before any episode; this env also gives m g and the settings.
    env = build_worker(env_id, kwargs, specs).env
    weight_n = env.unwrapped.weight_n
    fall_cost = env.unwrapped.config.reward.fall_penalty  # a realized cost this high is a fall
    env_config = to_dict(env.unwrapped.config)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(specs) * episodes, unit="episode", desc="evaluate")

    def on_done(done: Done) -> None:
        (policy_index, episode_seed), _ = done
        if bar is not None:
            bar.set_postfix_str(f"{specs[policy_index].label} seed {episode_seed}")
            bar.update()

    jobs: list[Job] = [(i, s) for i in range(len(specs)) for s in seeds]
    start = time.perf_counter()
    try:
        worker_args = (env_id, kwargs, list(specs), oracle_workers)
        done, workers = run_jobs(jobs, worker_args, workers, on_done, backend, address)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    wall_s = time.perf_counter() - start
    results: dict[str, Any] = {}
    for i, spec in enumerate(specs):
        runs = [done[(i, s)] for s in seeds]  # by seed, whatever the completion order
        results[spec.label] = {
            "summary": summarize(runs, weight_n, fall_cost),
            "episodes": [episode_record(e, weight_n) for e in runs],
        }
    return json_ready(
        {
            "env_id": env_id,
            "env_kwargs": {k: to_dict(v) for k, v in kwargs.items()},
            "episodes": episodes,
            "seeds": seeds,
            "metrics": list(METRICS),
            "timing_keys": list(TIMING_KEYS),
            "policies": results,
            "env_config": env_config,
            "timing": {
                "backend": backend,
                "workers": workers,
                "oracle_workers": oracle_workers,
                "wall_time_s": wall_s,
            },
        }
    )
