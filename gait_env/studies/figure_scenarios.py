"""The figures' scenarios: every closed-loop run they need, each made once, and the numbers
read off the runs (tracking, flight, the window around the switch).

:mod:`gait_env.studies.figures` plots them; this module draws nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gait_env._moved import renamed
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import Gait
from gait_env.core.planning.candidates import EvalHorizon, SwitchConfig
from gait_env.plots.plotting import AROUND_SWITCH_S, time_window
from gait_env.studies.gait_run import RunResult, RunSpec, run_gait
from gait_env.studies.switch_run import SwitchRunResult, SwitchSpec, run_switch

CONTACT_WINDOW_S = 1.0  # span of the contact diagrams, s


@dataclass(frozen=True)
class FiguresConfig:
    """Scenarios of the figures.

    Attributes:
        single_duration_s: length of the single-gait runs (figs 1 to 3), s.
        trot_speed_m_s, bound_speed_m_s: their commanded speeds, m/s.
        transition_speed_from_m_s, transition_speed_to_m_s: speeds before and after the switch, m/s.
        switch_time_s, transition_duration_s: when the switch happens and how long the runs are, s.
        periods_s: gait periods of the fig. 7 sweep (trot), s.
        period_duration_s: length of each sweep run, s.
        settle_s: tracking statistics leave out this start, s.
    """

    single_duration_s: float = 10.0
    trot_speed_m_s: float = 1.0
    bound_speed_m_s: float = 1.0
    transition_speed_from_m_s: float = 1.5
    transition_speed_to_m_s: float = 2.0
    # 10.07 s is 38.7 trot periods: two feet are mid-stance, so "does the cheapest
    # transition keep the stance feet down" is put to the test (at 10.0 s they lift anyway).
    switch_time_s: float = 10.07
    transition_duration_s: float = 20.0
    periods_s: tuple[float, ...] = (0.2, 0.26, 0.34, 0.42)
    period_duration_s: float = 10.0
    settle_s: float = 1.0


QUICK = FiguresConfig(
    single_duration_s=2.0,
    switch_time_s=1.5,
    transition_duration_s=2.6,
    periods_s=(0.2, 0.26, 0.34),
    period_duration_s=2.0,
)


class ScenarioRuns:
    """Every closed-loop run the figures need, each made once."""

    def __init__(self, config: FiguresConfig, controller_config: ControllerConfig) -> None:
        self.config = config
        self.controller_config = controller_config
        self._cache: dict[Any, Any] = {}

    def single(self, gait: str) -> RunResult:
        key = ("single", gait)
        if key not in self._cache:
            speed = self.config.trot_speed_m_s if gait == "trot" else self.config.bound_speed_m_s
            spec = RunSpec(gait, (speed, 0.0, 0.0), self.config.single_duration_s)
            self._cache[key] = run_gait(spec, self.controller_config)
        return self._cache[key]

    def transition(
        self, to_gait: str, choice: str, horizon: EvalHorizon = EvalHorizon.FULL
    ) -> SwitchRunResult:
        key = ("transition", to_gait, choice, horizon)
        if key not in self._cache:
            c = self.config
            spec = SwitchSpec(
                "trot",
                to_gait,
                c.transition_speed_from_m_s,
                c.transition_speed_to_m_s,
                c.switch_time_s,
                choice,
                c.transition_duration_s,
            )
            self._cache[key] = run_switch(spec, SwitchConfig(horizon=horizon), self.controller_config)
        return self._cache[key]


def around_switch(result: SwitchRunResult) -> np.ndarray:
    """(n,) bool: the log rows from AROUND_SWITCH_S[0] before the switch to [1] after it."""
    t, switch = result.log.time_s, result.switch_time_s
    return time_window(t, switch - AROUND_SWITCH_S[0], switch + AROUND_SWITCH_S[1])


def last_window(result: RunResult) -> np.ndarray:
    t = result.log.time_s
    return t >= (t[-1] - CONTACT_WINDOW_S if len(t) else 0.0)


def tracking_stats(result: RunResult, settle_s: float) -> dict[str, Any]:
    log = result.log
    w = log.time_s >= settle_s
    if not w.any():
        return {"pos_err_rms_m": None, "height_err_rms_m": None, "vx_err_rms_m_s": None}
    err = log.pos[w] - log.pos_ref[w]
    return {
        "pos_err_rms_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        "xy_err_rms_m": float(np.sqrt(np.mean(np.sum(err[:, :2] ** 2, axis=1)))),
        "height_err_rms_m": float(np.sqrt(np.mean(err[:, 2] ** 2))),
        "vx_err_rms_m_s": float(np.sqrt(np.mean((log.lin_vel_world[w, 0] - log.lin_vel_ref[w, 0]) ** 2))),
        "pitch_rms_deg": float(np.degrees(np.sqrt(np.mean(log.rpy[w, 1] ** 2)))),
    }


def switch_record(result: SwitchRunResult) -> dict[str, Any]:
    summary = result.summary()
    t = result.log.time_s
    w = around_switch(result)
    summary.update(flight_stats(result))
    summary["time_s"] = t[w]
    summary["contacts_planned"] = result.log.contacts_planned[w].astype(int)
    summary["contacts_actual"] = result.log.contacts_actual[w].astype(int)
    return summary


def flight_stats(result: SwitchRunResult) -> dict[str, Any]:
    """How the switch treated the feet: stance legs kept down, and flight in the second after."""
    log, ts = result.log, result.switch_time_s
    t = log.time_s
    before = np.flatnonzero(t < ts - 1e-9)
    after = np.flatnonzero(t >= ts - 1e-9)
    if len(before) == 0 or len(after) < 2:
        return {
            "stance_legs_before": None,
            "stance_legs_kept": None,
            "flight_planned_s": None,
            "flight_measured_s": None,
        }
    stance_before = log.contacts_planned[before[-1]]
    # The plan of the first MPC step after the switch decides which stance feet stay down.
    first = log.contacts_planned[after[1]] if len(after) > 1 else log.contacts_planned[after[0]]
    w = (t >= ts - 1e-9) & (t < ts + 1.0)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return {
        "stance_legs_before": int(stance_before.sum()),
        "stance_legs_kept": int((stance_before & first).sum()),
        "flight_planned_s": float(np.sum(~log.contacts_planned[w].any(axis=1)) * dt),
        "flight_measured_s": float(np.sum(~log.contacts_actual[w].any(axis=1)) * dt),
    }


def run_period(gait: Gait, speed: float, duration_s: float, config: ControllerConfig) -> dict[str, Any]:
    """A trot at another period: the position error over time."""
    from threadpoolctl import threadpool_limits

    from gait_env.control.closed_loop import ClosedLoop
    from gait_env.core.planning.reference import Command

    loop = ClosedLoop(gait, config, command=Command(vx=speed))
    robot, controller = loop.robot, loop.controller
    times, errors, reason = [], [], None
    with threadpool_limits(1):
        for _ in range(round(duration_s / config.leg_dt_s)):
            loop.tick()
            if loop.at_mpc_step:
                reason = loop.fall_check()
                if reason is not None:
                    break
                ref = controller.reference
                ref_pos = np.array([ref.pos_xy[0], ref.pos_xy[1], controller.nominal_height_m])
                times.append(robot.time)
                errors.append(robot.base_pos_world() - ref_pos)
    return {
        "time_s": np.array(times),
        "pos_err": np.array(errors).reshape(-1, 3),
        "fell": reason is not None,
        "fall_reason": reason,
    }


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
