"""``gait-env train``: train a PPO agent on a GaitTransition env with stable-baselines3.

    gait-env train --algo ppo --env GaitTransition-v0 --timesteps 8192 --seed 0 --out runs/ppo_v0

writes the run directory ``--out`` (model.zip, vecnormalize.pkl, best/, checkpoints/, eval/,
tb/, config.yaml, summary.json; see :mod:`baselines.train_ppo`); then
``gait-env evaluate --policies argmin,ppo:runs/ppo_v0`` compares it with the selectors. Bad
input (an unknown algorithm or env id, a non-positive budget, a bad key in the hyperparameter
file, a non-empty ``--out``) ends with one error line and exit status 2, before anything is
written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gait_env.errors import UsageError

ALGOS: tuple[str, ...] = ("ppo",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algo", default="ppo", help=f"algorithm: {', '.join(ALGOS)} (default ppo)")
    parser.add_argument("--env", default="GaitTransition-v0", help="env id (default GaitTransition-v0)")
    parser.add_argument(
        "--config", type=Path, default=None, help="hyperparameters keyed by env id (default configs/ppo.yaml)"
    )
    parser.add_argument("--env-config", type=Path, default=None, help="env settings YAML (configs/env.yaml)")
    parser.add_argument(
        "--timesteps", type=int, default=None, help="budget in decisions (default: the YAML's)"
    )
    parser.add_argument(
        "--n-envs", type=int, default=None, help="parallel envs (default: the YAML's; it says one per core)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument(
        "--eval-freq", type=int, default=1024, help="evaluate every N decisions, 0 = never (default 1024)"
    )
    parser.add_argument("--eval-episodes", type=int, default=5, help="episodes per evaluation (default 5)")
    parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=2048,
        help="checkpoint every N decisions, 0 = never (default 2048)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--quiet", action="store_true", help="no SB3 log tables")
    parser.add_argument("--out", type=Path, required=True, help="run directory (must not exist or be empty)")


def run(args: argparse.Namespace) -> int:
    if args.algo not in ALGOS:
        raise UsageError(f"unknown algorithm {args.algo!r}; known: {', '.join(ALGOS)}")
    from baselines.train_ppo import TrainArgs, train

    summary = train(
        TrainArgs(
            out_dir=args.out,
            env_id=args.env,
            hyperparams_file=args.config,
            env_config=args.env_config,
            total_timesteps=args.timesteps,
            n_envs=args.n_envs,
            seed=args.seed,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            checkpoint_freq=args.checkpoint_freq,
            progress_bar=not args.no_progress,
            verbose=0 if args.quiet else 1,
        )
    )
    print(
        f"trained {summary['timesteps']} decisions in {summary['wall_s']:.0f} s "
        f"({summary['decisions_per_s']:.2f} decisions/s; "
        f"{summary['env_decisions_per_s']:.2f} inside the env steps, "
        f"{summary['n_envs']} env(s) on {summary['cores']} core(s)); wrote {args.out}"
    )
    return 0
