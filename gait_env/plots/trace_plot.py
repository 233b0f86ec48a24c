"""The last seconds of an episode trace in one figure (``gait-env trace``'s ``trace.png``).

Five panels over the same time axis, each decision and the fall marked on all of them:
the trunk's roll and pitch (the MPC's references are 0) and its yaw error; the planned stance
of each foot beside its measured contact; each foot's share of the MPC's friction pyramid
(1 is its edge); the joint torques' share of their limits (1 is saturation); the forward
speed against the command.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from gait_env.core.legs import LEG_NAMES
from gait_env.plots.plotting import plot_contacts, save_figure  # sets the Agg backend first

if TYPE_CHECKING:  # the plots draw the studies' data and import none of their code
    from gait_env.studies.episode_trace import EpisodeTrace

JOINT_NAMES = ("ab/ad", "hip", "knee")


def _markers(trace: EpisodeTrace) -> list[tuple[float, str]]:
    marks = [(d.time_s, f"{d.current_gait}>{d.target_gait} {d.phase:.1f}") for d in trace.decisions]
    if trace.fell and len(trace.time_s):
        marks.append((float(trace.time_s[-1]), f"fell ({trace.fall_reason})"))
    return marks


def _mark(ax: Axes, marks: list[tuple[float, str]], label: bool) -> None:
    for time_s, text in marks:
        ax.axvline(time_s, color="tab:red", ls=":", lw=1.2)
        if label:
            ax.annotate(text, (time_s, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -2),
                        textcoords="offset points", color="tab:red", fontsize=7, va="top")  # fmt: skip


def plot_trace(trace: EpisodeTrace, path: str | Path, title: str = "") -> Path:
    """Draw ``trace`` (usually a :meth:`EpisodeTrace.window`) and save it to ``path``."""
    t = trace.time_s
    marks = _markers(trace)
    fig, axes = plt.subplots(
        5, 1, figsize=(10.0, 12.0), sharex=True, layout="constrained",
        gridspec_kw={"height_ratios": [1.0, 1.4, 1.0, 1.0, 0.8]},
    )  # fmt: skip
    attitude, contacts, friction, torque, speed = axes
    attitude.plot(t, trace.rpy_deg[:, 0], label="roll")
    attitude.plot(t, trace.rpy_deg[:, 1], label="pitch")
    attitude.plot(t, trace.yaw_error_deg, label="yaw - reference", lw=0.8)
    attitude.axhline(0.0, color="0.5", lw=0.6)
    attitude.set_ylabel("degrees")
    attitude.legend(loc="upper left", fontsize=8, ncols=3)
    _mark(attitude, marks, label=True)

    # Planned stance and measured contact interleaved, one pair of rows per foot.
    both = np.empty((len(t), 2 * trace.planned.shape[1]), dtype=bool)
    both[:, 0::2], both[:, 1::2] = trace.planned, trace.touching
    names = [f"{leg} {kind}" for leg in LEG_NAMES for kind in ("plan", "touch")]
    plot_contacts(t, both, ax=contacts, leg_names=names)
    contacts.set_xlabel("")
    _mark(contacts, marks, label=False)

    use = trace.friction_use
    for leg, name in enumerate(LEG_NAMES):
        friction.plot(t, use[:, leg], label=name, lw=0.9)
    friction.axhline(1.0, color="k", lw=0.8, ls="--")
    friction.set_ylabel(f"max |f_xy| / (mu f_z)\n(mu {trace.mu:g})")
    friction.legend(loc="upper left", fontsize=8, ncols=4)
    _mark(friction, marks, label=False)

    for joint, name in enumerate(JOINT_NAMES):
        torque.plot(t, trace.torque_use[:, joint], label=name, lw=0.9)
    torque.axhline(1.0, color="k", lw=0.8, ls="--")
    torque.set_ylabel("|torque| / limit\n(worst leg)")
    torque.set_ylim(0.0, 1.1)
    torque.legend(loc="upper left", fontsize=8, ncols=3)
    _mark(torque, marks, label=False)

    speed.plot(t, trace.speed_m_s[:, 0], label="forward speed")
    speed.plot(t, trace.command[:, 0], label="command", ls="--")
    speed.set_ylabel("m/s")
    speed.set_xlabel("time (s)")
    speed.legend(loc="upper left", fontsize=8, ncols=2)
    _mark(speed, marks, label=False)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)
