"""Figures of closed-loop runs: the tracking plot, the gait (contact) diagram, and the contacts
and foot forces around a transition.

Matplotlib runs on the Agg backend (no display needed). Every figure is written to
a temporary file and renamed, so a PNG on disk is never half-written.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from gait_env._moved import renamed
from gait_env.core.legs import LEG_NAMES, NUM_LEGS

if TYPE_CHECKING:
    from gait_env.studies.gait_run import RunResult
    from gait_env.studies.switch_run import SwitchRunResult

AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
STANCE_COLOR = "0.25"
AROUND_SWITCH_S = (0.5, 1.0)  # plotted before and after a switch, s


def save_figure(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Save ``fig`` to ``path`` atomically (temporary file, then rename) and close it."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or "png")
        tmp.replace(path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return path


def _tracking_row(
    ax: Axes,
    t: np.ndarray,
    values: np.ndarray,
    reference: np.ndarray | None,
    labels: Sequence[str],
    ylabel: str,
) -> None:
    """Three components against time, each with its reference dashed in the same colour."""
    for k, (label, color) in enumerate(zip(labels, AXIS_COLORS, strict=True)):
        ax.plot(t, values[:, k], color=color, lw=1.2, label=label)
        if reference is not None:
            ax.plot(t, reference[:, k], color=color, lw=1.0, ls="--", alpha=0.8, label=f"{label} ref")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)


def plot_tracking(result: RunResult, path: str | Path) -> Path:
    """The tracking figure of a run (layout of the paper's Fig. 3), written to ``path``.

    Rows: body angles roll, pitch, yaw (deg) with their reference dashed; position error
    x, y, z minus the reference (m); world angular velocity (rad/s) with reference;
    world linear velocity (m/s) with reference. Time in s on the shared x axis.
    """
    log, spec = result.log, result.spec
    t = log.time_s
    fig, axes = plt.subplots(4, 1, figsize=(9.0, 9.5), sharex=True, layout="constrained")
    _tracking_row(
        axes[0], t, np.degrees(log.rpy), np.degrees(log.rpy_ref), ("roll", "pitch", "yaw"), "angle (deg)"
    )
    _tracking_row(axes[1], t, log.pos - log.pos_ref, None, ("x err", "y err", "z err"), "position error (m)")
    axes[1].axhline(0.0, color="0.5", lw=0.8)
    _tracking_row(
        axes[2], t, log.ang_vel_world, log.ang_vel_ref, ("ωx", "ωy", "ωz"), "angular velocity (rad/s)"
    )
    _tracking_row(axes[3], t, log.lin_vel_world, log.lin_vel_ref, ("vx", "vy", "vz"), "linear velocity (m/s)")
    axes[-1].set_xlabel("time (s)")
    if len(t):
        axes[-1].set_xlim(t[0], t[-1])
    cmd = spec.command
    title = f"{spec.gait}: command vx {cmd.vx:g} m/s, vy {cmd.vy:g} m/s, yaw rate {cmd.yaw_rate:g} rad/s"
    if result.fell:
        title += f" (fell at {result.sim_time_s:.2f} s: {result.fall_reason})"
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_contacts(
    times: np.ndarray,
    contacts: np.ndarray,
    path: str | Path | None = None,
    title: str | None = None,
    ax: Axes | None = None,
    markers: Sequence[tuple[float, str]] = (),
    leg_names: Sequence[str] = LEG_NAMES,
) -> Axes:
    """A gait diagram: one row per leg, a bar wherever the leg is in stance.

    Args:
        times: (n,) sample times, s, increasing; sample i holds until sample i + 1.
        contacts: (n, 4) bool, stance of each leg (order of ``leg_names``).
        path: if given (only without ``ax``), save the new figure there atomically and close it.
        title: axis title.
        ax: draw into this axis (else a new figure).
        markers: vertical dotted lines at (time_s, label), e.g. ``[(2.0, "switch")]``.
        leg_names: row labels, top to bottom.

    Returns:
        The axis drawn into (its figure already closed if ``path`` was given).
    """
    times = np.asarray(times, dtype=float)
    contacts = np.asarray(contacts, dtype=bool)
    if contacts.ndim != 2 or contacts.shape[0] != times.shape[0]:
        raise ValueError(f"contacts must be (n, legs) with n = len(times), got {contacts.shape}")
    if path is not None and ax is not None:
        raise ValueError("path saves a new figure; to save a figure you own, call save_figure(fig, path)")
    legs = contacts.shape[1]
    if ax is None:
        fig, ax = plt.subplots(figsize=(9.0, 0.45 * legs + 1.2), layout="constrained")
    else:
        fig = ax.figure
    step = np.median(np.diff(times)) if len(times) > 1 else 0.0
    ends = np.append(times[1:], times[-1] + step) if len(times) else times
    for leg in range(legs):
        row = legs - 1 - leg  # first leg on top
        stance = contacts[:, leg]
        # Runs of consecutive stance samples -> (start, width) bars.
        edges = np.flatnonzero(np.diff(np.concatenate([[0], stance.astype(np.int8), [0]])))
        bars = [(times[a], ends[b - 1] - times[a]) for a, b in zip(edges[::2], edges[1::2], strict=True)]
        ax.broken_barh(bars, (row - 0.4, 0.8), facecolors=STANCE_COLOR)
    ax.set_yticks(range(legs))
    names = list(leg_names) if len(leg_names) == legs else [str(i) for i in range(legs)]
    ax.set_yticklabels(names[::-1])
    ax.set_ylim(-0.6, legs - 0.4)
    if len(times):
        ax.set_xlim(times[0], ends[-1])
    for time_s, label in markers:
        ax.axvline(time_s, color="tab:red", ls=":", lw=1.5)
        ax.annotate(
            label,
            (time_s, legs - 0.4),
            xytext=(3, -2),
            textcoords="offset points",
            color="tab:red",
            fontsize=8,
            va="top",
        )
    ax.set_xlabel("time (s)")
    if title:
        ax.set_title(title)
    if path is not None:
        save_figure(fig, path)
    return ax


# --- plots of one transition run (``gait-env transition`` and the figures) ---------------------------


def time_window(t: np.ndarray, start: float, end: float) -> np.ndarray:
    """(n,) bool: the times ``t`` in [start, end], s (1e-9 s of slack each side)."""
    return (t >= start - 1e-9) & (t <= end + 1e-9)


def fell_note(result: SwitchRunResult | RunResult) -> str:
    """ " - FELL at t s (reason)" for a run that fell, else ""."""
    if not result.fell:
        return ""
    when = getattr(result, "fall_time_s", None) or getattr(result, "sim_time_s", math.nan)
    return f" - FELL at {when:.2f} s ({result.fall_reason})"


def _switch_window(
    result: SwitchRunResult, window_s: tuple[float, float] | None
) -> tuple[np.ndarray, np.ndarray]:
    """The log's (n,) times and the (n,) bool rows from ``window_s`` = (before, after) s around
    the switch (default :data:`AROUND_SWITCH_S`)."""
    before, after = window_s or AROUND_SWITCH_S
    t = result.log.time_s
    return t, time_window(t, result.switch_time_s - before, result.switch_time_s + after)


def plot_switch_contacts(
    result: SwitchRunResult, path: Path, window_s: tuple[float, float] | None = None
) -> Path:
    """Planned (top) and measured (bottom) contacts around the switch, dotted at the switch."""
    t, w = _switch_window(result, window_s)
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 5.0), sharex=True, layout="constrained")
    s = result.spec
    label = f"switch, phase {result.chosen_phase:.2f}" if result.chosen >= 0 else "switch"
    if w.any():
        plot_contacts(
            t[w],
            result.log.contacts_planned[w],
            ax=axes[0],
            title="planned",
            markers=[(result.switch_time_s, label)],
        )
        plot_contacts(
            t[w],
            result.log.contacts_actual[w],
            ax=axes[1],
            title="measured (MuJoCo)",
            markers=[(result.switch_time_s, "")],
        )
    fig.suptitle(f"{s.from_gait} to {s.to_gait}, {s.speed_from:g} -> {s.speed_to:g} m/s{fell_note(result)}")
    return save_figure(fig, path)


def plot_switch_forces(
    result: SwitchRunResult, path: Path, window_s: tuple[float, float] | None = None
) -> Path:
    """The MPC's normal force of each foot around the switch, N."""
    t, w = _switch_window(result, window_s)
    fig, axes = plt.subplots(NUM_LEGS, 1, figsize=(9.0, 7.0), sharex=True, layout="constrained")
    for leg, ax in enumerate(axes):
        if w.any():
            ax.step(
                t[w], result.log.stance_forces[w, leg, 2], where="post", color="tab:blue", lw=1.2, label="f_z"
            )
            ax.step(
                t[w], result.log.stance_forces[w, leg, 0], where="post", color="tab:red", lw=0.8, label="f_x"
            )
        ax.axvline(result.switch_time_s, color="tab:red", ls=":", lw=1.5)
        ax.set_ylabel(f"{LEG_NAMES[leg]} (N)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    s = result.spec
    fig.suptitle(
        f"MPC foot forces, {s.from_gait} to {s.to_gait} (phase {result.chosen_phase:.2f}){fell_note(result)}"
    )
    return save_figure(fig, path)


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
