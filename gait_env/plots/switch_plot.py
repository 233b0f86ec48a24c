"""The switch table's figure, ``switches.png`` (see :mod:`gait_env.studies.switch_table`).

One small panel per case: the realized cost of each candidate phase against its predicted cost
(eq. 16), the phases that fell as x marks along the top, the argmin phase circled and the rank
correlation in the title. Reads the table as :func:`gait_env.studies.switch_table.run_table` returns it
or as ``switches.json`` holds it (nan as None).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from gait_env.plots.plotting import plt, save_figure


def plot_table(table: dict[str, Any], path: str | Path, columns: int = 6) -> Path:
    """``switches.png``: one panel per case, realized against predicted cost per phase.

    Phases that fell are x marks along the top of their panel (at their predicted cost); the
    argmin phase is circled; each title has the case and its rank correlation.
    """
    # One panel per switch: a table run at several switch steps shows its first step's cases.
    cases = [c for c in table["cases"] if not c.get("switch_step")]
    n = max(len(cases), 1)
    cols = min(columns, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(max(2.4 * cols, 8.0), 2.1 * rows + 0.7), squeeze=False)
    for ax in axes.flat[len(cases) :]:
        ax.set_visible(False)
    for ax, case in zip(axes.flat, cases, strict=False):
        _plot_case(ax, case)
    fig.supxlabel("predicted cost (eq. 16)", fontsize=9)
    fig.supylabel("realized cost, 1 s after the switch", fontsize=9)
    summary = table["summary"]
    steps = table["settings"].get("switch_steps", 1)
    shown = f" (panels: the first of {steps} switch steps)" if steps > 1 else ""
    fig.suptitle(
        f"Realized against predicted cost per candidate phase (x at the top: fell; circled: argmin){shown}\n"
        f"argmin fell in {summary['argmin_falls']} of {summary['argmin_run']} cases; "
        f"{summary['phases_fell']} of {summary['phases_switched']} phases fell after the switch",
        fontsize=9,
    )
    fig.tight_layout()
    return save_figure(fig, path)


def _plot_case(ax: Any, case: dict[str, Any]) -> None:
    rows = [
        r for r in case["phases"] if r["predicted_cost"] is not None and math.isfinite(r["predicted_cost"])
    ]
    kept = [r for r in rows if not r["fell"]]
    fallen = [r for r in rows if r["fell"]]
    realized = [r["realized_cost"] for r in kept]
    low, high = (min(realized), max(realized)) if realized else (0.0, 1.0)
    pad = 0.1 * (high - low) if high > low else max(0.1 * abs(high), 1.0)
    top = high + 2.0 * pad
    ax.scatter([r["predicted_cost"] for r in kept], realized, s=12, color="tab:blue", zorder=3)
    ax.scatter(
        [r["predicted_cost"] for r in fallen],
        [top] * len(fallen),
        marker="x",
        s=22,
        color="tab:red",
        zorder=3,
    )
    for r in kept:
        ax.annotate(
            str(r["index"]),
            (r["predicted_cost"], r["realized_cost"]),
            fontsize=5,
            xytext=(2, 2),
            textcoords="offset points",
            color="0.3",
        )
    best = next((r for r in rows if r["index"] == case["argmin_index"]), None)
    if best is not None:
        y = top if best["fell"] else best["realized_cost"]
        ax.scatter(
            [best["predicted_cost"]], [y], s=90, facecolors="none", edgecolors="black", lw=1.0, zorder=4
        )
    if fallen:
        ax.axhline(top, color="tab:red", lw=0.5, alpha=0.3)
        ax.annotate(
            "fell",
            (0.01, top),
            xycoords=("axes fraction", "data"),
            fontsize=5,
            color="tab:red",
            xytext=(0, 2),
            textcoords="offset points",
        )
    ax.set_ylim(low - pad, top + pad)
    rho = case["spearman"]
    rho_text = f"rho {rho:+.2f}" if rho is not None and math.isfinite(rho) else "rho n/a"
    falls = f"{case['falls']}/{case['phases_switched']} fell"
    if case["fell_before_switch"]:
        falls = "fell before the switch"
        ax.text(
            0.5,
            0.5,
            "the steady gait fell\nbefore the switch",
            ha="center",
            va="center",
            transform=ax.transAxes,
            fontsize=7,
            color="tab:red",
        )
        ax.set_xticks([])
        ax.set_yticks([])
    ax.set_title(f"{case['name']}\n{rho_text}, {falls}", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.grid(True, alpha=0.3)
