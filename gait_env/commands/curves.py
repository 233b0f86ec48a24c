"""``gait-env curves``: learning curves of training runs, with their reference and the oracle as lines.

    gait-env curves --runs "ppo=runs/ppo/seed0+runs/ppo/seed1;dqn=runs/dqn/seed0" \\
        --oracle runs/collect_val/evaluation.json --out docs/learning

reads each run's ``validation.json`` and writes ``OUT/curves.png`` (validation return against
decisions, the mean over each learner's seeds with a 95% CI band) and ``OUT/curves.json`` (the
curves, and each run's wall time to its reference's validation return: argmin's, or on the
GaitChoice envs the speed schedule's). ``--oracle`` is an evaluation
holding the oracle on the validation episodes (``gait-env collect --split validation`` writes
one). Bad input (a run without ``validation.json``, runs validated on other episodes or against
other references) is one error line and exit status 2, before anything is written.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gait_env.errors import UsageError


def parse_groups(text: str) -> dict[str, list[Path]]:
    """``"ppo=a+b;dqn=c"`` -> {"ppo": [a, b], "dqn": [c]}."""
    groups: dict[str, list[Path]] = {}
    for part in (p.strip() for p in text.split(";")):
        if not part:
            continue
        name, sep, dirs = part.partition("=")
        if not sep or not name.strip() or not dirs.strip():
            raise UsageError(f"--runs expects NAME=DIR+DIR;NAME=DIR, got {part!r}")
        groups[name.strip()] = [Path(d.strip()) for d in dirs.split("+") if d.strip()]
    if not groups:
        raise UsageError("--runs names no run")
    return groups


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--runs", required=True, help="learners and their run directories: NAME=DIR+DIR;NAME=DIR"
    )
    parser.add_argument("--oracle", type=Path, default=None, help="an evaluation.json holding the oracle")
    parser.add_argument("--out", type=Path, required=True, help="output directory")


def run(args: argparse.Namespace) -> int:
    from baselines.analysis.learning_curves import curve_summary, oracle_mean, plot_curves, read_curve

    groups = {name: [read_curve(d) for d in dirs] for name, dirs in parse_groups(args.runs).items()}
    seeds = {tuple(c["seeds"]) for curves in groups.values() for c in curves}
    if len(seeds) != 1:
        raise UsageError("the runs were validated on different episodes: their curves do not compare")
    (episode_seeds,) = seeds
    oracle = None
    if args.oracle is not None:
        from baselines.analysis.comparison import read_evaluation

        oracle = oracle_mean(read_evaluation(args.oracle), list(episode_seeds))
        if oracle is None:
            raise UsageError(f"{args.oracle} holds no oracle on every validation episode of the runs")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    summary = curve_summary(groups)
    args.out.mkdir(parents=True, exist_ok=True)
    plot_curves(summary, oracle, args.out / "curves.png", len(episode_seeds))
    tmp = args.out / ".curves.json.tmp"
    tmp.write_text(
        json.dumps(
            {"oracle_mean_return": oracle, "seeds": list(episode_seeds), "learners": summary}, indent=1
        )
    )
    tmp.replace(args.out / "curves.json")
    for name, s in summary.items():
        ref = s["reference"]
        for r in s["runs"]:
            first = r[f"first_at_{ref}"]
            reached = (
                "never" if first is None else f"{first['decisions']} decisions, {first['train_wall_s']:.0f} s"
            )
            print(f"{name} seed {r['seed']}: {ref}'s validation return reached at {reached}")
    print(f"wrote {args.out / 'curves.png'} and {args.out / 'curves.json'}")
    return 0
