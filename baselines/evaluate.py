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
and ``candidate_failures`` (transition candidates whose QP the solver failed on; argmin and
the cost observation treat them as the worst).

Policies are named ``argmin``, ``oracle``, ``random``, ``fixed`` or ``ppo:PATH`` (a model saved
by stable-baselines3's ``PPO.save``: a ``.zip`` file, or a directory holding ``best_model.zip``
or ``model.zip``; a ``vecnormalize.pkl`` next to it normalizes the observations).

With ``workers`` > 1 the episodes run in a pool of spawned processes, each holding its own env
and policies (a PPO model is loaded in each) with BLAS at one thread. Every episode depends only
on its seed, so the results are those of one worker, seed for seed and ordered by seed, whatever
the completion order; only the timings differ: the metrics named in ``timing_keys`` and the
``timing`` block (backend, workers, wall time). :func:`without_timings` drops both, for comparisons.

``backend="ray"`` spreads the episodes over a Ray cluster instead (``pip install gait_env[ray]``):
one actor per worker, each holding its env and policies; ``address`` names the cluster (None:
start a local one with ``workers`` CPUs). Every node needs gait_env installed, and a ``ppo:PATH``
model at the same path.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import pickle
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from baselines.selectors import Selector, SelectorName, selector
from gait_env.config_loader import to_dict
from gait_env.errors import UsageError
from gait_env.io import json_ready

BACKENDS: tuple[str, ...] = ("process", "ray")
METRICS: tuple[str, ...] = ("return", "tracking_cost", "falls", "cost_of_transport", "wall_ms_per_decision")
# The keys of METRICS (in each summary and each episode) that are wall-clock timings.
TIMING_KEYS: tuple[str, ...] = ("wall_ms_per_decision",)
PPO_PREFIX = "ppo:"
PPO_MODEL_FILES: tuple[str, ...] = ("best_model.zip", "model.zip")
VECNORMALIZE_FILE = "vecnormalize.pkl"


@dataclass(frozen=True)
class PolicySpec:
    """A policy to evaluate: a selector name, or a PPO model file (``path``)."""

    label: str
    selector: SelectorName | None = None
    path: Path | None = None


def ppo_label(path: str) -> str:
    """A short name for a PPO policy: its run directory (and ``/best`` for the best model)."""
    run = Path(path)
    if run.suffix == ".zip":
        run = run.parent if run.stem in ("model", "best_model") else run.with_suffix("")
    return f"{PPO_PREFIX}{run.parent.name}/best" if run.name == "best" else f"{PPO_PREFIX}{run.name}"


def parse_policies(text: str) -> list[PolicySpec]:
    """``"argmin,oracle,ppo:runs/x"`` -> specs; an unknown name or a missing model is a UsageError."""
    specs: list[PolicySpec] = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        if item.startswith(PPO_PREFIX):
            specs.append(
                PolicySpec(
                    ppo_label(item[len(PPO_PREFIX) :]), path=resolve_model_path(item[len(PPO_PREFIX) :])
                )
            )
            continue
        try:
            specs.append(PolicySpec(item, selector=SelectorName(item)))
        except ValueError:
            known = ", ".join([s.value for s in SelectorName] + ["ppo:PATH"])
            raise UsageError(f"unknown policy {item!r}; known policies: {known}") from None
    if not specs:
        raise UsageError("no policy given")
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise UsageError(f"a policy is given twice: {', '.join(labels)}")
    return specs


def resolve_model_path(text: str) -> Path:
    """The model file of ``ppo:PATH``: PATH, PATH.zip, or PATH/best_model.zip or PATH/model.zip."""
    if not text:
        raise UsageError("ppo: needs a path, e.g. ppo:runs/ppo/best_model.zip")
    path = Path(text)
    candidates = (
        [path, path.with_name(path.name + ".zip")]
        if not path.is_dir()
        else [path / f for f in PPO_MODEL_FILES]
    )
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise UsageError(f"PPO model not found: {text} (looked for {', '.join(map(str, candidates))})")


