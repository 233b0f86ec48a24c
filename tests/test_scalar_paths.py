"""The MPC step's float arithmetic against the numpy forms it replaced: equal to the bit.

The controller's per-MPC-step planning (body reference, measured state) runs in scalar
arithmetic, or compiled (the reference's states, :mod:`gait_env.core.kernels.plan_kernels`), because
numpy's per-call overhead on 2-, 3- and 4-vectors cost more than the arithmetic. Each op is the
one the vector form did, so the closed loop's trajectories stay the same; these tests hold each
piece to the plain numpy form (no MuJoCo but for the rpy test).

To the bit where numpy's float64 sin, cos, arcsin and arctan2 are libm's (``math``), as on
this project's x86-64 machines; where numpy has its own SIMD forms of them (AVX-512 builds)
they may differ in the last place, and the tests allow float rounding instead.
"""

from __future__ import annotations

import numpy as np
import pytest

from gait_env.core.mpc.convex_mpc import STATE_DIM
from gait_env.core.planning.reference import BodyReference, Command, ReferenceConfig, wrap_angle
from gait_env.core.spatial import GRAVITY_M_S2


def _numpy_is_libm() -> bool:
    import math

    x = np.random.default_rng(9).uniform(-10.0, 10.0, 4096)
    pairs = [(np.sin, math.sin, x), (np.cos, math.cos, x), (np.arcsin, math.asin, x / 10.0)]
    same = all(np.array_equal(f(v), [g(u) for u in v.tolist()]) for f, g, v in pairs)
    return same and np.array_equal(
        np.arctan2(x, x[::-1]), [math.atan2(a, b) for a, b in zip(x, x[::-1], strict=True)]
    )


NUMPY_IS_LIBM = _numpy_is_libm()


def assert_same(actual, expected) -> None:
    """Equal to the bit where numpy's transcendentals are libm's; else to float rounding."""
    if NUMPY_IS_LIBM:
        np.testing.assert_array_equal(actual, expected)
    else:
        np.testing.assert_allclose(actual, expected, rtol=1e-13, atol=1e-13)


def _numpy_update(
    ref: BodyReference, dt_s: float, command: Command, measured: np.ndarray, measured_vel: np.ndarray
) -> None:
    """BodyReference.update as it was written on (2,)-vectors."""
    target = np.array([command.vx, command.vy])
    step = ref.config.max_accel_m_s2 * dt_s
    ref.vel_body = ref.vel_body + np.clip(target - ref.vel_body, -step, step)
    c, s = np.cos(ref.yaw), np.sin(ref.yaw)
    vx, vy = float(measured_vel[0]), float(measured_vel[1])
    measured_body = np.array([c * vx + s * vy, -s * vx + c * vy])
    # The speed's magnitude at most the band above the measured one's, per component.
    limit = np.abs(measured_body) + ref.config.max_speed_error_m_s
    ref.vel_body = np.clip(ref.vel_body, -limit, limit)
    yaw_step = ref.config.max_yaw_accel_rad_s2 * dt_s
    ref.yaw_rate += float(np.clip(command.yaw_rate - ref.yaw_rate, -yaw_step, yaw_step))
    c, s = np.cos(ref.yaw), np.sin(ref.yaw)
    ref.pos_xy = ref.pos_xy + dt_s * np.array(
        [c * ref.vel_body[0] - s * ref.vel_body[1], s * ref.vel_body[0] + c * ref.vel_body[1]]
    )
    ref.yaw += ref.yaw_rate * dt_s
    limit = ref.config.max_position_error_m
    ref.pos_xy = measured[:2] + np.clip(ref.pos_xy - measured[:2], -limit, limit)


