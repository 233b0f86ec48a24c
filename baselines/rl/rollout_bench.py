"""Rollout throughput: lockstep ``SubprocVecEnv`` against the asynchronous collector (not a test).

::

    python -m baselines.rl.rollout_bench --seconds 20 --rounds 3 --out runs/rollout_bench.json

In one run, alternating (each round visits every variant once, the order rotating from round
to round, so that a change of the machine's load hits them alike):

- ``one_env``: one env stepping alone in this process with uniformly random actions (the
  figure the others are divided by, measured next to them);
- ``lockstep_4``: PPO's own ``collect_rollouts`` on ``SubprocVecEnv`` with 4 envs (the training
  default on 2 cores), ``VecMonitor``, step timer and ``VecNormalize`` as in training;
- ``async_2x1`` / ``async_2x2``: :class:`baselines.rl.async_rollouts.AsyncPPO` on an
  :class:`~baselines.rl.async_rollouts.AsyncRolloutCollector` of 2 workers with 1 / 2 envs each.

After one unmeasured warm-up rollout each, the PPO variants collect with an untrained policy
(near-uniform actions: early training) and never update it. Every rollout has about
``--rollout-decisions`` decisions over all envs (n_steps = that / n_envs), whole rollouts until
``--seconds`` have passed in a round. Per round and variant: decisions over the wall time inside
``collect_rollouts`` (``rate``: what training gets, policy and bookkeeping included), over the
time inside the env steps (``env_rate``: the training summary's ``env_decisions_per_s``), the
CPU seconds of the variant's processes and the load average. The table gives medians over the
rounds, and the median of the per-round ratios to ``one_env``. The JSON (``--out``) holds every
round.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CallbackList
from threadpoolctl import threadpool_limits

from baselines.rl.async_rollouts import AsyncPPO, AsyncRolloutCollector
from baselines.rl.hyperparams import load_hyperparams
from baselines.rl.throughput import available_cores
from baselines.rl.training import make_env, make_vec_env, normalized, sb3_policy_kwargs

ONE_ENV = "one_env"


def process_cpu_s(pids: list[int]) -> float | None:
    """User + system CPU seconds of the processes ``pids`` so far (None where /proc is missing)."""
    total = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            return None
        total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime (fields 14, 15)
    return total


class OneEnv:
    """One env stepping alone in this process, random actions, resetting at an episode's end."""

    def __init__(self, env_id: str, env_config: Any, seed: int) -> None:
        self.env = make_env(env_id, env_config)
        self.rng = np.random.default_rng(seed)
        self.env.reset(seed=seed)

    def measure(self, seconds: float) -> dict[str, float]:
        decisions, cpu0, start = 0, time.process_time(), time.perf_counter()
        while time.perf_counter() - start < seconds:
            _, _, terminated, truncated, _ = self.env.step(int(self.rng.integers(self.env.action_space.n)))
            decisions += 1
            if terminated or truncated:
                self.env.reset()
        wall = time.perf_counter() - start
        return {"decisions": decisions, "wall_s": wall, "env_s": wall, "cpu_s": time.process_time() - cpu0}

    def warm_up(self) -> None:
        self.measure(1.0)

    def close(self) -> None:
        self.env.close()


class Collection:
    """An untrained PPO collecting rollouts on its env, never updating.

    Args:
        model: the PPO (or AsyncPPO) on its (normalized) training env.
        timer: the object counting ``step_s`` (the step timer, or the collector).
        pids: the env processes (their CPU time is reported).
    """

    def __init__(self, model: Any, timer: Any, pids: list[int]) -> None:
        self.model, self.timer, self.pids = model, timer, pids
        _, self.callback = model._setup_learn(10**12, CallbackList([]), True, "rollout_bench", False)

    def measure(self, seconds: float) -> dict[str, float]:
        model = self.model
        decisions0, step_s0, wall = model.num_timesteps, self.timer.step_s, 0.0
        cpu0, main0 = process_cpu_s(self.pids), time.process_time()
        while wall < seconds:
            start = time.perf_counter()
            model.collect_rollouts(model.env, self.callback, model.rollout_buffer, model.n_steps)
            wall += time.perf_counter() - start
        cpu1 = process_cpu_s(self.pids)
        return {
            "decisions": model.num_timesteps - decisions0,
            "wall_s": wall,
            "env_s": self.timer.step_s - step_s0,
            "cpu_s": None if cpu0 is None or cpu1 is None else cpu1 - cpu0 + time.process_time() - main0,
        }

    def warm_up(self) -> None:
        """One rollout unmeasured: a worker's first one imports torch's compiler stack (about 1.5 s)
        when it builds its policy, and every process's first decisions load the kernels."""
        model = self.model
        model.collect_rollouts(model.env, self.callback, model.rollout_buffer, model.n_steps)

    def close(self) -> None:
        self.model.env.close()


def ppo_model(cls: type, venv: Any, hyper: Any, n_steps: int, seed: int) -> Any:
    """``cls`` (PPO or AsyncPPO) with the YAML's network, discount and normalization on ``venv``."""
    env = normalized(venv, hyper)
    policy_kwargs = sb3_policy_kwargs(hyper)
    batch = min(hyper.batch_size, n_steps * venv.num_envs)
    return cls(
        "MlpPolicy",
        env,
        n_steps=n_steps,
        batch_size=batch,
        gamma=hyper.gamma,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
    )


