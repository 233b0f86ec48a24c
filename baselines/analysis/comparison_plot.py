"""The comparison's figure, ``paired_differences.png`` (see :mod:`baselines.analysis.comparison`).

A horizontal forest plot: one row per policy (the reference, argmin unless ``compare --reference``
names another, left out; the oracle in), its mean paired return difference to the reference
(policy minus reference, seed by seed) as a point and the 95% bootstrap CI as a bar, with a
vertical line at 0: a bar wholly right of it is a policy that beats the reference on these
episodes. Reads :func:`baselines.analysis.comparison.compare`'s dict (nan as None).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gait_env.plots.plotting import plt, save_figure


def plot_paired_differences(comparison: dict[str, Any], path: str | Path) -> Path:
    """Write the forest plot of the paired return differences to the reference to ``path`` (PNG)."""
    reference = comparison["settings"]["reference"]
    rows = [(label, p["difference_to_reference"]) for label, p in comparison["policies"].items()]
    rows = [(label, cell) for label, cell in rows if label != reference and cell["mean"] is not None]
    fig, ax = plt.subplots(figsize=(7.0, 1.2 + 0.45 * max(len(rows), 1)))
    for y, (_, cell) in enumerate(reversed(rows)):  # the first policy on top
        mean = cell["mean"]
        if cell["low"] is not None:
            ax.errorbar(
                mean,
                y,
                xerr=[[mean - cell["low"]], [cell["high"] - mean]],
                fmt="o",
                color=f"C{len(rows) - 1 - y}",
                capsize=4,
            )
        else:  # no CI (one episode): the point alone
            ax.plot(mean, y, "o", color=f"C{len(rows) - 1 - y}")
    ax.axvline(0.0, color="0.3", linewidth=1.0, linestyle="--")
    ax.set_yticks(range(len(rows)), [label for label, _ in reversed(rows)])
    ax.set_ylim(-0.6, max(len(rows), 1) - 0.4)
    ax.set_xlabel(f"return − {reference}'s return on the same seed (mean, 95% bootstrap CI)")
    ax.set_ylabel("policy")
    episodes = comparison["settings"]["episodes"]
    ax.set_title(f"Paired return difference to {reference}, {episodes} episodes", fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
