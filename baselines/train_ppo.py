"""Deprecated: the training run moved to :mod:`baselines.rl.training` (PPO and DQN), and the
hyperparameters to :mod:`baselines.rl.hyperparams`. This module re-exports them for one release
(it stays at this path: an old path itself, it goes with the others of :mod:`gait_env._moved`)."""

from __future__ import annotations

import warnings

from baselines.rl.hyperparams import (
    Activation,
    NormalizeConfig,
    PolicyKwargs,
    PPOHyperparams,
    load_hyperparams,
)
from baselines.rl.run_files import BEST_DIR, BEST_MODEL_FILE, MODEL_FILE, VECNORMALIZE_FILE, atomic_save
from baselines.rl.training import (
    DEFAULT_HYPERPARAMS_FILE,
    TrainArgs,
    make_env,
    make_vec_env,
    train,
    validate,
)

warnings.warn(
    "baselines.train_ppo is deprecated: import from baselines.rl.training and baselines.rl.hyperparams",
    DeprecationWarning,
    stacklevel=2,
)

__all__ = [
    "BEST_DIR",
    "BEST_MODEL_FILE",
    "DEFAULT_HYPERPARAMS_FILE",
    "MODEL_FILE",
    "VECNORMALIZE_FILE",
    "Activation",
    "NormalizeConfig",
    "PPOHyperparams",
    "PolicyKwargs",
    "TrainArgs",
    "atomic_save",
    "load_hyperparams",
    "make_env",
    "make_vec_env",
    "train",
    "validate",
]
