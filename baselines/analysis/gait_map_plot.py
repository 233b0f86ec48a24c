"""The gait map figure, ``gait_map.png`` (the data of :func:`baselines.analysis.gait_map.gait_map`).

One panel per policy, stacked over a shared axis of commanded forward speed: in each speed bin a
bar split by the share of the policy's decisions in each gait (the colours of the cost-of-transport
figure), and a bin with no decision left empty. Dashed lines mark the speed schedule's switch
speeds and dotted lines the least-CoT crossovers, so that a selector that follows either shows
its colours changing at them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gait_env.plots.cot_plot import GAIT_COLORS
from gait_env.plots.plotting import plt, save_figure

MARKER_STYLES = ("--", ":")


def plot_gait_map(result: dict[str, Any], path: str | Path) -> Path:
    """Write the gait map of every policy of ``result`` to ``path`` (PNG)."""
    labels = list(result["policies"])
    gaits = result["gaits"]
    edges = np.asarray(result["settings"]["bin_edges_m_s"])
    width = float(edges[1] - edges[0])
    fig, axes = plt.subplots(
        len(labels), 1, figsize=(8.0, 1.0 + 1.5 * len(labels)), sharex=True, squeeze=False
    )
    for ax, label in zip(axes[:, 0], labels, strict=True):
        bins = result["policies"][label]["bins"]
        bottom = np.zeros(len(bins))
        for gait in gaits:
            share = np.array([b["shares"][gait] for b in bins])
            ax.bar(edges[:-1], share, width * 0.95, bottom, align="edge", color=GAIT_COLORS.get(gait))
            bottom += share
        for style, marks in zip(MARKER_STYLES, result["markers"].values(), strict=False):
            for m in marks:
                ax.axvline(m["speed_m_s"], color="0.15", linestyle=style, linewidth=1.0)
        ax.set_ylim(0.0, 1.0)
        # A model's label is ppo:NAME: its name alone, so that long names do not overlap.
        ax.set_ylabel(f"{label.partition(':')[2] or label}\nshare", fontsize=8)
        ax.set_yticks([0.0, 0.5, 1.0])
    handles = [plt.Rectangle((0, 0), 1, 1, color=GAIT_COLORS.get(g)) for g in gaits]
    names = list(gaits)
    for style, name in zip(MARKER_STYLES, result["markers"], strict=False):
        handles.append(plt.Line2D([0], [0], color="0.15", linestyle=style))
        names.append(name)
    axes[-1, 0].set_xlabel("commanded forward speed at the decision, m/s")
    axes[-1, 0].set_xlim(edges[0], edges[-1])
    s = result["settings"]
    axes[0, 0].set_title(
        f"Gait run after each decision, by commanded speed ({s['env_id']}, {s['episodes']} episodes)",
        fontsize=10,
    )
    fig.legend(handles, names, loc="lower center", ncol=min(len(names), 8), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.035, 1, 1))
    return save_figure(fig, path)