class SB3Policy:
    """A saved SB3 model with the observation normalization it was trained with (if saved)."""

    def __init__(self, path: Path, env: Any) -> None:
        try:
            from stable_baselines3 import PPO
        except ImportError:
            raise UsageError("ppo: policies need stable-baselines3 (pip install gait_env[rl])") from None
        try:
            self.model = PPO.load(str(path), device="cpu")
        except Exception as exc:
            raise UsageError(f"cannot load the PPO model {path}: {exc}") from None
        expected, got = self.model.observation_space.shape, env.observation_space.shape
        if expected != got:
            raise UsageError(
                f"the PPO model {path} expects observations of shape {expected}, the env gives {got}: "
                "evaluate it on the env it was trained on (--env)"
            )
        if self.model.action_space != env.action_space:
            raise UsageError(
                f"the PPO model {path} acts in {self.model.action_space}, the env in {env.action_space}"
            )
        self.normalizer = None
        stats = path.parent / VECNORMALIZE_FILE
        if stats.is_file():
            with stats.open("rb") as stream:
                self.normalizer = pickle.load(stream)
            self.normalizer.training = False

    def reset(self, seed: int | None = None) -> None:
        pass

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ):
        if self.normalizer is not None:
            observation = self.normalizer.normalize_obs(observation)
        return self.model.predict(
            observation, state=state, episode_start=episode_start, deterministic=deterministic
        )


def make_policy(spec: PolicySpec, env: Any) -> Selector | SB3Policy:
    """The policy of ``spec``, acting in ``env``."""
    if spec.path is not None:
        return SB3Policy(spec.path, env)
    return selector(spec.selector, env)


@dataclass
class EpisodeResult:
    """One episode under one policy."""

    seed: int
    ret: float = 0.0
    tracking_cost: float = 0.0
    force_cost: float = 0.0
    fell: bool = False
    decisions: int = 0
    sim_time_s: float = 0.0
    energy_j: float = 0.0
    distance_m: float = 0.0
    mpc_failures: int = 0
    candidate_failures: int = 0
    wall_s: float = 0.0
    chosen_actions: list[int] = field(default_factory=list)

    def metrics(self, weight_n: float) -> dict[str, float]:
        return {
            "return": self.ret,
            "tracking_cost": self.tracking_cost,
            "falls": float(self.fell),
            "cost_of_transport": self.energy_j / (weight_n * self.distance_m)
            if self.distance_m > 0
            else math.nan,
            "wall_ms_per_decision": 1e3 * self.wall_s / self.decisions if self.decisions else math.nan,
        }


def run_episode(env: Any, policy: Any, seed: int) -> EpisodeResult:
    """One episode of ``policy`` in ``env`` from ``reset(seed=seed)``."""
    result = EpisodeResult(seed)
    policy.reset(seed)
    obs, info = env.reset(seed=seed)
    done = False
    while not done:
        decision = bool(info.get("decision", True))
        start = time.perf_counter()
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        elapsed = time.perf_counter() - start
        done = terminated or truncated
        result.ret += float(reward)
        result.tracking_cost += info["cost_tracking"]
        result.force_cost += info["cost_force"]
        result.energy_j += info["energy_j"]
        result.distance_m += info["distance_m"]
        result.mpc_failures += info["mpc_failures"]
        result.candidate_failures += info["candidate_failures"]
        result.fell = result.fell or bool(info["fell"])
        if decision:
            result.decisions += 1
            result.wall_s += elapsed
            result.chosen_actions.append(int(np.asarray(action).reshape(-1)[0]))
    result.sim_time_s = float(info["time_s"])
    return result


def summarize(episodes: list[EpisodeResult], weight_n: float) -> dict[str, Any]:
    """Mean and standard deviation of each metric over the episodes (nan-aware), and counts."""
    table = {m: np.array([e.metrics(weight_n)[m] for e in episodes], dtype=float) for m in METRICS}
    summary: dict[str, Any] = {}
    for name, values in table.items():
        finite = values[np.isfinite(values)]
        summary[name] = {
            "mean": float(np.mean(finite)) if finite.size else math.nan,
            "std": float(np.std(finite)) if finite.size else math.nan,
        }
    summary["fall_count"] = int(sum(e.fell for e in episodes))
    summary["episodes"] = len(episodes)
    summary["decisions"] = int(sum(e.decisions for e in episodes))
    summary["mpc_failures"] = int(sum(e.mpc_failures for e in episodes))
    summary["candidate_failures"] = int(sum(e.candidate_failures for e in episodes))
    return summary


