"""What the controller hands its MPC at one MPC step from a known measured state: the reference's
ramp over the horizon, the forward, lateral, roll and pitch trims, each against a hand value
(the reference's own arithmetic is tested in tests/test_reference.py; here, that the controller
feeds it the measured state, the gait's gains and the settings, and passes on its trajectory).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gait_env.control.controller import LocomotionController
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import Gait, get_gait
from gait_env.core.planning.reference import Command
from gait_env.sim.robot import MiniCheetah

DT_S = ControllerConfig().mpc.dt_s


def _gains(name: str, lateral: float = 0.0, roll: float = 0.0, pitch: float = 0.0) -> Gait:
    gait = get_gait(name)
    tuning = replace(
        gait.tuning,
        lateral_integral_gain_per_s=lateral,
        roll_integral_gain_per_s=roll,
        pitch_integral_gain_per_s=pitch,
    )
    return replace(gait, tuning=tuning)


def _first_problem(
    gait: Gait,
    command: Command,
    start_vel_world: tuple[float, float, float] = (0.0, 0.0, 0.0),
    vel_world: tuple[float, float, float] = (0.0, 0.0, 0.0),
    roll_pitch_rad: tuple[float, float] = (0.0, 0.0),
    config: ControllerConfig | None = None,
) -> tuple[np.ndarray, MiniCheetah]:
    """The x_ref (h, 13) of the first MPC step: the controller started at the home pose moving
    at ``start_vel_world`` (the reference starts there), then the trunk set to ``vel_world``
    and tilted by ``roll_pitch_rad`` (the trims' measurement)."""
    robot = MiniCheetah()
    robot.reset_home()
    qpos, qvel = robot.get_state()
    qvel[0:3] = start_vel_world
    robot.set_state(qpos, qvel)
    controller = LocomotionController(robot, gait, config)
    controller.set_command(command)
    roll, pitch = roll_pitch_rad
    cr, sr, cp, sp = np.cos(roll / 2), np.sin(roll / 2), np.cos(pitch / 2), np.sin(pitch / 2)
    qpos[3:7] = [cr * cp, sr * cp, cr * sp, -sr * sp]  # roll about x, then pitch about y
    qvel[0:3] = vel_world
    robot.set_state(qpos, qvel)
    seen = []
    controller.problem_hook = lambda x0, x_ref, feet, plan: seen.append(x_ref.copy())
    controller.mpc_step()
    assert len(seen) == 1
    return seen[0], robot


@pytest.mark.parametrize("ramp_over_horizon", [True, False])
def test_from_a_stand_the_mpc_is_handed_the_ramp_to_the_command(ramp_over_horizon: bool) -> None:
    """Standing, commanded to 3 m/s: the speed of now is one ramp step (2 m/s^2 x 0.026 s) and
    step k of the horizon k more, up to the command; without the ramp over the horizon every
    step holds the speed of now (the MPC then plans a 0.05 m/s step)."""
    default = ControllerConfig()
    config = replace(default, reference=replace(default.reference, ramp_over_horizon=ramp_over_horizon))
    x_ref, _ = _first_problem(get_gait("bound"), Command(vx=3.0), config=config)
    step = config.reference.max_accel_m_s2 * DT_S
    k = np.arange(1, len(x_ref) + 1)
    expected = step + (np.minimum(3.0 - step, k * step) if ramp_over_horizon else 0.0)
    np.testing.assert_allclose(x_ref[:, 9], expected, atol=1e-9)
    np.testing.assert_allclose(x_ref[:, 10], 0.0, atol=1e-9)


@pytest.mark.parametrize("gain", [1.0, 0.0])
def test_a_speed_deficit_at_the_command_raises_the_mpcs_speed_by_the_forward_trim(gain: float) -> None:
    """The reference at its 0.5 m/s command, the robot 0.1 m/s short: the MPC is handed
    0.5 m/s plus gain x 0.026 s x 0.1 over the whole horizon (the controller-wide forward gain);
    a gain of 0 hands the command's speed."""
    default = ControllerConfig()
    config = replace(default, reference=replace(default.reference, forward_integral_gain_per_s=gain))
    x_ref, _ = _first_problem(
        get_gait("gallop"), Command(vx=0.5), (0.5, 0.0, 0.0), (0.4, 0.0, 0.0), config=config
    )
    np.testing.assert_allclose(x_ref[:, 9], 0.5 + gain * DT_S * 0.1, atol=1e-9)


@pytest.mark.parametrize("gain", [2.0, 0.0])
def test_a_sideways_slide_lowers_the_mpcs_lateral_speed_by_the_gaits_own_trim(gain: float) -> None:
    """A straight command, the robot sliding left at 0.1 m/s: a gait whose lateral gain is
    ``gain`` is handed a lateral speed of -gain x 0.026 s x 0.1 (the controller's default
    has no lateral gain: the gait's own is what integrates)."""
    x_ref, _ = _first_problem(_gains("gallop", lateral=gain), Command(), vel_world=(0.0, 0.1, 0.0))
    np.testing.assert_allclose(x_ref[:, 10], -gain * DT_S * 0.1, atol=1e-9)


@pytest.mark.parametrize(("roll_gain", "pitch_gain"), [(2.0, 3.0), (0.0, 0.0)])
def test_a_steady_tilt_is_handed_to_the_mpc_as_the_gaits_roll_and_pitch_trims(
    roll_gain: float, pitch_gain: float
) -> None:
    """Running at 1 m/s rolled 0.02 rad and pitched 0.05 rad: the MPC's roll and pitch
    references on every step of the horizon are -gain x 0.026 s x the measured angle (the
    robot's own reading), the gait's gains; none for a gait without them."""
    x_ref, robot = _first_problem(
        _gains("bound", roll=roll_gain, pitch=pitch_gain), Command(vx=1.0), (1.0, 0.0, 0.0), (1.0, 0.0, 0.0),
        roll_pitch_rad=(0.02, 0.05),
    )  # fmt: skip
    roll, pitch, _ = robot.base_rpy()
    assert abs(roll) > 0.015 and abs(pitch) > 0.04
    np.testing.assert_allclose(x_ref[:, 0], -roll_gain * DT_S * roll, atol=1e-12)
    np.testing.assert_allclose(x_ref[:, 1], -pitch_gain * DT_S * pitch, atol=1e-12)


def test_the_shipped_gaits_trims_reach_the_mpc() -> None:
    """The gaits as shipped, each at the measurement its trim answers: the gallop's lateral
    trim, the bound's pitch trim and the trot's roll trim each move the MPC's reference against
    the error, by the gait's own gain; the walk has none of them."""
    cases = {
        "gallop": ((0.0, 0.1, 0.0), (0.0, 0.0), 10, "lateral_integral_gain_per_s", 0.1),
        "bound": ((1.0, 0.0, 0.0), (0.0, 0.05), 1, "pitch_integral_gain_per_s", None),
        "trot": ((1.0, 0.0, 0.0), (0.02, 0.0), 0, "roll_integral_gain_per_s", None),
    }
    for name, (vel, tilt, column, gain_name, error) in cases.items():
        gait = get_gait(name)
        gain = getattr(gait.tuning, gain_name)
        assert gain is not None and gain > 0.0, name
        start = vel if error is None else (0.0, 0.0, 0.0)
        x_ref, robot = _first_problem(gait, Command(vx=vel[0]), start, vel, tilt)
        measured = error if error is not None else robot.base_rpy()[column]
        np.testing.assert_allclose(x_ref[:, column], -gain * DT_S * measured, atol=1e-9, err_msg=name)
        walk, _ = _first_problem(get_gait("walk"), Command(vx=vel[0]), start, vel, tilt)
        np.testing.assert_allclose(walk[:, column], 0.0, atol=1e-9, err_msg=f"walk as {name}")
