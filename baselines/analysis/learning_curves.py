"""Learning curves of training runs: validation return against decisions, over seeds.

Each run directory holds ``validation.json`` (:mod:`baselines.rl.validation`): the policy's return on
the same validation episodes at every evaluation, and its reference's on them (argmin, eq. 16, on
the GaitTransition envs; the speed schedule, ``speed``, on the GaitChoice envs). Runs of one
learner (its seeds) are grouped; the figure shows, per learner, the mean over its seeds at each
evaluation with a 95% CI band (a bootstrap over seeds of the seed means, ``scipy.stats.bootstrap``;
no band with one seed), the reference's mean return as a line, and the oracle's on the same
episodes as another (from an evaluation holding the oracle on the validation split, if given).
:func:`curve_summary` also gives each run's wall time to the reference's validation return (the
first evaluation whose mean return reaches it; the run's wall time without the validation
episodes, and with them). Output keys name the reference: ``argmin_mean_return``,
``first_at_argmin`` (``speed_mean_return``, ``first_at_speed``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

# How the figure names each reference.
REFERENCE_NAMES = {"argmin": "argmin (eq. 16)", "speed": "speed schedule"}


def reference_label(curve: dict[str, Any]) -> str:
    """The label of the selector a ``validation.json`` content measures its learner against; a
    file written before the GaitChoice envs could be trained names none, and is argmin's."""
    return curve.get("reference", "argmin")


def read_curve(run_dir: Path) -> dict[str, Any]:
    """A run's ``validation.json``, with its ``summary.json`` (if any) under ``"run"``."""
    from gait_env.errors import UsageError

    path = Path(run_dir) / "validation.json"
    if not path.is_file():
        raise UsageError(f"no validation.json in {run_dir} (trained with --eval-freq 0?)")
    curve = json.loads(path.read_text())
    summary = Path(run_dir) / "summary.json"
    curve["run"] = json.loads(summary.read_text()) if summary.is_file() else {}
    curve["dir"] = str(run_dir)
    return curve


def _band(values: np.ndarray) -> tuple[float, float]:
    """95% CI of the mean of ``values`` (seeds) by bootstrap; the value itself for one seed."""
    if len(values) < 2 or np.ptp(values) == 0:
        return float(values.mean()), float(values.mean())
    from scipy.stats import bootstrap

    res = bootstrap(
        (values,), np.mean, confidence_level=0.95, n_resamples=2000, method="percentile", random_state=0
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def oracle_mean(evaluation: dict[str, Any], seeds: list[int]) -> float | None:
    """The oracle's mean return over ``seeds`` in an evaluation (None if it lacks some of them)."""
    oracle = evaluation.get("policies", {}).get("oracle")
    if oracle is None:
        return None
    by_seed = {e["seed"]: e["return"] for e in oracle["episodes"]}
    if not all(s in by_seed for s in seeds):
        return None
    return float(np.mean([by_seed[s] for s in seeds]))


def curve_summary(groups: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Per learner: the seed-mean curve with its band, and per run the time to the reference's return.

    Every run must have the same reference, and a learner's runs their validation points at the same
    decisions up to the shortest run's last (a UsageError otherwise)."""
    from gait_env.errors import UsageError

    refs = {reference_label(c) for curves in groups.values() for c in curves}
    if len(refs) != 1:
        raise UsageError(f"the runs are measured against different references ({', '.join(sorted(refs))})")
    (ref,) = refs
    out: dict[str, Any] = {}
    for name, curves in groups.items():
        lengths = {len(c["points"]) for c in curves}
        n = min(lengths)
        decisions = [c["points"][i]["decisions"] for c in curves[:1] for i in range(n)]
        # The seed mean pairs the runs' points by index: they must be at the same decisions.
        for c in curves[1:]:
            other = [c["points"][i]["decisions"] for i in range(n)]
            if other != decisions:
                raise UsageError(
                    f"learner {name!r}: {c['dir']} was validated at other decisions than {curves[0]['dir']} "
                    f"({other[:4]}... against {decisions[:4]}...): group runs of the same budget and interval"
                )
        matrix = np.array([[c["points"][i]["mean_return"] for i in range(n)] for c in curves])  # (seeds, n)
        bands = [_band(matrix[:, i]) for i in range(n)]
        out[name] = {
            "decisions": decisions,
            "mean_return": matrix.mean(axis=0).tolist(),
            "ci_low": [b[0] for b in bands],
            "ci_high": [b[1] for b in bands],
            "reference": ref,
            f"{ref}_mean_return": float(np.mean([c[ref]["mean_return"] for c in curves])),
            "runs": [
                {
                    "dir": c["dir"],
                    "seed": c["run"].get("seed"),
                    f"first_at_{ref}": c[f"first_at_{ref}"],
                    "wall_s": c["run"].get("wall_s"),
                    "best": c["best"],
                }
                for c in curves
            ],
        }
    return out


def zoom_limits(reference: float, oracle: float | None, curves: list[list[float]]) -> tuple[float, float]:
    """The y-range of the figure's right panel: around the reference and the oracle, where the
    learners differ (the left panel's range is set by the first, near-random evaluations).

    The scale is the gap between the oracle and the reference (5% of the reference's magnitude
    without an oracle, or if the gap is smaller): from the reference minus twice the scale to
    the highest of the oracle and the curves plus half of it."""
    gap = abs(oracle - reference) if oracle is not None else 0.0
    scale = max(gap, 0.05 * abs(reference), 1e-6)
    top = max([reference] + ([oracle] if oracle is not None else []) + [max(c) for c in curves if c])
    return reference - 2.0 * scale, top + 0.5 * scale


def plot_curves(summary: dict[str, Any], oracle: float | None, path: Path, episodes: int) -> None:
    """The figure (PNG at ``path``): two panels of the same curves, a line and band per learner,
    the reference and the oracle as lines; the right one zoomed on them (:func:`zoom_limits`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2))
    reference = None
    for ax in axes:
        for i, (name, s) in enumerate(summary.items()):
            x = np.array(s["decisions"]) / 1000
            seeds = len(s["runs"])
            label = f"{name} ({seeds} seed{'s' if seeds > 1 else ''})"
            ax.plot(x, s["mean_return"], color=f"C{i}", marker=".", label=label)
            ax.fill_between(x, s["ci_low"], s["ci_high"], color=f"C{i}", alpha=0.2, linewidth=0)
            ref = s["reference"]
            reference = (REFERENCE_NAMES.get(ref, ref), s[f"{ref}_mean_return"])
        if reference is not None:
            ax.axhline(reference[1], color="k", linestyle="--", label=reference[0])
        if oracle is not None:
            ax.axhline(oracle, color="k", linestyle=":", label="oracle")
        ax.set_xlabel("training decisions (thousands)")
    axes[0].set_ylabel(f"mean validation return ({episodes} episodes)")
    axes[0].set_title("all evaluations")
    if reference is not None:
        curves = [s["ci_high"] for s in summary.values()]
        axes[1].set_ylim(*zoom_limits(reference[1], oracle, curves))
    axes[1].set_title(f"near {reference[0] if reference else 'the reference'} and the oracle")
    axes[1].legend(fontsize=8, loc="lower right")
    fig.suptitle("Learning curves: mean over seeds, 95% bootstrap CI over seeds")
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
