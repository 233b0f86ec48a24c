"""``gait-env collect``: every candidate's realized and predicted cost at each decision.

    gait-env collect --split train --episodes 300 --workers 2 --out runs/collect_train
    gait-env collect --from-evaluation runs/eval_test/evaluation.json --out runs/collect_test

runs the oracle (every candidate tried in a copy of the simulation, 1 s window) on the
episodes of a seed split (``configs/evaluation.yaml``; ``train`` takes its upper half, which no
training run's streams start from) and writes ``OUT/decisions.npz`` (observations, predicted
and realized costs per decision: :mod:`baselines.selection.decision_data`) with the evaluation it came
from (``OUT/evaluation.json``, ``OUT/evaluation.png``). ``--from-evaluation`` converts an
existing evaluation holding the oracle instead. The cost model is fitted on these files
(``gait-env fit-costmodel``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gait_env.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--split", choices=("train", "validation", "test"), default=None, help="seed split")
    parser.add_argument(
        "--episodes", type=int, default=None, help="episodes (default: the whole split; train: 300)"
    )
    parser.add_argument("--env", default="GaitTransition-v1", help="env id (default GaitTransition-v1)")
    parser.add_argument("--workers", type=int, default=1, help="episode processes (default 1)")
    parser.add_argument(
        "--from-evaluation", type=Path, default=None, help="an evaluation.json holding the oracle: convert it"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--out", type=Path, required=True, help="output directory")


def run(args: argparse.Namespace) -> int:
    from baselines.evaluation.collect import collect
    from baselines.selection.decision_data import DECISIONS_FILE, decisions_from_evaluation, read_evaluation
    from gait_env.envs.seed_splits import load_splits

    if (args.split is None) == (args.from_evaluation is None):
        raise UsageError("give one of --split and --from-evaluation")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    if args.from_evaluation is not None:
        data = decisions_from_evaluation(read_evaluation(args.from_evaluation))
        args.out.mkdir(parents=True, exist_ok=True)
        data.save(args.out / DECISIONS_FILE)
    else:
        if args.workers < 1:
            raise UsageError(f"--workers must be at least 1, got {args.workers}")
        splits = load_splits()
        if args.split == "train":
            seeds = splits.collection_seeds(300 if args.episodes is None else args.episodes)
        else:
            seeds = splits.split(args.split).seeds(args.episodes)
        data = collect(args.env, seeds[0], len(seeds), args.out, args.workers, progress=not args.no_progress)
    print(
        f"{len(data)} decisions of {len(set(data.seeds.tolist()))} episodes, "
        f"{data.predicted.shape[1]} candidates each; wrote {args.out / DECISIONS_FILE}"
    )
    return 0
