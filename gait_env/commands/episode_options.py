"""The options of the commands that run one env episode under one policy (``video``, ``trace``):
``--policy``, ``--seed``, ``--env`` and ``--config``, and their checks."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from gait_env.errors import UsageError

if TYPE_CHECKING:
    from baselines.selection.policies import PolicySpec
    from gait_env.envs.env_config import EnvConfig


def add_episode_arguments(parser: argparse.ArgumentParser) -> None:
    """``--policy``, ``--seed``, ``--env`` and ``--config``."""
    parser.add_argument(
        "--policy", default="argmin", help="argmin, oracle, random, fixed or ppo:PATH (default argmin)"
    )
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    parser.add_argument("--env", default="GaitTransition-v1", help="env id (default GaitTransition-v1)")
    parser.add_argument("--config", type=Path, default=None, help="env settings YAML (e.g. configs/env.yaml)")


def check_seed(args: argparse.Namespace) -> None:
    """``--seed`` is non-negative (checked before anything is imported or built)."""
    if args.seed < 0:
        raise UsageError(f"--seed must be non-negative, got {args.seed}")


@dataclass(frozen=True)
class EpisodeChoice:
    """The checked options: the one policy, the env id (registered) and the env's settings
    (None: the env's defaults)."""

    policy: PolicySpec
    env_id: str
    config: EnvConfig | None


def resolve_episode(args: argparse.Namespace) -> EpisodeChoice:
    """Check ``--policy`` (exactly one), ``--env`` (a registered id) and load ``--config``."""
    import gymnasium

    from baselines.evaluation.evaluate import parse_policies
    from gait_env.envs import register_envs
    from gait_env.envs.env_config import load_env_config

    register_envs()
    specs = parse_policies(args.policy)
    if len(specs) != 1:
        raise UsageError(f"--policy takes one policy, got {args.policy!r}")
    if args.env not in gymnasium.registry:
        raise UsageError(f"unknown env id {args.env!r}")
    config = None if args.config is None else load_env_config(args.config)
    return EpisodeChoice(specs[0], args.env, config)
