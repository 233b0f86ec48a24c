"""Gymnasium environments of the project, registered by :func:`register_envs`.

``import gait_env`` calls :func:`register_envs`, so that ``gymnasium.make("GaitTransition-v1")``
needs no other import (and ``gymnasium.make("gait_env:GaitTransition-v1")`` works in a fresh
interpreter). This module imports only Gymnasium: the env (MuJoCo, the MPC) loads when made.
"""

from __future__ import annotations

ENV_IDS: tuple[str, ...] = ("GaitTransition-v1", "GaitTransitionBlind-v1")
ENTRY_POINT = "gait_env.envs.gait_transition:GaitTransitionEnv"
# An episode of 12 s holds a handful of decisions; min_dwell_s bounds them, this bounds them again.
MAX_EPISODE_STEPS = 64
# GaitChoice: which gait and when (gait_env.envs.choice.gait_choice); a decision every 0.26 s, 47 in 12 s.
CHOICE_ENV_IDS: tuple[str, ...] = ("GaitChoice-v1", "GaitChoiceBlind-v1")
CHOICE_ENTRY_POINT = "gait_env.envs.choice.gait_choice:GaitChoiceEnv"
CHOICE_MAX_EPISODE_STEPS = 64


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