def episode_record(e: EpisodeResult, weight_n: float) -> dict[str, Any]:
    """One episode's entry of the JSON."""
    return {
        "seed": e.seed,
        **e.metrics(weight_n),
        "force_cost": e.force_cost,
        "decisions": e.decisions,
        "sim_time_s": e.sim_time_s,
        "mpc_failures": e.mpc_failures,
        "candidate_failures": e.candidate_failures,
        "actions": e.chosen_actions,
    }


# One spawned worker's env and policies, built once by _init_worker and kept for its episodes.
_WORKER: dict[str, Any] = {}


def _build(env_id: str, env_kwargs: dict[str, Any], specs: list[PolicySpec]) -> tuple[Any, list[Any]]:
    import gymnasium

    from gait_env.envs import register_envs

    register_envs()
    env = gymnasium.make(env_id, **env_kwargs)
    return env, [make_policy(spec, env) for spec in specs]


def _init_worker(env_id: str, env_kwargs: dict[str, Any], specs: list[PolicySpec]) -> None:
    """A pool worker's start: BLAS at one thread for the process's life, its own env and policies."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)  # not as a context: the limit holds for every episode this worker runs
    _WORKER["env"], _WORKER["policies"] = _build(env_id, env_kwargs, specs)


def _worker_episode(policy_index: int, seed: int) -> EpisodeResult:
    """One episode in a pool worker (top level, so that spawned processes can import it)."""
    return run_episode(_WORKER["env"], _WORKER["policies"][policy_index], seed)


Job = tuple[int, int]  # (policy index, seed)
JobDone = Callable[[Job, EpisodeResult], None]  # called as each episode completes


def _run_jobs(
    jobs: list[Job],
    env: Any,
    policies: list[Any],
    init_args: tuple[str, dict[str, Any], list[PolicySpec]],
    workers: int,
    on_done: JobDone,
) -> dict[Job, EpisodeResult]:
    """Every job's episode: here for one worker, else in a pool of ``workers`` spawned processes."""
    from threadpoolctl import threadpool_limits

    results: dict[Job, EpisodeResult] = {}
    if workers == 1 or len(jobs) <= 1:
        with threadpool_limits(1):
            for job in jobs:
                results[job] = run_episode(env, policies[job[0]], job[1])
                on_done(job, results[job])
        return results
    # spawn: a forked child would inherit the parent's threads (BLAS, the progress bar) mid-state.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        max_workers=min(workers, len(jobs)),
        mp_context=context,
        initializer=_init_worker,
        initargs=init_args,
    ) as pool:
        futures = {pool.submit(_worker_episode, *job): job for job in jobs}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    job = futures[future]
                    results[job] = future.result()
                    on_done(job, results[job])
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results


