"""The footstep planner (eq. 1 to 4): hips, Raibert term, clipping, yaw (no MuJoCo)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import HIP_POS_BODY, rot_z

from gait_env.config_loader import from_dict
from gait_env.core.planning.footstep import FootstepConfig, plan_footholds
from gait_env.errors import ConfigError

GROUND_Z = 0.02
STANCE_S = np.full(4, 0.13)
BASE = np.array([1.0, -2.0, 0.29])
# The stance points: the ab/ad joints moved outward by the hip link.
STANCE_POINTS = HIP_POS_BODY + np.outer(
    np.sign(HIP_POS_BODY[:, 1]), [0.0, FootstepConfig().lateral_offset_m, 0.0]
)


def plan(
    vel=(0.0, 0.0, 0.0),
    cmd=(0.0, 0.0, 0.0),
    yaw: float = 0.0,
    yaw_rate: float = 0.0,
    touchdown: np.ndarray | None = None,
    config: FootstepConfig | None = None,
) -> np.ndarray:
    return plan_footholds(
        HIP_POS_BODY,
        BASE,
        yaw,
        np.asarray(vel, dtype=float),
        np.asarray(cmd, dtype=float),
        yaw_rate,
        np.zeros(4) if touchdown is None else np.asarray(touchdown, dtype=float),
        STANCE_S,
        GROUND_Z,
        config or FootstepConfig(),
    )


def test_at_rest_footholds_are_under_the_hips() -> None:
    feet = plan(touchdown=np.array([0.0, 0.1, 0.05, np.inf]))
    np.testing.assert_allclose(feet[:, :2], BASE[:2] + STANCE_POINTS[:, :2], atol=1e-12)
    np.testing.assert_allclose(feet[:, 2], GROUND_Z)


def test_raibert_term_steps_further_when_faster_than_commanded() -> None:
    config = FootstepConfig(use_centrifugal=False)
    on_command = plan(vel=(0.5, 0.0, 0.0), cmd=(0.5, 0.0, 0.0), config=config)
    too_fast = plan(vel=(0.7, 0.0, 0.0), cmd=(0.5, 0.0, 0.0), config=config)
    too_slow = plan(vel=(0.3, 0.0, 0.0), cmd=(0.5, 0.0, 0.0), config=config)
    assert np.all(too_fast[:, 0] > on_command[:, 0])
    assert np.all(too_slow[:, 0] < on_command[:, 0])
    # Eq. 3 exactly: t_stance / 2 v + k (v - v_cmd).
    expected = BASE[0] + STANCE_POINTS[:, 0] + 0.5 * STANCE_S * 0.7 + config.raibert_gain * 0.2
    np.testing.assert_allclose(too_fast[:, 0], expected, atol=1e-12)
    np.testing.assert_allclose(too_fast[:, 1], BASE[1] + STANCE_POINTS[:, 1], atol=1e-12)


def test_hips_move_with_the_command_until_touchdown() -> None:
    touchdown = np.array([0.0, 0.1, 0.2, 0.0])
    config = FootstepConfig(raibert_gain=0.0)
    feet = plan(vel=(0.0, 0.0, 0.0), cmd=(1.0, 0.0, 0.0), touchdown=touchdown, config=config)
    np.testing.assert_allclose(feet[:, 0], BASE[0] + STANCE_POINTS[:, 0] + touchdown * 1.0, atol=1e-12)


def test_offset_is_clipped() -> None:
    config = FootstepConfig(max_offset_m=0.05)
    feet = plan(vel=(3.0, -3.0, 0.0), cmd=(0.0, 0.0, 0.0), config=config)
    offset = feet[:, :2] - (BASE[:2] + STANCE_POINTS[:, :2])
    np.testing.assert_allclose(offset, np.tile([0.05, -0.05], (4, 1)), atol=1e-12)
    unclipped = plan(vel=(3.0, -3.0, 0.0), config=dataclasses.replace(config, max_offset_m=0.4))
    assert np.all(np.abs(unclipped[:, :2] - (BASE[:2] + STANCE_POINTS[:, :2])) > 0.05)


@pytest.mark.parametrize("yaw", [0.3, -1.2, np.pi / 2, 3.0])
def test_yaw_rotates_the_hips(yaw: float) -> None:
    feet = plan(yaw=yaw)
    np.testing.assert_allclose(feet[:, :2], BASE[:2] + (STANCE_POINTS @ rot_z(yaw).T)[:, :2], atol=1e-12)


def test_turning_rotates_the_hips_by_the_yaw_at_touchdown() -> None:
    touchdown = np.array([0.0, 0.1, 0.2, 0.3])
    feet = plan(yaw=0.2, yaw_rate=1.0, touchdown=touchdown, config=FootstepConfig(use_centrifugal=False))
    for leg in range(4):
        hip = rot_z(0.2 + touchdown[leg]) @ STANCE_POINTS[leg]
        np.testing.assert_allclose(feet[leg, :2], BASE[:2] + hip[:2], atol=1e-12)


@pytest.mark.parametrize("gain", [0.5, 1.0])
def test_centrifugal_term_steps_out_of_the_turn(gain: float) -> None:
    # Forward (+x) while turning left (+yaw rate): eq. 4, v x w, puts the feet to the right (-y),
    # outboard, so that the legs push the body toward the centre of the turn.
    with_term = plan(
        vel=(1.0, 0.0, 0.0), cmd=(1.0, 0.0, 0.0), yaw_rate=1.0, config=FootstepConfig(centrifugal_gain=gain)
    )
    no_term = FootstepConfig(use_centrifugal=False)
    without = plan(vel=(1.0, 0.0, 0.0), cmd=(1.0, 0.0, 0.0), yaw_rate=1.0, config=no_term)
    shift = with_term - without
    np.testing.assert_allclose(shift[:, 1], -gain * (BASE[2] / 9.81) * 1.0 * 1.0, atol=1e-12)
    np.testing.assert_allclose(shift[:, 0], 0.0, atol=1e-12)


def test_footstep_config_rejects_out_of_range() -> None:
    with pytest.raises(ConfigError, match="max_offset_m"):
        from_dict(FootstepConfig, {"max_offset_m": 1.0})
    with pytest.raises(ConfigError, match="raibert_gain"):
        from_dict(FootstepConfig, {"raibert_gain": -0.1})
    with pytest.raises(ConfigError, match="centrifugal_gain"):
        from_dict(FootstepConfig, {"centrifugal_gain": 3.0})


def test_zero_lateral_offset_steps_under_the_ab_ad_joints() -> None:
    feet = plan(config=FootstepConfig(lateral_offset_m=0.0))
    np.testing.assert_allclose(feet[:, :2], BASE[:2] + HIP_POS_BODY[:, :2], atol=1e-12)


def test_stance_points_are_where_the_model_stands() -> None:
    """The default offset puts the stance points under the home pose's feet (the MJCF's hip link)."""
    import mujoco

    from gait_env.sim.robot import MiniCheetah

    robot = MiniCheetah()
    robot.reset_home()
    mujoco.mj_forward(robot.model, robot.data)
    feet_body = (robot.feet_pos_world() - robot.base_pos_world()) @ robot.base_rot_world()
    hips = robot.hip_pos_body()
    stance = hips + np.outer(np.sign(hips[:, 1]), [0.0, FootstepConfig().lateral_offset_m, 0.0])
    np.testing.assert_allclose(stance[:, :2], feet_body[:, :2], atol=2e-3)
