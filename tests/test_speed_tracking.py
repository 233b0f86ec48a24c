"""Speed tracking in closed loop: the reference's ramp over the horizon gets a bound from a stand
to its command in about the time the ramp takes, and the forward integral action takes away the
gallop's steady speed deficit. Each against the same run without it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gait_env.closed_loop import ClosedLoop
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.reference import Command


def _forward_speeds(gait: str, command: Command, config: ControllerConfig, duration_s: float) -> tuple:
    """(times, body-frame forward speeds) of a run from start 1, one sample per leg tick, s and m/s."""
    loop = ClosedLoop(gait, config, seed=1, command=command)
    times, speeds = [], []
    for tick in range(int(duration_s / loop.leg_dt_s)):
        loop.tick()
        times.append((tick + 1) * loop.leg_dt_s)
        speeds.append(loop.robot.base_lin_vel_body()[0])
    assert loop.fall_check() is None
    return np.array(times), np.array(speeds)


def test_the_horizon_ramp_brings_the_bound_to_speed_sooner() -> None:
    """3 m/s turning at 0.75 rad/s from a stand (the ramp at 2 m/s^2 reaches it at 1.5 s): the
    mean speed over 1.4-1.6 s was 2.71 m/s with the ramp over the horizon, 2.00 without (the MPC
    then plans only the band's 0.3 m/s step)."""
    command = Command(3.0, 0.0, 0.75)
    default = ControllerConfig()
    assert default.reference.ramp_over_horizon
    flat = replace(default, reference=replace(default.reference, ramp_over_horizon=False))
    reached = []
    for config in (default, flat):
        times, speeds = _forward_speeds("bound", command, config, 1.6)
        reached.append(float(np.mean(speeds[times >= 1.4])))
    assert reached[0] > 2.5, reached
    assert reached[1] < 2.2, reached


def test_the_forward_trim_takes_away_the_gallops_speed_deficit() -> None:
    """3.5 m/s turning at 0.75 rad/s: the mean signed speed error over 4-6 s was -0.03 m/s with
    the forward integral action and -0.09 without."""
    command = Command(3.5, 0.0, 0.75)
    default = ControllerConfig()
    assert default.reference.forward_integral_gain_per_s == 1.0
    untrimmed = replace(default, reference=replace(default.reference, forward_integral_gain_per_s=0.0))
    deficits = []
    for config in (default, untrimmed):
        times, speeds = _forward_speeds("gallop", command, config, 6.0)
        deficits.append(float(np.mean(speeds[times >= 4.0] - command.vx)))
    assert deficits[0] > -0.05, deficits
    assert deficits[1] < -0.07, deficits
