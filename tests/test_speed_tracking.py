"""Speed tracking in closed loop: with the reference's ramp over the horizon the bound gets from a
stand to its command in about the time the ramp takes, and with the forward integral action the
gallop keeps no steady speed deficit. (What the controller hands the MPC for each, from a known
state, is tests/test_controller_reference.py; these runs show the settings are enough.)"""

from __future__ import annotations

import numpy as np

from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.planning.reference import Command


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


def test_the_bound_reaches_its_command_in_about_the_ramps_time() -> None:
    """3 m/s turning at 0.75 rad/s from a stand (the ramp at 2 m/s^2 reaches it at 1.5 s): the
    mean speed over 1.4-1.6 s is above 2.5 m/s (2.71 measured; 2.00 without the ramp over the
    horizon, the MPC then planning only the band's 0.3 m/s step)."""
    times, speeds = _forward_speeds("bound", Command(3.0, 0.0, 0.75), ControllerConfig(), 1.6)
    reached = float(np.mean(speeds[times >= 1.4]))
    assert reached > 2.5, reached


def test_the_gallop_keeps_no_steady_speed_deficit() -> None:
    """3.5 m/s turning at 0.75 rad/s: the mean signed speed error over 4-6 s is above
    -0.05 m/s (-0.03 measured; -0.09 without the forward integral action)."""
    command = Command(3.5, 0.0, 0.75)
    times, speeds = _forward_speeds("gallop", command, ControllerConfig(), 6.0)
    deficit = float(np.mean(speeds[times >= 4.0] - command.vx))
    assert deficit > -0.05, deficit
