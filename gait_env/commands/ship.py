"""``gait-env ship``: copy a trained selector into ``models/<name>/`` with its card.

    gait-env ship --model runs/ppo/seed0/best --name ppo_v1_seed0 \\
        --validation runs/eval_val/evaluation.json:ppo:seed0/best \\
        --test runs/eval_test/evaluation.json:ppo:seed0/best

``--model`` is a run's model directory (the run itself for its final model, ``RUN/best`` for its
best validation checkpoint) or a cost model directory. ``--validation`` and ``--test`` name an
evaluation file and the policy's label in it (``FILE:LABEL``). The card
(:mod:`baselines.analysis.model_card`) gives the env id, algorithm, hyperparameters, budget, seed, wall
time, decisions per second, machine and commit, with the validation and test results and the
returns of three test episodes that ``tests/test_shipped_models.py`` replays. Nothing is
written if any input is bad (the directory appears complete or not at all).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gait_env.errors import UsageError


def _evaluation(text: str) -> tuple[dict, str]:
    path, sep, label = text.partition(".json:")
    if not sep or not label:
        raise UsageError(f"expected FILE.json:LABEL, got {text!r}")
    from baselines.analysis.comparison import read_evaluation

    return read_evaluation(Path(path + ".json")), label


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--model", type=Path, required=True, help="the model directory (RUN, RUN/best, a cost model)"
    )
    parser.add_argument("--name", required=True, help="the shipped model's name (models/NAME)")
    parser.add_argument(
        "--validation", required=True, help="FILE.json:LABEL, the model's validation evaluation"
    )
    parser.add_argument("--test", required=True, help="FILE.json:LABEL, the model's test evaluation")
    parser.add_argument(
        "--models-root", type=Path, default=Path("models"), help="where models go (default models)"
    )


def run(args: argparse.Namespace) -> int:
    from baselines.analysis.model_card import ship

    if not args.model.is_dir():
        raise UsageError(f"--model {args.model} is not a directory")
    if not args.name or "/" in args.name or args.name.startswith("."):
        raise UsageError(f"--name {args.name!r} must be a plain directory name")
    target = ship(
        args.model, args.name, args.models_root, _evaluation(args.validation), _evaluation(args.test)
    )
    print(f"wrote {target}")
    return 0
