"""Gymnasium environments of the project, registered by :func:`register_envs`.

``import gait_env`` calls :func:`register_envs`, so that ``gymnasium.make("GaitTransition-v1")``
needs no other import (and ``gymnasium.make("gait_env:GaitTransition-v1")`` works in a fresh
interpreter). This module imports only Gymnasium: the env (MuJoCo, the MPC) loads when made.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

ENV_IDS: tuple[str, ...] = ("GaitTransition-v1", "GaitTransitionBlind-v1")
ENTRY_POINT = "gait_env.envs.gait_transition:GaitTransitionEnv"
# An episode of 12 s holds a handful of decisions; min_dwell_s bounds them, this bounds them again.
MAX_EPISODE_STEPS = 64
# GaitChoice: which gait and when (gait_env.envs.choice.gait_choice); a decision every 0.26 s, 47 in 12 s.
CHOICE_ENV_IDS: tuple[str, ...] = ("GaitChoice-v1", "GaitChoiceBlind-v1")
CHOICE_ENTRY_POINT = "gait_env.envs.choice.gait_choice:GaitChoiceEnv"
CHOICE_MAX_EPISODE_STEPS = 64
# Every id this package registers (a learner may train on any of them).
ALL_ENV_IDS: tuple[str, ...] = ENV_IDS + CHOICE_ENV_IDS


def is_choice_id(env_id: str) -> bool:
    """Whether ``env_id`` is one of the GaitChoice ids."""
    return env_id in CHOICE_ENV_IDS


def load_settings(env_id: str, path: str | Path | None = None) -> Any:
    """The settings object of ``env_id``'s env from the YAML file ``path`` (None: the defaults): a
    :class:`~gait_env.envs.choice.gait_choice_config.GaitChoiceConfig` for the GaitChoice ids, an
    :class:`~gait_env.envs.env_config.EnvConfig` for the GaitTransition ids. A bad key or value
    is a ConfigError naming it."""
    if is_choice_id(env_id):
        from gait_env.envs.choice.gait_choice_config import load_choice_config

        return load_choice_config(path)
    from gait_env.envs.env_config import load_env_config

    return load_env_config(path)


def register_envs() -> None:
    """Register ``GaitTransition-v1``, ``GaitTransitionBlind-v1``, ``GaitChoice-v1`` and
    ``GaitChoiceBlind-v1`` (idempotent).

    v0 is no longer registered: ``gymnasium.make("GaitTransition-v0")`` raises Gymnasium's
    ``DeprecatedEnv``, which names v1. The version policy is in the env card
    (:class:`gait_env.envs.gait_transition.GaitTransitionEnv`, "Version History").
    """
    import gymnasium

    kwargs = {"GaitTransition-v1": {}, "GaitTransitionBlind-v1": {"observe_costs": False}}
    for env_id in ENV_IDS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id, entry_point=ENTRY_POINT, max_episode_steps=MAX_EPISODE_STEPS, kwargs=kwargs[env_id]
            )
    choice_kwargs = {"GaitChoice-v1": {}, "GaitChoiceBlind-v1": {"observe_costs": False}}
    for env_id in CHOICE_ENV_IDS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point=CHOICE_ENTRY_POINT,
                max_episode_steps=CHOICE_MAX_EPISODE_STEPS,
                kwargs=choice_kwargs[env_id],
            )
