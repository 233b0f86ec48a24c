"""What ``evaluate`` reports of the episodes: per-episode metrics, their summary, the JSON and chart.

The metrics (:data:`METRICS`) of one episode, from :func:`episode_metrics`:

- ``return``: the sum of the env's rewards;
- ``tracking_cost``: the realized tracking cost, sum over MPC steps of e^T Q e;
- ``falls``: 1 if the episode ended in a fall, else 0;
- ``cost_of_transport``: the episode's positive joint work / (m g distance);
- ``wall_ms_per_decision``: wall time of ``predict`` + ``step`` per decision, ms. A timing: it
  is listed in :data:`TIMING_KEYS`, which :func:`without_timings` drops.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from baselines.evaluation.episode_runner import EpisodeResult

METRICS: tuple[str, ...] = ("return", "tracking_cost", "falls", "cost_of_transport", "wall_ms_per_decision")
# The keys of METRICS (in each summary and each episode) that are wall-clock timings.
TIMING_KEYS: tuple[str, ...] = ("wall_ms_per_decision",)


def episode_metrics(e: EpisodeResult, weight_n: float) -> dict[str, float]:
    """The :data:`METRICS` of one episode (nan where undefined); ``weight_n`` is m g, N."""
    return {
        "return": e.ret,
        "tracking_cost": e.tracking_cost,
        "falls": float(e.fell),
        "cost_of_transport": e.energy_j / (weight_n * e.distance_m) if e.distance_m > 0 else math.nan,
        "wall_ms_per_decision": 1e3 * e.wall_s / e.decisions if e.decisions else math.nan,
    }


def summarize(
    episodes: list[EpisodeResult], weight_n: float, fall_cost: float | None = None
) -> dict[str, Any]:
    """Mean and standard deviation of each metric over the episodes (nan-aware), counts, and
    the counts per switch (:func:`by_transition`; ``fall_cost``: the env's fall penalty)."""
    table = {m: np.array([episode_metrics(e, weight_n)[m] for e in episodes], dtype=float) for m in METRICS}
    summary: dict[str, Any] = {}
    for name, values in table.items():
        finite = values[np.isfinite(values)]
        summary[name] = {
            "mean": float(np.mean(finite)) if finite.size else math.nan,
            "std": float(np.std(finite)) if finite.size else math.nan,
        }
    summary["fall_count"] = int(sum(e.fell for e in episodes))
    summary["episodes"] = len(episodes)
    summary["decisions"] = int(sum(e.decisions for e in episodes))
    summary["mpc_failures"] = int(sum(e.mpc_failures for e in episodes))
    summary["candidate_failures"] = int(sum(e.candidate_failures for e in episodes))
    spread = candidate_spread(episodes)
    if spread is not None:
        summary["candidate_spread"] = spread
    summary["by_transition"] = by_transition(episodes, fall_cost)
    return summary


# by_transition's row for falls that came before any decision.
BEFORE_FIRST_DECISION = "before the first decision"


def by_transition(episodes: list[EpisodeResult], fall_cost: float | None = None) -> dict[str, dict[str, Any]]:
    """Per switch ("bound->gallop"), in order of first appearance: its decisions, and the falls
    that came in the interval after one of them. Where every candidate was tried (the oracle)
    and ``fall_cost`` is given, also: the decisions where some candidate fell (a realized cost
    of at least ``fall_cost``, the fall penalty), the share of candidates that fell, and the
    decisions where eq. 16's candidate (the least predicted cost) fell: where the choice
    decides whether the robot stays up."""
    table: dict[str, dict[str, Any]] = {}
    # A cost this high is a fall: surviving a 1 s window costs some 5 to 20 here, a fall at
    # least the penalty. With no penalty, no cost tells a fall, and none is counted.
    counted = fall_cost is not None and fall_cost > 0
    for e in episodes:
        tried = e.realized_candidate_costs if counted else []
        for j, name in enumerate(e.transitions):
            row = table.setdefault(name, {"decisions": 0, "falls": 0})
            row["decisions"] += 1
            if j < len(tried):
                fell = np.asarray(tried[j], dtype=float) >= fall_cost
                pick = e.predicted_argmin[j]
                for key, count in (
                    ("with_falling_candidate", int(fell.any())),
                    ("falling_candidates", int(fell.sum())),
                    ("candidates", len(fell)),
                    ("argmin_candidate_falls", int(pick >= 0 and fell[pick])),
                ):
                    row[key] = row.get(key, 0) + count
        if e.fell:
            where = e.fall_transition or BEFORE_FIRST_DECISION
            table.setdefault(where, {"decisions": 0, "falls": 0})["falls"] += 1
    for row in table.values():
        if row.get("candidates"):
            row["falling_candidate_share"] = row["falling_candidates"] / row["candidates"]
    return table


def candidate_spread(episodes: list[EpisodeResult]) -> dict[str, Any] | None:
    """How much the choice matters, from the realized cost of every candidate at every decision
    (recorded by a policy that tries them all, the oracle); None if none was recorded.

    Returns the number of decisions; the median over decisions of the range of realized cost
    (max - min) and of that range over the least; the mean excess of the least-predicted-cost
    candidate's realized cost over the least (what eq. 16 leaves on the table, against this
    window's realized cost), and the share of decisions where it was the least.
    """
    costs = [np.asarray(c, dtype=float) for e in episodes for c in e.realized_candidate_costs]
    if not costs:
        return None
    picks = [i for e in episodes for i in e.predicted_argmin]
    ranges = np.array([c.max() - c.min() for c in costs])
    relative = np.array([(c.max() - c.min()) / c.min() if c.min() > 0 else math.nan for c in costs])
    known = [(c, i) for c, i in zip(costs, picks, strict=True) if i >= 0]
    excess = np.array([c[i] - c.min() for c, i in known])
    return {
        "decisions": len(costs),
        "median_range": float(np.median(ranges)),
        "median_relative_range": float(np.nanmedian(relative)) if np.isfinite(relative).any() else math.nan,
        "argmin_excess_mean": float(np.mean(excess)) if known else math.nan,
        "argmin_is_least_share": float(np.mean([c[i] == c.min() for c, i in known])) if known else math.nan,
    }


def episode_record(e: EpisodeResult, weight_n: float) -> dict[str, Any]:
    """One episode's entry of the JSON (with ``commanded_speeds_m_s`` and ``gaits`` per decision
    in a GaitChoice env)."""
    record = {
        "seed": e.seed,
        **episode_metrics(e, weight_n),
        "force_cost": e.force_cost,
        "decisions": e.decisions,
        "sim_time_s": e.sim_time_s,
        "mpc_failures": e.mpc_failures,
        "candidate_failures": e.candidate_failures,
        "actions": e.chosen_actions,
        "realized_candidate_costs": e.realized_candidate_costs,
        "predicted_candidate_costs": e.predicted_candidate_costs,
        "observations": e.observations,
        "predicted_argmin": e.predicted_argmin,
        "transitions": e.transitions,
        "fall_transition": e.fall_transition,
    }
    if e.gaits is not None:
        record["commanded_speeds_m_s"] = e.commanded_speeds_m_s
        record["gaits"] = e.gaits
    return record


def without_timings(evaluation: dict[str, Any]) -> dict[str, Any]:
    """``evaluation`` less its timings (the ``timing`` block, the ``timing_keys`` of every summary
    and episode): what must not depend on the number of workers."""
    keys = set(evaluation.get("timing_keys", TIMING_KEYS))
    out = {k: v for k, v in evaluation.items() if k != "timing"}
    out["policies"] = {
        label: {
            "summary": {k: v for k, v in entry["summary"].items() if k not in keys},
            "episodes": [{k: v for k, v in e.items() if k not in keys} for e in entry["episodes"]],
        }
        for label, entry in evaluation["policies"].items()
    }
    return out


def write_outputs(evaluation: dict[str, Any], out_dir: Path) -> tuple[Path, Path]:
    """Write ``evaluation.json`` and ``evaluation.png`` (a bar chart, error bars = std) to ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    json_path, png_path = out_dir / "evaluation.json", out_dir / "evaluation.png"
    tmp = json_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(evaluation, indent=2))
    tmp.replace(json_path)

    labels = list(evaluation["policies"])
    fig, axes = plt.subplots(1, len(METRICS), figsize=(3.2 * len(METRICS), 3.4))
    for ax, metric in zip(axes, METRICS, strict=True):
        cells = [evaluation["policies"][p]["summary"][metric] for p in labels]
        means = [np.nan if c["mean"] is None else c["mean"] for c in cells]
        stds = [0.0 if c["std"] is None else c["std"] for c in cells]
        ax.bar(range(len(labels)), means, yerr=stds, capsize=3, color=[f"C{i}" for i in range(len(labels))])
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
        ax.set_title(metric.replace("_", " "))
    fig.suptitle(f"{evaluation['env_id']}: {evaluation['episodes']} episodes (mean ± std)")
    fig.tight_layout()
    tmp_png = png_path.with_suffix(".tmp.png")
    fig.savefig(tmp_png, dpi=110)
    plt.close(fig)
    tmp_png.replace(png_path)
    return json_path, png_path
