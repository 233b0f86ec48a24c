"""``gait-env evaluate``: every policy on the same held-out seeded episodes; a table, JSON and a chart.

    gait-env evaluate --policies argmin,oracle,random,fixed,ppo:runs/ppo --episodes 50 --seed 1000 --out eval

writes ``eval/evaluation.json`` and ``eval/evaluation.png`` and prints the table (mean ± std
over the episodes of return, realized tracking cost, falls, cost of transport and wall time
per decision). ``--workers N`` runs the episodes in N spawned processes: the same JSON as one
worker, seed for seed, apart from the timings (the keys listed in its ``timing_keys``, and
``timing``). ``--oracle-workers N`` has the oracle try each decision's candidates in N processes
(by default the cores the episode workers leave free: with ``--workers`` at the core count, the
oracle stays serial). ``--backend ray [--address ADDR]`` spreads the episodes over a Ray cluster (with no
address, a local one; ``pip install gait_env[ray]``). Bad input (an unknown policy, a missing
model, a bad env id or config) ends with one error line and exit status 2, before anything is
written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gait_env.errors import UsageError

DEFAULT_POLICIES = "argmin,oracle,random,fixed"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--policies",
        default=DEFAULT_POLICIES,
        help=f"comma-separated: argmin, oracle, random, fixed, ppo:PATH (default {DEFAULT_POLICIES}); "
        "for --env GaitChoice-v1: speed, cot, argmin, oracle, random, ppo:PATH",
    )
    parser.add_argument(
        "--episodes", type=int, default=None, help="episodes per policy (default 5, or the whole --split)"
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="first episode seed; seeds S .. S+N-1 (default 1000)"
    )
    parser.add_argument(
        "--split",
        choices=("validation", "test"),
        default=None,
        help="the episodes of this seed split of configs/evaluation.yaml (the first --episodes of it)",
    )
    parser.add_argument("--env", default="GaitTransition-v1", help="env id (default GaitTransition-v1)")
    parser.add_argument("--config", type=Path, default=None, help="env settings YAML (e.g. configs/env.yaml)")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes running the episodes (default 1; with Ray, one per CPU of the cluster); "
        "results do not depend on it, timings aside",
    )
    parser.add_argument(
        "--oracle-workers",
        type=int,
        default=None,
        metavar="N",
        help="processes trying the oracle's candidates at each decision (default: the cores the "
        "episode workers leave free, cores // --workers, so 1 - serial - when the episodes use "
        "every core; 1 with Ray); results do not depend on it, timings aside",
    )
    parser.add_argument(
        "--backend",
        choices=("process", "ray"),
        default="process",
        help="process: a local process pool (default); ray: a Ray cluster (pip install gait_env[ray])",
    )
    parser.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="with --backend ray: the cluster's address, e.g. HEAD:6379 (default: start a local Ray)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    import gymnasium

    from baselines.evaluation.evaluate import evaluate, parse_policies, write_outputs
    from gait_env.envs import load_settings, register_envs

    register_envs()
    specs = parse_policies(args.policies)
    if args.split is not None:
        from gait_env.envs.seed_splits import load_splits

        if args.seed is not None:
            raise UsageError("--seed and --split exclude each other: a split names its seeds")
        split = load_splits().split(args.split)
        args.seed = split.start
        if args.episodes is None:
            args.episodes = split.count
        if args.episodes > split.count:
            raise UsageError(f"--episodes {args.episodes} exceeds the {args.split} split's {split.count}")
    args.episodes = 5 if args.episodes is None else args.episodes
    args.seed = 1000 if args.seed is None else args.seed
    if args.episodes < 1:
        raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.oracle_workers is not None and args.oracle_workers < 1:
        raise UsageError(f"--oracle-workers must be at least 1, got {args.oracle_workers}")
    if args.address is not None and args.backend != "ray":
        raise UsageError("--address is for --backend ray")
    if args.backend == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise UsageError("--backend ray needs ray: pip install gait_env[ray]")
    if args.seed < 0:
        raise UsageError(f"--seed must be non-negative, got {args.seed}")
    if args.env not in gymnasium.registry:
        known = ", ".join(
            sorted(k for k in gymnasium.registry if k.startswith(("GaitTransition", "GaitChoice")))
        )
        raise UsageError(f"unknown env id {args.env!r}; known: {known}")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    env_kwargs = {} if args.config is None else {"config": load_settings(args.env, args.config)}
    evaluation = evaluate(
        specs,
        args.env,
        args.episodes,
        args.seed,
        env_kwargs,
        progress=not args.no_progress,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        oracle_workers=args.oracle_workers,
    )
    if args.config is not None:
        evaluation["env_kwargs"] = {"config": str(args.config)}
    json_path, png_path = write_outputs(evaluation, args.out)
    print(format_table(evaluation))
    print()
    print(format_transitions(evaluation))
    print(f"wrote {json_path} and {png_path}")
    return 0


def format_table(evaluation: dict[str, Any]) -> str:
    """A text table: one row per policy, mean +- std of each metric."""
    from baselines.evaluation.evaluate import METRICS

    header = ["policy", *METRICS]
    rows = [header]
    for label, result in evaluation["policies"].items():
        row = [label]
        for metric in METRICS:
            cell = result["summary"][metric]
            mean, std = cell["mean"], cell["std"]
            row.append("n/a" if mean is None else f"{mean:.4g} ± {std:.2g}")
        rows.append(row)
    return _aligned(rows)


def format_transitions(evaluation: dict[str, Any]) -> str:
    """A text table per switch: each policy's falls after it, and, for a policy that tried every
    candidate (the oracle), the decisions where some candidate fell and the share that fell."""
    policies = evaluation["policies"]
    names: list[str] = []
    for result in policies.values():
        names += [n for n in result["summary"]["by_transition"] if n not in names]
    tried = [label for label, r in policies.items() if "candidate_spread" in r["summary"]]
    header = ["switch", *(f"{label} falls" for label in policies)]
    header += [f"{label}: decisions with a falling candidate" for label in tried]
    rows = [header]
    for name in names:
        row = [name]
        for result in policies.values():
            row.append(str(result["summary"]["by_transition"].get(name, {}).get("falls", 0)))
        for label in tried:
            cell = policies[label]["summary"]["by_transition"].get(name, {})
            if "falling_candidate_share" in cell:
                share = cell["falling_candidate_share"]
                row.append(
                    f"{cell['with_falling_candidate']} of {cell['decisions']} ({share:.0%} of candidates)"
                )
            else:
                row.append("n/a")
        rows.append(row)
    return _aligned(rows)


def _aligned(rows: list[list[str]]) -> str:
    """Rows of cells as plain aligned text, a rule under the first."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
