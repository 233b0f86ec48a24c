"""The episode-seed splits of the GaitTransition envs (``configs/evaluation.yaml``), named once.

- ``train``: the streams of the training envs: env ``i`` of a run with seed ``s`` is seeded
  ``train.start + 100 s + i`` and draws every later episode from its own generator (the lower
  half of the range); ``gait-env collect --split train`` records the cost model's episodes
  ``reset(seed=S)`` from the upper half (:meth:`SeedSplits.collection_seeds`);
- ``validation``: episodes ``reset(seed=S)``, S in the range: model and hyperparameter choice,
  the training runs' evaluation callback and the learning curves;
- ``test``: the final comparison, which nothing was tuned on;
- ``controller_tuning``: the episodes the controller was tuned on, kept out of the others.

The ranges are checked to be disjoint (a training stream's later episodes come from its
generator, not from a seed, so they meet the other splits' episodes only by chance).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import cache
from pathlib import Path

from gait_env.config_loader import check_range, load, packaged_config
from gait_env.errors import ConfigError

DEFAULT_SPLITS_FILE = packaged_config("evaluation.yaml")
# Envs per training run that get seeds of their own: env i of run s is seeded start + STRIDE s + i.
TRAIN_SEED_STRIDE = 100


@dataclass(frozen=True)
class SeedRange:
    """Seeds ``start .. start + count - 1``."""

    start: int = 0
    count: int = 1

    def __post_init__(self) -> None:
        check_range("start", self.start, 0, 2**31)
        check_range("count", self.count, 1, 2**31)

    @property
    def stop(self) -> int:
        return self.start + self.count

    def seeds(self, n: int | None = None) -> list[int]:
        """The first ``n`` seeds (all of them if None); more than ``count`` is a ConfigError."""
        n = self.count if n is None else n
        if not 1 <= n <= self.count:
            raise ConfigError(f"asked for {n} seeds of a split of {self.count} (start {self.start})")
        return list(range(self.start, self.start + n))

    def overlaps(self, other: SeedRange) -> bool:
        return self.start < other.stop and other.start < self.stop


@dataclass(frozen=True)
class SeedSplits:
    """The four disjoint seed ranges (see the module docstring)."""

    train: SeedRange = field(default_factory=lambda: SeedRange(100_000_000, 10_000_000))
    validation: SeedRange = field(default_factory=lambda: SeedRange(20_000_000, 100))
    test: SeedRange = field(default_factory=lambda: SeedRange(30_000_000, 500))
    controller_tuning: SeedRange = field(default_factory=lambda: SeedRange(10_000, 600))

    def __post_init__(self) -> None:
        names = [f.name for f in fields(self)]
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                if getattr(self, a).overlaps(getattr(self, b)):
                    raise ConfigError(f"seed splits {a} and {b} overlap")

    def split(self, name: str) -> SeedRange:
        """The range called ``name``: train, validation or test (an unknown name is a ConfigError)."""
        if name not in (*EVALUATION_SPLITS, "train"):
            raise ConfigError(f"unknown seed split {name!r}; known: train, {', '.join(EVALUATION_SPLITS)}")
        return getattr(self, name)

    def collection_seeds(self, n: int) -> list[int]:
        """The first ``n`` episode seeds of the train split's upper half (the cost model's data)."""
        half = self.train.count // 2
        if not 1 <= n <= half:
            raise ConfigError(f"asked for {n} collection seeds; the train split's upper half holds {half}")
        start = self.train.start + half
        return list(range(start, start + n))

    def training_env_seed(self, run_seed: int, env_index: int) -> int:
        """The seed of training env ``env_index`` of the run with seed ``run_seed``."""
        if not 0 <= env_index < TRAIN_SEED_STRIDE:
            raise ConfigError(f"env index {env_index} outside [0, {TRAIN_SEED_STRIDE})")
        seed = self.train.start + TRAIN_SEED_STRIDE * run_seed + env_index
        if run_seed < 0 or seed >= self.train.start + self.train.count // 2:
            raise ConfigError(
                f"run seed {run_seed} is outside the train split "
                f"(at most {self.train.count // 2 // TRAIN_SEED_STRIDE - 1})"
            )
        return seed


# The splits an evaluation may name (``gait-env evaluate --split``).
EVALUATION_SPLITS: tuple[str, ...] = ("validation", "test")


@cache
def _load(path: str) -> SeedSplits:
    return load(SeedSplits, path)


def load_splits(path: str | Path | None = None) -> SeedSplits:
    """The splits of the YAML ``path`` (default ``configs/evaluation.yaml``)."""
    return _load(str(DEFAULT_SPLITS_FILE if path is None else path))