class _EpisodeRunner:
    """A Ray actor's body: its env and policies built once, then one episode per call."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any], specs: list[PolicySpec]) -> None:
        _init_worker(env_id, env_kwargs, specs)

    def run(self, policy_index: int, seed: int) -> tuple[Job, EpisodeResult]:
        return (policy_index, seed), _worker_episode(policy_index, seed)


def _run_jobs_ray(
    jobs: list[Job],
    init_args: tuple[str, dict[str, Any], list[PolicySpec]],
    workers: int | None,
    address: str | None,
    on_done: JobDone,
) -> dict[Job, EpisodeResult]:
    """Every job's episode on a Ray cluster (``address``; None: a local one), ``workers`` actors
    (None: one per CPU of the cluster)."""
    try:
        import ray
        from ray.util import ActorPool
    except ImportError:
        raise UsageError("--backend ray needs ray: pip install gait_env[ray]") from None
    started = not ray.is_initialized()
    if started:
        local = {} if address is not None or workers is None else {"num_cpus": workers}
        ray.init(address=address, include_dashboard=False, log_to_driver=False, **local)
    try:
        actors_n = workers if workers is not None else max(1, int(ray.cluster_resources().get("CPU", 1)))
        runner = ray.remote(num_cpus=1)(_EpisodeRunner)
        actors = [runner.remote(*init_args) for _ in range(min(actors_n, len(jobs)))]
        results: dict[Job, EpisodeResult] = {}
        pool = ActorPool(actors)
        for job, result in pool.map_unordered(lambda actor, job: actor.run.remote(*job), jobs):
            results[tuple(job)] = result
            on_done(tuple(job), result)
        return results
    finally:
        if started:
            ray.shutdown()


def evaluate(
    specs: list[PolicySpec],
    env_id: str = "GaitTransition-v0",
    episodes: int = 5,
    seed: int = 1000,
    env_kwargs: dict[str, Any] | None = None,
    progress: bool = True,
    workers: int | None = 1,
    backend: str = "process",
    address: str | None = None,
) -> dict[str, Any]:
    """Run every policy on episodes ``seed .. seed + episodes - 1`` of ``env_id``; JSON-ready results.

    ``workers``: processes (1: every episode here, one after another; None: 1, or with Ray one
    per CPU of the cluster). ``backend``: ``"process"`` (a local pool) or ``"ray"`` (``address``:
    the cluster; None: a local one). The results depend on neither, apart from the keys of
    ``timing_keys`` and the ``timing`` block.
    """
    if backend not in BACKENDS:
        raise UsageError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise UsageError("--address is for --backend ray")
    if workers is None and backend == "process":
        workers = 1
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise UsageError(f"--workers must be an integer of at least 1, got {workers!r}")
    seeds = list(range(seed, seed + episodes))
    kwargs = dict(env_kwargs or {})
    env, policies = _build(env_id, kwargs, specs)  # load (and check) every model before any episode
    weight_n = env.unwrapped.weight_n
    env_config = to_dict(env.unwrapped.config)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(specs) * episodes, unit="episode", desc="evaluate")

    def on_done(job: Job, _result: EpisodeResult) -> None:
        if bar is not None:
            bar.set_postfix_str(f"{specs[job[0]].label} seed {job[1]}")
            bar.update()

    jobs = [(i, s) for i in range(len(specs)) for s in seeds]
    start = time.perf_counter()
    try:
        init_args = (env_id, kwargs, list(specs))
        if backend == "ray":
            done = _run_jobs_ray(jobs, init_args, workers, address, on_done)
        else:
            done = _run_jobs(jobs, env, policies, init_args, workers, on_done)
    finally:
        if bar is not None:
            bar.close()
        env.close()
    wall_s = time.perf_counter() - start
    results: dict[str, Any] = {}
    for i, spec in enumerate(specs):
        runs = [done[(i, s)] for s in seeds]  # by seed, whatever the completion order
        results[spec.label] = {
            "summary": summarize(runs, weight_n),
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
            "timing": {"backend": backend, "workers": workers, "wall_time_s": wall_s},
        }
    )


def without_timings(evaluation: dict[str, Any]) -> dict[str, Any]:
    """``evaluation`` less its timings (the ``timing`` block, the ``timing_keys`` of every summary
    and episode): what must not depend on the number of workers."""
    keys = set(evaluation.get("timing_keys", TIMING_KEYS))
    out = {k: v for k, v in evaluation.items() if k != "timing"}
    out["policies"] = {
        label: {
            "summary": {k: v for k, v in entry["summary"].items() if k not in keys},
            "episodes": [{k: v for k, v in e.items() if k not in keys} for e in entry["episodes"]],
        }
        for label, entry in evaluation["policies"].items()
    }
    return out


def write_outputs(evaluation: dict[str, Any], out_dir: Path) -> tuple[Path, Path]:
    """Write ``evaluation.json`` and ``evaluation.png`` (a bar chart, error bars = std) to ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    json_path, png_path = out_dir / "evaluation.json", out_dir / "evaluation.png"
    tmp = json_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(evaluation, indent=2))
    tmp.replace(json_path)

    labels = list(evaluation["policies"])
    fig, axes = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS), 3.4))
    for ax, metric in zip(axes, METRICS, strict=True):
        cells = [evaluation["policies"][p]["summary"][metric] for p in labels]
        means = [np.nan if c["mean"] is None else c["mean"] for c in cells]
        stds = [0.0 if c["std"] is None else c["std"] for c in cells]
        ax.bar(range(len(labels)), means, yerr=stds, capsize=3, color=[f"C{i}" for i in range(len(labels))])
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
        ax.set_title(metric.replace("_", " "))
    fig.suptitle(f"{evaluation['env_id']}: {evaluation['episodes']} episodes (mean ± std)")
    fig.tight_layout()
    tmp_png = png_path.with_suffix(".tmp.png")
    fig.savefig(tmp_png, dpi=110)
    plt.close(fig)
    tmp_png.replace(png_path)
    return json_path, png_path