def build_variants(
    env_id: str, env_config: Any, rollout_decisions: int, seed: int
) -> dict[str, Callable[[], Any]]:
    """The variants by name, each built on first call (processes started, envs reset)."""
    hyper = load_hyperparams(env_id)

    def lockstep(n_envs: int) -> Collection:
        timer = make_vec_env(env_id, env_config, n_envs, seed)
        model = ppo_model(PPO, timer, hyper, max(2, rollout_decisions // n_envs), seed)
        return Collection(model, timer, [p.pid for p in timer.venv.venv.processes])

    def async_(workers: int, per_worker: int) -> Collection:
        n_envs = workers * per_worker
        factories = [functools.partial(make_env, env_id, env_config) for _ in range(n_envs)]
        collector = AsyncRolloutCollector(factories, n_workers=workers)
        collector.seed(seed)
        model = ppo_model(AsyncPPO, collector, hyper, max(2, rollout_decisions // n_envs), seed)
        return Collection(model, collector, [p.pid for p in collector.processes])

    return {
        ONE_ENV: lambda: OneEnv(env_id, env_config, seed + 99),
        "lockstep_4": lambda: lockstep(4),
        "async_2x1": lambda: async_(2, 1),
        "async_2x2": lambda: async_(2, 2),
    }


def run_rounds(variants: dict[str, Any], rounds: int, seconds: float) -> list[dict[str, Any]]:
    """Every variant once per round, the order rotated by one each round; a row per measurement."""
    names = list(variants)
    rows = []
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            row = variants[name].measure(seconds)
            row.update(variant=name, round=r, load_avg_1min=os.getloadavg()[0])
            row["rate"] = row["decisions"] / row["wall_s"]
            row["env_rate"] = row["decisions"] / row["env_s"] if row["env_s"] > 0 else None
            rows.append(row)
            print(f"round {r} {name:>11}: {row['rate']:6.2f} decisions/s (load {row['load_avg_1min']:.1f})")
    return rows


def summarize(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per variant: median rate, env rate, CPU use, and the median of the per-round ratios to one_env."""
    single = {row["round"]: row["rate"] for row in rows if row["variant"] == ONE_ENV}
    out: dict[str, dict[str, Any]] = {}
    for name in dict.fromkeys(row["variant"] for row in rows):
        mine = [row for row in rows if row["variant"] == name]
        cpu = [row["cpu_s"] / row["wall_s"] for row in mine if row["cpu_s"] is not None]
        out[name] = {
            "rounds": len(mine),
            "decisions": sum(row["decisions"] for row in mine),
            "median_rate": statistics.median(row["rate"] for row in mine),
            "median_env_rate": statistics.median(row["env_rate"] for row in mine if row["env_rate"]),
            "median_ratio_to_one_env": statistics.median(row["rate"] / single[row["round"]] for row in mine),
            # CPU seconds of the variant's processes per wall second: 2.0 = both cores busy.
            "median_cores_busy": statistics.median(cpu) if cpu else None,
        }
    return out


def print_table(summary: dict[str, dict[str, Any]]) -> None:
    header = ("variant", "decisions/s", "env steps/s", "x one env", "cores busy", "n")
    print("\n" + " ".join(f"{h:>{w}}" for h, w in zip(header, (11, 12, 12, 10, 11, 6), strict=True)))
    for name, s in summary.items():
        busy = "" if s["median_cores_busy"] is None else f"{s['median_cores_busy']:.2f}"
        print(
            f"{name:>11} {s['median_rate']:12.2f} {s['median_env_rate']:12.2f} "
            f"{s['median_ratio_to_one_env']:10.2f} {busy:>11} {s['decisions']:6d}"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="per variant and round (default 20)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds over all variants (default 3)")
    parser.add_argument("--out", type=Path, required=True, help="JSON file of every round and the summary")
    parser.add_argument("--env", default="GaitTransition-v1", help="env id (default GaitTransition-v1)")
    parser.add_argument("--env-config", type=Path, default=None, help="YAML of env settings")
    parser.add_argument("--rollout-decisions", type=int, default=256, help="decisions per rollout, all envs")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    from gait_env.envs import register_envs
    from gait_env.envs.env_config import load_env_config

    register_envs()
    torch.set_num_threads(1)
    threadpool_limits(1)
    env_config = load_env_config(args.env_config)
    factories = build_variants(args.env, env_config, args.rollout_decisions, args.seed)
    variants: dict[str, Any] = {}
    start = time.perf_counter()
    try:
        for name, build in factories.items():
            variants[name] = build()
            variants[name].warm_up()
        print(f"variants ready in {time.perf_counter() - start:.1f} s")
        rows = run_rounds(variants, args.rounds, args.seconds)
    finally:
        for variant in variants.values():
            variant.close()
    summary = summarize(rows)
    print_table(summary)
    result = {
        "settings": {**{k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}},
        "cores": available_cores(),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine()},
        "summary": summary,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
