"""``gait-env train``: train a PPO or DQN agent on a GaitTransition or GaitChoice env with stable-baselines3.

    gait-env train --algo ppo --env GaitTransition-v1 --seed 0 --out runs/ppo_v1
    gait-env train --algo ppo --env GaitChoice-v1 --seeds 0,1,2 --out runs/ppo_choice_v1
    gait-env train --algo ppo --seeds 0,1,2 --out runs/ppo_v1        # runs/ppo_v1/seed0, seed1, seed2
    gait-env train --algo dqn --seeds 0,1,2 --backend ray --address HEAD:6379 --out runs/dqn_v1

writes the run directory ``--out`` (model.zip, vecnormalize.pkl, best/, checkpoints/,
validation.json, tb/, config.yaml, summary.json; see :mod:`baselines.rl.training`); with
``--seeds`` one such directory per seed, ``OUT/seed<S>``, run one after another, or each as a
Ray task (``--backend ray``) holding its envs' CPUs. Then ``gait-env evaluate --policies
argmin,ppo:runs/ppo_v1`` compares it with the selectors (GaitChoice: ``--env GaitChoice-v1
--policies speed,ppo:runs/ppo_choice_v1/seed0``). Bad input (an unknown algorithm or env
id, a non-positive budget, a bad key in the hyperparameter file, a non-empty ``--out``) ends with
one error line and exit status 2, before anything is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gait_env.commands.options import finite_float
from gait_env.errors import UsageError

ALGOS: tuple[str, ...] = ("ppo", "dqn")  # baselines.rl.hyperparams.ALGOS (not imported: torch)
BACKENDS: tuple[str, ...] = ("serial", "ray")


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` -> [0, 1, 2]; anything else than non-negative integers is a UsageError."""
    try:
        seeds = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise UsageError(f"--seeds must be comma-separated integers, got {text!r}") from None
    if not seeds or any(s < 0 for s in seeds):
        raise UsageError(f"--seeds must be non-negative integers, got {text!r}")
    return seeds


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--algo", default="ppo", help=f"algorithm: {', '.join(ALGOS)} (default ppo)")
    parser.add_argument("--env", default="GaitTransition-v1", help="env id (default GaitTransition-v1)")
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        help="hyperparameters keyed by env id (default configs/ALGO.yaml)",
    )
    parser.add_argument(
        "--env-config",
        type=Path,
        default=None,
        help="env settings YAML (configs/env.yaml; GaitChoice: a GaitChoiceConfig YAML)",
    )
    parser.add_argument(
        "--timesteps", type=int, default=None, help="budget in decisions (default: the YAML's)"
    )
    parser.add_argument(
        "--n-envs", type=int, default=None, help="parallel envs (default: the YAML's, else 2 per core)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument(
        "--seeds",
        default=None,
        help="comma-separated seeds: one run per seed into OUT/seed<S> (replaces --seed)",
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="serial",
        help="with --seeds: serial (one run after another, default) or ray (each run a Ray task)",
    )
    parser.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="with --backend ray: the cluster (default: a local Ray)",
    )
    parser.add_argument(
        "--eval-freq", type=int, default=10_000, help="validate every N decisions, 0 = never (default 10000)"
    )
    parser.add_argument(
        "--eval-episodes", type=int, default=30, help="validation episodes per evaluation (default 30)"
    )
    parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=20_000,
        help="checkpoint every N decisions, 0 = never (default 20000)",
    )
    parser.add_argument(
        "--throughput-probe",
        type=finite_float,
        default=30.0,
        metavar="S",
        help="seconds of one env stepping alone before training, for summary.json's speedup "
        "(0 = none; default 30)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--quiet", action="store_true", help="no SB3 log tables")
    parser.add_argument("--out", type=Path, required=True, help="run directory (must not exist or be empty)")


def run(args: argparse.Namespace) -> int:
    if args.algo not in ALGOS:
        raise UsageError(f"unknown algorithm {args.algo!r}; known: {', '.join(ALGOS)}")
    if args.address is not None and args.backend != "ray":
        raise UsageError("--address is for --backend ray")
    if args.backend == "ray" and args.seeds is None:
        raise UsageError("--backend ray needs --seeds")
    seeds = None if args.seeds is None else parse_seeds(args.seeds)
    from baselines.rl.sweep import train_seeds
    from baselines.rl.training import TrainArgs, train

    train_args = TrainArgs(
        out_dir=args.out,
        algo=args.algo,
        env_id=args.env,
        hyperparams_file=args.config,
        env_config=args.env_config,
        total_timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        checkpoint_freq=args.checkpoint_freq,
        throughput_probe_s=args.throughput_probe,
        progress_bar=not args.no_progress,
        verbose=0 if args.quiet else 1,
    )
    summaries = (
        [train(train_args)] if seeds is None else train_seeds(train_args, seeds, args.backend, args.address)
    )
    for summary in summaries:
        speedup = summary["env_speedup_over_one_process"]
        print(
            f"{summary['algo']} seed {summary['seed']}: {summary['timesteps']} decisions in "
            f"{summary['wall_s']:.0f} s ({summary['decisions_per_s']:.2f} decisions/s training; "
            f"{summary['env_decisions_per_s']:.2f} inside the env steps"
            + ("" if speedup is None else f", {speedup:.2f}x one env process")
            + f"; {summary['n_envs']} env(s) on {summary['cores']} core(s))"
        )
    print(f"wrote {args.out}")
    return 0
