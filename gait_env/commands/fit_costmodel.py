"""``gait-env fit-costmodel``: fit the learned cost model ("learned eq. 16") and choose it on validation.

    gait-env fit-costmodel --train runs/collect_train --validation runs/collect_val --out models/costmodel

fits scikit-learn's gradient boosting to every candidate's realized regret on the training
decisions (``gait-env collect``), for each setting of a small grid (``--grid``), and keeps the
setting of least mean regret on the validation decisions; writes ``OUT/costmodel.pkl`` and
``OUT/card.json`` (the grid's results, the chosen setting, argmin's regret on the same
decisions, the data's size, the library's version). ``gait-env evaluate --policies
costmodel:OUT`` then runs it in the env.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path
from typing import Any

from gait_env.errors import UsageError
from gait_env.io import source_commit

GRIDS: tuple[str, ...] = ("small", "one")


def grid(name: str) -> list[Any]:
    """The settings searched: ``small`` (2 targets x 2 learning rates x 2 tree sizes), ``one``."""
    from baselines.selection.cost_model import CostModelParams

    if name == "one":
        return [CostModelParams()]
    return [
        CostModelParams(target=t, learning_rate=lr, max_leaf_nodes=leaves)
        for t in ("regret", "log1p_regret")
        for lr in (0.05, 0.1)
        for leaves in (15, 31)
    ]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--train", type=Path, required=True, help="training decisions (gait-env collect)")
    parser.add_argument(
        "--validation", type=Path, required=True, help="validation decisions (gait-env collect)"
    )
    parser.add_argument("--grid", choices=GRIDS, default="small", help="settings searched (default small)")
    parser.add_argument("--seed", type=int, default=0, help="the regressor's seed (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="model directory")


def run(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("sklearn") is None:
        raise UsageError("fit-costmodel needs scikit-learn: pip install gait_env[rl]")
    from dataclasses import asdict

    import sklearn

    from baselines.selection.cost_model import argmin_choices, decision_scores, search
    from baselines.selection.decision_data import DecisionData, state_width

    if args.out.exists() and (not args.out.is_dir() or any(args.out.iterdir())):
        raise UsageError(f"--out {args.out} exists and is not an empty directory")
    train, validation = DecisionData.load(args.train), DecisionData.load(args.validation)
    width = train.observations.shape[1]
    num_gaits = (width - state_width(0)) // 2
    if validation.observations.shape[1] != width or validation.predicted.shape[1] != train.predicted.shape[1]:
        raise UsageError("the training and validation decisions come from envs of different shapes")
    overlap = set(train.seeds.tolist()) & set(validation.seeds.tolist())
    if overlap:
        raise UsageError(f"training and validation decisions share {len(overlap)} episodes")
    start = time.perf_counter()
    model, results = search(train, validation, grid(args.grid), num_gaits, args.seed)
    chosen = decision_scores(model.choose(validation.observations, validation.predicted), validation)
    card = {
        "kind": "costmodel",
        "algorithm": "sklearn HistGradientBoostingRegressor of each candidate's realized regret",
        "params": asdict(model.params),
        "seed": args.seed,
        "grid": args.grid,
        "search": results,
        "validation": {
            "costmodel": chosen,
            "argmin": decision_scores(argmin_choices(validation), validation),
        },
        "data": {
            "train": {
                "path": str(args.train),
                "decisions": len(train),
                "episodes": len(set(train.seeds.tolist())),
            },
            "validation": {
                "path": str(args.validation),
                "decisions": len(validation),
                "episodes": len(set(validation.seeds.tolist())),
            },
        },
        "search_wall_s": time.perf_counter() - start,
        "sklearn_version": sklearn.__version__,
        "machine": platform.platform(),
        "commit": source_commit(),
    }
    model.save(args.out, card)
    print(
        f"chosen {asdict(model.params)}: validation regret {chosen['mean_regret']:.3f} "
        f"against argmin's {card['validation']['argmin']['mean_regret']:.3f}; wrote {args.out}"
    )
    return 0
