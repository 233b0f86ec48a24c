"""The cost-of-transport figure (the data of :func:`gait_env.studies.cost_of_transport.run_cot`).

Two panels, mechanical and electrical estimate, CoT against commanded forward speed: one curve
per gait through the means of the starts that held, with a band from the least to the greatest
of them; a hollow marker where the point does not count for the least CoT (some starts fell, or
the gait did not hold the command), annotated with the share of falls; a cross on the speed axis
where every start fell (a row per gait). Vertical dotted lines mark the crossovers (where the least-CoT gait
changes), the grey ticks at the top of each panel the env's speed schedule. A second speed axis on
top gives the Froude number v^2 / (g L), L the hip height.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from gait_env.plots.plotting import save_figure

GAIT_COLORS = {
    "walk": "tab:brown",
    "trot": "tab:blue",
    "trot_running": "tab:cyan",
    "pace": "tab:purple",
    "bound": "tab:orange",
    "gallop": "tab:red",
    "pronk": "tab:green",
}
TITLES = {
    "mechanical": "mechanical: positive joint work / (m g v)",
    "electrical": "electrical estimate: (joint work + motor i\u00b2R) / (m g v)",
}
FROUDE_TICKS = (0.05, 0.1, 0.35, 0.5, 1.0, 2.0, 3.0, 4.0)


def _froude_axis(ax: Axes, hip_height_m: float, g: float) -> None:
    """A top axis in Froude numbers (ticks where they fall inside the speed axis)."""
    top = ax.secondary_xaxis(
        "top",
        functions=(
            lambda v: np.sign(v) * np.asarray(v) ** 2 / (g * hip_height_m),
            lambda fr: np.sqrt(np.abs(fr) * g * hip_height_m),
        ),
    )
    low, high = ax.get_xlim()
    top.set_xticks([f for f in FROUDE_TICKS if low <= math.sqrt(f * g * hip_height_m) <= high])
    top.set_xticklabels([f"{f:g}" for f in FROUDE_TICKS if low <= math.sqrt(f * g * hip_height_m) <= high])
    top.set_xlabel(f"Froude number v\u00b2/(g L), L = {hip_height_m:g} m hip height", fontsize=8)
    top.tick_params(labelsize=7)


def _panel(ax: Axes, data: dict[str, Any], measure: str) -> None:
    settings = data["settings"]
    for k, (gait, entry) in enumerate(data["gaits"].items()):
        color = GAIT_COLORS.get(gait, None)
        points = entry["points"]
        speeds = np.array([p["speed_cmd_m_s"] for p in points])
        stats = [p["aggregate"][measure] for p in points]
        mean = np.array([np.nan if s["mean"] is None else s["mean"] for s in stats])
        low = np.array([np.nan if s["min"] is None else s["min"] for s in stats])
        high = np.array([np.nan if s["max"] is None else s["max"] for s in stats])
        counts = np.array([p["aggregate"]["counts"] for p in points])
        line = ax.plot(speeds, mean, "-", color=color, lw=1.3, label=gait)[0]
        color = line.get_color()
        ax.fill_between(speeds, low, high, color=color, alpha=0.18, lw=0)
        ax.plot(speeds[counts], mean[counts], "o", color=color, ms=3.5)
        ax.plot(speeds[~counts], mean[~counts], "o", mfc="white", mec=color, ms=4.5)
        for p, m in zip(points, mean, strict=True):
            a = p["aggregate"]
            if a["status"] == "some fell":
                ax.annotate(
                    f"{a['falls']}/{a['starts']} fell", (p["speed_cmd_m_s"], m), fontsize=6, color=color,
                    xytext=(3, 3), textcoords="offset points",
                )  # fmt: skip
            elif a["status"] == "fallen":
                # A row per gait above the speed axis: crosses at one speed do not hide each other.
                ax.plot(
                    p["speed_cmd_m_s"], 0.02 + 0.03 * k, "x", color=color, ms=5, mew=1.5,
                    transform=ax.get_xaxis_transform(), zorder=5,
                )  # fmt: skip
    for c in data["crossovers"][measure]:
        ax.axvline(c["speed_m_s"], color="0.3", ls=":", lw=1.0)
        ax.text(
            c["speed_m_s"], 0.98, f" {c['from']}\u2192{c['to']} {c['speed_m_s']:.2f} m/s", rotation=90,
            va="top", ha="right", fontsize=7, color="0.2", transform=ax.get_xaxis_transform(),
        )  # fmt: skip
    ax.set_ylim(bottom=0.0)
    ax.set_xlim(0.0, max(settings["speeds_m_s"]) * 1.04)
    for speed in data["env_schedule"]["upper_speeds_m_s"]:
        if speed <= ax.get_xlim()[1]:
            ax.plot([speed, speed], [0.0, 0.03], color="0.5", lw=3, transform=ax.get_xaxis_transform())
    ax.set_xlabel("commanded forward speed (m/s)", fontsize=8)
    ax.set_ylabel("cost of transport", fontsize=8)
    ax.set_title(TITLES[measure], fontsize=9)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    _froude_axis(ax, settings["hip_height_m"], settings["gravity_m_s2"])


def plot_cot(data: dict[str, Any], path: str | Path) -> Path:
    """Write the figure of ``data`` to ``path`` (PNG); returns the path."""
    measures = list(data["crossovers"])  # mechanical, electrical
    fig, axes = plt.subplots(1, len(measures), figsize=(13, 5.2), constrained_layout=True)
    for ax, measure in zip(axes, measures, strict=True):
        _panel(ax, data, measure)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="outside lower center", ncols=len(labels))
    s = data["settings"]
    turn = "straight" if s["yaw_rate_rad_s"] == 0 else f"turning at {s['yaw_rate_rad_s']:g} rad/s"
    schedule = data["env_schedule"]
    uppers = ", ".join(f"{u:g}" for u in schedule["upper_speeds_m_s"])
    fig.suptitle(
        f"Cost of transport, {turn}: {s['starts']} perturbed start{'s' if s['starts'] != 1 else ''} "
        f"x {s['duration_s']:g} s per point; v = the mean measured speed; band: least to greatest start\n"
        f"hollow: does not count (falls or off the command); x: all fell (a row per gait); "
        f"grey ticks: the env's schedule "
        f"({', '.join(schedule['gaits'])} up to {uppers} m/s)",
        fontsize=8,
    )
    return save_figure(fig, path)
