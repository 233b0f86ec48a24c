"""Deprecated: the training run moved to :mod:`baselines.training` (PPO and DQN), and the
hyperparameters to :mod:`baselines.hyperparams`. This module re-exports them for one release."""

from __future__ import annotations

import warnings

from baselines.hyperparams import Activation, NormalizeConfig, PolicyKwargs, PPOHyperparams, load_hyperparams
from baselines.run_files import BEST_DIR, BEST_MODEL_FILE, MODEL_FILE, VECNORMALIZE_FILE, atomic_save
from baselines.training import (
    DEFAULT_HYPERPARAMS_FILE,
    TrainArgs,
    make_env,
    make_vec_env,
    train,
    validate,
)

warnings.warn(
    "baselines.train_ppo is deprecated: import from baselines.training and baselines.hyperparams",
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
