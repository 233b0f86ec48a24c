"""``gait-env compare``: evaluated policies against a reference (argmin, eq. 16, by default), with
bootstrap CIs; a figure.

    gait-env compare --evaluations eval/evaluation.json,eval_ppo/evaluation.json \\
        --models ppo0=ppo:runs/ppo/seed0,blind=ppo:runs/blind \\
        --groups "ppo=ppo:seed0+ppo:seed1+ppo:seed2" --out cmp

combines the evaluation.json files (runs of ``gait-env evaluate`` on the same seeds) and writes
``cmp/comparison.json`` (everything: :func:`baselines.analysis.comparison.compare`), ``cmp/comparison.md``
(the tables, for the README) and ``cmp/paired_differences.png`` (each policy's paired return
difference to the reference with its 95% CI); it prints the markdown. ``--reference LABEL``
pairs every policy with LABEL instead of argmin (GaitChoice: ``--reference speed``, the
GaitTransition speed schedule). ``--models`` replays trained
models offline at the oracle's recorded decisions (a model of 24 observation entries, trained on
GaitTransitionBlind-v1, is given the first 24 of the recorded 34). ``--groups`` names the labels
of one learner's training seeds, for the IQM over them. Bad input (a missing file, evaluations
on different seeds, a reference not among the evaluated policies, an unknown label in --groups, a
missing model) ends with one error line and exit status 2, before anything is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gait_env.errors import UsageError

BLIND_ENV_ID = "GaitTransitionBlind-v1"
MIN_RESAMPLES = 100  # fewer make the interval's ends noise


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--evaluations",
        required=True,
        metavar="FILE[,FILE...]",
        help="evaluation.json files of gait-env evaluate on the same seeds, comma-separated",
    )
    parser.add_argument(
        "--models",
        default=None,
        metavar="LABEL=ppo:PATH,...",
        help="trained models (ppo:, dqn: or costmodel:PATH) to replay offline at the oracle's decisions",
    )
    parser.add_argument(
        "--groups",
        default=None,
        metavar="NAME=LABEL+LABEL+...;...",
        help="evaluated policies that are one learner's training seeds, for the IQM over them",
    )
    parser.add_argument(
        "--reference",
        default="argmin",
        metavar="LABEL",
        help="the evaluated policy every other is paired with (default argmin; GaitChoice: speed)",
    )
    parser.add_argument(
        "--resamples",
        type=int,
        default=None,
        metavar="N",
        help="bootstrap resamples of every CI (default 10000)",
    )
    parser.add_argument("--out", type=Path, required=True, help="output directory")


def parse_groups(text: str | None) -> dict[str, list[str]]:
    """``"ppo=a+b;dqn=c+d"`` -> ``{"ppo": ["a", "b"], "dqn": ["c", "d"]}``."""
    groups: dict[str, list[str]] = {}
    for item in (part.strip() for part in (text or "").split(";")):
        if not item:
            continue
        name, sep, members = item.partition("=")
        name = name.strip()
        labels = [m.strip() for m in members.split("+") if m.strip()]
        if not sep or not name or not labels:
            raise UsageError(f"--groups takes NAME=LABEL+LABEL+...;..., got {item!r}")
        if name in groups:
            raise UsageError(f"--groups names the group {name!r} twice")
        if len(set(labels)) != len(labels):
            raise UsageError(f"--groups: group {name!r} names a policy twice")
        groups[name] = labels
    return groups


def parse_models(text: str | None) -> dict[str, Any]:
    """``"a=ppo:runs/a,b=dqn:runs/b"`` -> label -> :class:`baselines.selection.policies.PolicySpec`
    (the model file found; a missing one is a UsageError)."""
    from baselines.analysis.comparison import ARGMIN
    from baselines.selection.policies import parse_policies

    models: dict[str, Any] = {}
    for item in (part.strip() for part in (text or "").split(",")):
        if not item:
            continue
        label, sep, policy = item.partition("=")
        label = label.strip()
        if not sep or not label or not policy.strip():
            raise UsageError(f"--models takes LABEL=ppo:PATH,..., got {item!r}")
        if label == ARGMIN:
            raise UsageError(
                f"--models: {ARGMIN!r} is argmin's own offline chooser; give the model another label"
            )
        if label in models:
            raise UsageError(f"--models names {label!r} twice")
        (spec,) = parse_policies(policy.strip())
        if spec.path is None:
            raise UsageError(
                f"--models takes trained models (ppo:, dqn: or costmodel:PATH), got {policy.strip()!r}"
            )
        models[label] = spec
    return models


def _model_width(path: Path) -> int:
    """The observation width a saved SB3 model expects (read from its zip, no env needed)."""
    try:
        from stable_baselines3.common.save_util import load_from_zip_file
    except ImportError:
        raise UsageError("--models needs stable-baselines3 (pip install gait_env[rl])") from None
    try:
        data, _, _ = load_from_zip_file(path, load_data=True, device="cpu")
        return int(data["observation_space"].shape[0])
    except Exception as exc:
        raise UsageError(f"cannot read the model {path}: {exc}") from None


def _make_env(env_id: str, env_kwargs: dict[str, Any]) -> Any:
    import gymnasium

    from gait_env.envs import register_envs

    register_envs()
    if env_id not in gymnasium.registry:
        raise UsageError(f"env id {env_id!r} of the oracle's evaluation is not registered; --models needs it")
    config = env_kwargs.get("config")
    # The spaces may depend on the settings (the number of candidates): the evaluation's YAML if at hand.
    kwargs = {"config": config} if isinstance(config, str) and Path(config).is_file() else {}
    return gymnasium.make(env_id, **kwargs)


def build_choosers(models: dict[str, Any], combined: dict[str, Any]) -> dict[str, Any]:
    """label -> :class:`baselines.selection.policies.SB3Policy` for each model, checked against the spaces
    of a real env: the oracle's env id for a model as wide as the recorded observations, the
    Blind id for a narrower one (each env made once)."""
    from baselines.analysis.offline_decisions import find_oracle, recorded_decisions
    from baselines.selection.policies import COSTMODEL_ALGO, SB3Policy

    if not models:
        return {}
    policies = combined["policies"]
    oracle = find_oracle(policies)
    if oracle is None:
        raise UsageError("--models needs an oracle's recorded decisions: no evaluation holds them")
    decisions = recorded_decisions(policies[oracle]["episodes"])
    width = decisions[0].observation.size
    if width == 0:
        raise UsageError(
            f"{policies[oracle]['source']}: the oracle recorded no observations (an older evaluation.json); "
            "rerun evaluate for --models"
        )
    envs: dict[str, Any] = {}
    choosers: dict[str, Any] = {}
    try:
        for label, spec in models.items():
            if spec.algo == COSTMODEL_ALGO:
                from baselines.selection.cost_model import CostModel, CostModelSelector

                # It reads the state part of either id's observation and the raw predicted costs.
                choosers[label] = CostModelSelector(CostModel.load(spec.path))
                continue
            model_width = _model_width(spec.path)
            if model_width == width:
                env_id = policies[oracle]["env_id"]
            elif model_width < width:
                env_id = BLIND_ENV_ID
            else:
                raise UsageError(
                    f"--models {label}: the model expects {model_width} observation entries, "
                    f"the oracle recorded {width}"
                )
            if env_id not in envs:
                envs[env_id] = _make_env(env_id, policies[oracle]["env_kwargs"] or {})
            choosers[label] = SB3Policy(spec.path, envs[env_id], spec.algo)
    finally:
        for env in envs.values():
            env.close()
    return choosers


def run(args: argparse.Namespace) -> int:
    from baselines.analysis.bootstrap import DEFAULT_RESAMPLES
    from baselines.analysis.comparison import check_groups, check_reference, compare, load_evaluations
    from baselines.analysis.comparison_report import markdown_report

    paths = [Path(p.strip()) for p in args.evaluations.split(",") if p.strip()]
    resamples = DEFAULT_RESAMPLES if args.resamples is None else args.resamples
    if resamples < MIN_RESAMPLES:
        raise UsageError(f"--resamples must be at least {MIN_RESAMPLES}, got {resamples}")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    combined = load_evaluations(paths)
    policies = combined["policies"]
    try:
        check_reference(args.reference, list(policies))
    except UsageError as exc:
        raise UsageError(f"{exc} (in {', '.join(map(str, paths))}; choose one with --reference)") from None
    groups = parse_groups(args.groups)
    check_groups(groups, list(policies))
    choosers = build_choosers(parse_models(args.models), combined)
    comparison = compare(combined, choosers, groups, n_resamples=resamples, reference=args.reference)
    # Everything is computed: only now is anything written (each file through a rename).
    from baselines.analysis.comparison_plot import plot_paired_differences
    from gait_env.commands.report_files import write_report

    write_report(
        args.out,
        "comparison",
        comparison,
        markdown_report(comparison),
        plot_paired_differences,
        "paired_differences.png",
    )
    return 0