def _numpy_trajectory(ref: BodyReference, horizon: int, dt_s: float) -> np.ndarray:
    """BodyReference.trajectory as it was written on (h,)-vectors (untrimmed), with the ramp
    over the horizon toward ``target_body`` where the config has it."""
    k = np.arange(1, horizon + 1) * dt_s
    yaw = ref.yaw + ref.yaw_rate * k
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = ref.vel_body
    ramp = ref.config.max_accel_m_s2 * dt_s * np.arange(1, horizon + 1) * ref.config.ramp_over_horizon
    step_vx = vx + np.clip(ref.target_body[0] - vx, -ramp, ramp)
    step_vy = vy + np.clip(ref.target_body[1] - vy, -ramp, ramp)
    vel_x, vel_y = c * step_vx - s * step_vy, s * step_vx + c * step_vy
    out = np.zeros((horizon, STATE_DIM))
    out[:, 2] = yaw
    first_x = np.cos(ref.yaw) * vx - np.sin(ref.yaw) * vy
    first_y = np.sin(ref.yaw) * vx + np.cos(ref.yaw) * vy
    out[:, 3] = ref.pos_xy[0] + np.cumsum(np.concatenate([[first_x], vel_x[:-1]])) * dt_s
    out[:, 4] = ref.pos_xy[1] + np.cumsum(np.concatenate([[first_y], vel_y[:-1]])) * dt_s
    out[:, 5] = ref.nominal_height_m
    out[:, 8] = ref.yaw_rate
    out[:, 9], out[:, 10] = vel_x, vel_y
    out[:, 12] = -GRAVITY_M_S2
    return out


@pytest.mark.parametrize("ramp_over_horizon", [False, True])
def test_reference_update_and_trajectory_are_the_numpy_forms(ramp_over_horizon: bool) -> None:
    rng = np.random.default_rng(0)
    config = ReferenceConfig(
        max_accel_m_s2=1.7,
        max_yaw_accel_rad_s2=3.1,
        max_position_error_m=0.05,
        max_speed_error_m_s=0.25,
        ramp_over_horizon=ramp_over_horizon,
        forward_integral_gain_per_s=0.0,  # the trims: tests/test_reference.py
    )
    fast, plain = BodyReference(0.29, config), BodyReference(0.29, config)
    for ref in (fast, plain):
        ref.reset(np.array([0.3, -0.2, 0.29]), 3.0, np.array([0.4, -0.1]), 0.7)
    measured = np.array([0.3, -0.2, 0.29])
    for step in range(300):
        if step % 40 == 0:
            command = Command(*rng.uniform([-2.0, -0.6, -2.0], [3.5, 0.6, 2.0]))
        measured = measured + rng.normal(0.0, 0.03, 3)
        measured_vel = np.array([command.vx, command.vy, 0.0]) + rng.normal(0.0, 0.4, 3)
        fast.update(0.026, command, measured, measured_vel)
        _numpy_update(plain, 0.026, command, measured, measured_vel)
        plain.target_body = (command.vx, command.vy)
        assert_same(fast.vel_body, plain.vel_body)
        assert_same(fast.pos_xy, plain.pos_xy)
        assert_same([fast.yaw, fast.yaw_rate], [plain.yaw, plain.yaw_rate])
        assert_same(fast.trajectory(10, 0.026), _numpy_trajectory(plain, 10, 0.026))
        c, s = np.cos(plain.yaw), np.sin(plain.yaw)
        vx, vy = plain.vel_body
        assert_same(fast.vel_world(), [c * vx - s * vy, s * vx + c * vy, 0.0])
        measured_yaw = float(rng.uniform(-np.pi, np.pi))
        assert_same(fast.unwrap_yaw(measured_yaw), plain.yaw + float(wrap_angle(measured_yaw - plain.yaw)))
    assert fast.trajectory(0, 0.026).shape == (0, STATE_DIM)


def test_rpy_floats_are_the_numpy_rpy() -> None:
    from gait_env.sim.robot import MiniCheetah

    robot = MiniCheetah()
    robot.reset_home()
    rng = np.random.default_rng(2)
    for _ in range(200):
        qpos, qvel = robot.get_state()
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
        robot.set_state(qpos, qvel)
        r = robot.data.xmat[robot.trunk_id]
        expected = (np.arctan2(r[7], r[8]), -np.arcsin(np.clip(r[6], -1.0, 1.0)), np.arctan2(r[3], r[0]))
        assert_same(robot.base_rpy_floats(), expected)
        assert_same(robot.base_yaw(), expected[2])


def test_reference_trajectory_of_no_steps_and_of_one() -> None:
    ref = BodyReference(0.29, ReferenceConfig())
    ref.reset(np.array([1.0, 2.0, 0.29]), 0.5, np.array([1.0, 0.2]), 0.3)
    assert ref.trajectory(0, 0.026).shape == (0, STATE_DIM)
    assert_same(ref.trajectory(1, 0.026), _numpy_trajectory(ref, 1, 0.026))
