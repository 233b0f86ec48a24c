"""Heat maps of a gait's command envelope (the data of :func:`gait_env.studies.envelope.run_envelope`).

One figure per gait: panels for the falls, the mean |vx error|, the RMS roll and the RMS pitch
(each the mean over a grid point's runs), forward speed on x and yaw rate on y, every cell
annotated with its value; one row of panels per lateral speed. Grey cells are not on the grid
(beyond the centripetal limit) or have no statistic (every run fell within the settle time).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize

from gait_env.plots.plotting import save_figure

# (aggregate key, panel title, colour-bar label, colour map, cell format)
PANELS: tuple[tuple[str, str, str, str, str], ...] = (
    ("falls", "falls", "falls (runs)", "Reds", "d"),
    ("mean_abs_vx_error_m_s", "mean |v_x error|", "m/s", "viridis", ".2f"),
    ("rms_roll_deg", "RMS roll", "deg", "viridis", ".1f"),
    ("rms_pitch_deg", "RMS pitch", "deg", "viridis", ".1f"),
)
MISSING_COLOR = "0.85"


def _axis_values(points: list[dict[str, Any]], key: str) -> list[float]:
    return sorted({p[key] for p in points})


def _cells(
    points: list[dict[str, Any]], vy: float, key: str, vxs: list[float], wzs: list[float]
) -> np.ndarray:
    """(yaw rates, forward speeds) of the aggregate ``key`` at lateral speed ``vy``; nan off the grid."""
    cells = np.full((len(wzs), len(vxs)), np.nan)
    for p in points:
        value = p["aggregate"][key]
        if p["vy_m_s"] == vy and value is not None:
            cells[wzs.index(p["yaw_rate_rad_s"]), vxs.index(p["vx_m_s"])] = value
    return cells


def _panel(ax: Axes, cells: np.ndarray, norm: Normalize, cmap_name: str, fmt: str) -> Any:
    cmap = matplotlib.colormaps[cmap_name].with_extremes(bad=MISSING_COLOR)
    image = ax.imshow(np.ma.masked_invalid(cells), origin="lower", cmap=cmap, norm=norm, aspect="auto")
    for (row, col), value in np.ndenumerate(cells):
        if np.isnan(value):
            continue
        r, g, b, _ = cmap(norm(value))
        color = "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"
        text = format(round(value), fmt) if fmt == "d" else format(value, fmt)
        ax.text(col, row, text, ha="center", va="center", fontsize=7, color=color)
    return image


def plot_gait_envelope(data: dict[str, Any], gait: str, path: str | Path) -> Path:
    """Write the heat maps of ``gait`` from envelope ``data`` to ``path`` (PNG); returns the path."""
    points = data["gaits"][gait]["points"]
    seeds = len(data["settings"]["seeds"])
    vxs = _axis_values(points, "vx_m_s")
    wzs = _axis_values(points, "yaw_rate_rad_s")
    vys = _axis_values(points, "vy_m_s")
    n_rows, n_cols = len(vys), len(PANELS)
    fig, axes = plt.subplots(
        n_rows,
        n_cols,
        figsize=(1.5 + (1.4 + 0.42 * len(vxs)) * n_cols, 1.4 + (1.1 + 0.38 * len(wzs)) * n_rows),
        squeeze=False,
        constrained_layout=True,
    )
    for col, (key, title, unit, cmap_name, fmt) in enumerate(PANELS):
        grids = [_cells(points, vy, key, vxs, wzs) for vy in vys]
        if key == "falls":
            norm = Normalize(0.0, float(seeds))
        else:
            finite = np.concatenate([g[np.isfinite(g)] for g in grids])
            high = float(finite.max()) if finite.size else 1.0
            norm = Normalize(0.0, high if high > 0 else 1.0)
        for row, (vy, cells) in enumerate(zip(vys, grids, strict=True)):
            ax = axes[row, col]
            image = _panel(ax, cells, norm, cmap_name, fmt)
            ax.set_xticks(range(len(vxs)), [f"{v:g}" for v in vxs], fontsize=7)
            ax.set_yticks(range(len(wzs)), [f"{w:g}" for w in wzs], fontsize=7)
            ax.set_xlabel("forward speed v_x (m/s)", fontsize=8)
            ax.set_ylabel("yaw rate (rad/s)", fontsize=8)
            lateral = f", v_y {vy:g} m/s" if len(vys) > 1 or vy != 0 else ""
            ax.set_title(f"{gait}: {title}{lateral}", fontsize=9)
        bar = fig.colorbar(image, ax=axes[:, col].tolist(), location="bottom", shrink=0.8, aspect=25)
        bar.set_label(unit, fontsize=8)
        bar.ax.tick_params(labelsize=7)
        if key == "falls":
            bar.set_ticks(range(seeds + 1) if seeds <= 10 else np.linspace(0, seeds, 6).round())
    settings = data["settings"]
    fig.suptitle(
        f"{gait} command envelope: {seeds} perturbed start{'s' if seeds != 1 else ''} "
        f"x {settings['duration_s']:g} s per point "
        f"(statistics after {settings['settle_s']:g} s; falls of {seeds})",
        fontsize=10,
    )
    return save_figure(fig, path)
