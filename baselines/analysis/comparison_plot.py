"""The comparison's figure, ``paired_differences.png`` (see :mod:`baselines.analysis.comparison`).

A horizontal forest plot: one row per policy (the reference, argmin unless ``compare --reference``
names another, left out; the oracle in), its mean paired return difference to the reference
(policy minus reference, seed by seed) as a point and the 95% bootstrap CI as a bar, with a
vertical line at 0: a bar wholly right of it is a policy that beats the reference on these
episodes. Where some policies lie far from the reference (random and fixed, a hundred below
argmin) and squeeze the rest onto the zero line, a second panel zooms on the near ones
(:func:`near_reference_limits`). Reads :func:`baselines.analysis.comparison.compare`'s dict (nan as None).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gait_env.plots.plotting import plt, save_figure

# A policy is near the reference when its |mean difference| is at most this share of the farthest's.
NEAR_SHARE = 0.2


def near_reference_limits(cells: list[dict[str, Any]]) -> tuple[float, float] | None:
    """x-limits (return units) of a panel zoomed on the policies near the reference.

    ``cells``: each policy's ``difference_to_reference`` (``mean``, ``low``, ``high``; no CI: None).
    Near: |mean| at most :data:`NEAR_SHARE` of the largest |mean|. The limits hold 0 and every
    near policy's CI, padded by 8%; None when every policy is near (or none is): one panel then
    shows them all.
    """
    farthest = max((abs(c["mean"]) for c in cells), default=0.0)
    near = [c for c in cells if abs(c["mean"]) <= NEAR_SHARE * farthest]
    if not near or len(near) == len(cells):
        return None
    low = min([0.0] + [c["mean"] if c["low"] is None else c["low"] for c in near])
    high = max([0.0] + [c["mean"] if c["high"] is None else c["high"] for c in near])
    pad = 0.08 * (high - low) or 1.0
    return low - pad, high + pad


def _draw(ax: Any, rows: list[tuple[str, dict[str, Any]]]) -> None:
    """The forest rows on ``ax``, the first policy on top."""
    for y, (_, cell) in enumerate(reversed(rows)):
        mean, color = cell["mean"], f"C{len(rows) - 1 - y}"
        if cell["low"] is not None:
            ax.errorbar(
                mean, y, xerr=[[mean - cell["low"]], [cell["high"] - mean]], fmt="o", color=color, capsize=4
            )
        else:  # no CI (one episode): the point alone
            ax.plot(mean, y, "o", color=color)
    ax.axvline(0.0, color="0.3", linewidth=1.0, linestyle="--")
    ax.set_ylim(-0.6, max(len(rows), 1) - 0.4)
    ax.grid(axis="x", alpha=0.3)


def plot_paired_differences(comparison: dict[str, Any], path: str | Path) -> Path:
    """Write the forest plot of the paired return differences to the reference to ``path`` (PNG):
    one panel, or two (all policies; zoomed on those near the reference) where :func:`near_reference_limits`
    finds some far away."""
    reference = comparison["settings"]["reference"]
    rows = [(label, p["difference_to_reference"]) for label, p in comparison["policies"].items()]
    rows = [(label, cell) for label, cell in rows if label != reference and cell["mean"] is not None]
    limits = near_reference_limits([cell for _, cell in rows])
    panels = 1 if limits is None else 2
    fig, axes = plt.subplots(
        1, panels, figsize=(7.0 if panels == 1 else 11.0, 1.2 + 0.45 * max(len(rows), 1)), squeeze=False
    )
    xlabel = f"return − {reference}'s return on the same seed (mean, 95% bootstrap CI)"
    for ax in axes[0]:
        _draw(ax, rows)
        ax.set_xlabel(xlabel if panels == 1 else f"return − {reference}'s (same seed)")
    axes[0][0].set_yticks(range(len(rows)), [label for label, _ in reversed(rows)])
    axes[0][0].set_ylabel("policy")
    if limits is not None:
        zoomed = axes[0][1]
        zoomed.set_xlim(*limits)
        zoomed.set_yticks(range(len(rows)), [""] * len(rows))
        zoomed.set_title(f"near {reference} (others off the axis)", fontsize=10)
        axes[0][0].set_title("all policies", fontsize=10)
    episodes = comparison["settings"]["episodes"]
    fig.suptitle(
        f"Paired return difference to {reference}, {episodes} episodes (mean, 95% bootstrap CI)", fontsize=11
    )
    fig.tight_layout()
    return save_figure(fig, path)
