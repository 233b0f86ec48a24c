"""One training run per seed (``gait-env train --seeds``): one after another, or as Ray tasks."""

from __future__ import annotations

import dataclasses

from baselines.rl.training import TrainArgs, train, validate
from gait_env.errors import ConfigError


def train_seeds(
    args: TrainArgs, seeds: list[int], backend: str = "serial", address: str | None = None
) -> list[dict]:
    """One run per seed into ``args.out_dir / f"seed{s}"``, one after another (``serial``) or as
    Ray tasks (``ray``: :mod:`baselines.rl.ray_training`); the summaries in seed order."""
    if not seeds:
        raise ConfigError("no seed given")
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"a seed is given twice: {seeds}")
    runs = [dataclasses.replace(args, seed=s, out_dir=args.out_dir / f"seed{s}") for s in seeds]
    for run in runs:
        validate(run)
    if backend == "serial":
        return [train(run) for run in runs]
    if backend == "ray":
        from baselines.rl.ray_training import train_on_ray  # imports ray only when asked for

        return train_on_ray(runs, address)
    raise ConfigError(f"unknown backend {backend!r}; known: serial, ray")
