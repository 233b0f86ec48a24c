"""The body reference: its ramp (now and over the horizon), its position and speed kept near the
measured ones, its forward and lateral integral actions and its roll and pitch compensation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gait_env.core.gait.gaits import GaitTuning
from gait_env.core.planning.reference import (
    ATTITUDE_TRIM_MAX_RAD,
    ATTITUDE_TRIM_MIN_SPEED_M_S,
    ATTITUDE_TRIM_RATE_RAD_S,
    FORWARD_TRIM_MAX_M_S,
    FORWARD_TRIM_RATE_M_S2,
    LATERAL_TRIM_MAX_M_S,
    LATERAL_TRIM_RATE_M_S2,
    BodyReference,
    Command,
    ReferenceConfig,
)
from gait_env.errors import ConfigError

DT_S = 0.026


def _reference(yaw: float = 0.0, **config: float) -> BodyReference:
    ref = BodyReference(0.29, ReferenceConfig(**config))
    ref.reset(np.zeros(3), yaw, np.zeros(2), 0.0)
    return ref


def _world(yaw: float, forward: float, left: float = 0.0) -> np.ndarray:
    """(3,) a yaw-frame velocity in the world frame, m/s."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * forward - s * left, s * forward + c * left, 0.0])


def test_the_reference_ramps_at_its_limit_while_the_robot_follows() -> None:
    """A robot that keeps up: the speed grows by max_accel dt a step, 2 m/s^2 x 10 x 0.026 s."""
    ref = _reference()
    for _ in range(10):
        ref.update(DT_S, Command(vx=3.0), np.zeros(3), _world(0.0, ref.vel_body[0]))
    assert ref.vel_body[0] == pytest.approx(10 * 2.0 * DT_S)


@pytest.mark.parametrize("yaw", [0.0, 1.1, -2.9])
def test_the_reference_speed_stays_within_the_band_of_a_robot_that_lags(yaw: float) -> None:
    """A robot stuck at 1 m/s forward and 0.2 m/s to the right, whatever its heading: the
    reference, commanded to 3 m/s, stops 0.3 m/s ahead; sideways it ramps to the command, 0."""
    ref = _reference(yaw)
    measured = _world(yaw, 1.0, -0.2)
    for _ in range(60):
        ref.update(DT_S, Command(vx=3.0), np.zeros(3), measured)
    np.testing.assert_allclose(ref.vel_body, [1.3, 0.0], atol=1e-12)
    # Without the band it runs on to the command.
    free = _reference(yaw, max_speed_error_m_s=100.0)
    for _ in range(60):
        free.update(DT_S, Command(vx=3.0), np.zeros(3), measured)
    np.testing.assert_allclose(free.vel_body, [3.0, 0.0], atol=1e-12)


def test_the_reference_slows_down_at_its_limit_whatever_the_robot_does() -> None:
    """A robot that keeps 2.5 m/s, commanded to 1 m/s: the band holds back no braking."""
    ref = _reference(1.1)
    ref.vel_body[:] = (2.5, 0.0)
    for _ in range(10):
        ref.update(DT_S, Command(vx=1.0), np.zeros(3), _world(1.1, 2.5))
    assert ref.vel_body[0] == pytest.approx(2.5 - 10 * 2.0 * DT_S)
    # Reversing: the reference may pass through zero and grow backwards up to the band.
    for _ in range(60):
        ref.update(DT_S, Command(vx=-1.0), np.zeros(3), _world(1.1, 0.0))
    assert ref.vel_body[0] == pytest.approx(-0.3)


def test_the_desired_position_stays_within_its_limit() -> None:
    ref = _reference(max_speed_error_m_s=100.0)
    for _ in range(50):
        ref.update(DT_S, Command(vx=2.0), np.zeros(3), np.zeros(3))
    assert np.abs(ref.pos_xy).max() == pytest.approx(0.1)


def test_a_negative_band_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="max_speed_error_m_s"):
        ReferenceConfig(max_speed_error_m_s=-0.1)


# --- lateral integral action ---------------------------------------------------------------


@pytest.mark.parametrize("yaw", [0.0, 2.0])
def test_the_lateral_trim_integrates_a_steady_slide_and_stops_at_its_bound(yaw: float) -> None:
    """A robot sliding left at 0.1 m/s past a straight command: the trim grows by gain x dt x
    0.1 a step (the known answer; slower than its rate limit), the MPC's lateral speed is
    lowered by it, the command's reference (trimmed=False) is not; past LATERAL_TRIM_MAX_M_S
    it stops."""
    ref = _reference(yaw, lateral_integral_gain_per_s=2.0)
    for step in range(1, 11):
        ref.update(DT_S, Command(vx=1.0), np.zeros(3), _world(yaw, ref.vel_body[0], 0.1))
        assert ref.lateral_trim == pytest.approx(step * 2.0 * DT_S * 0.1)
    mpc, command = ref.trajectory(3, DT_S), ref.trajectory(3, DT_S, trimmed=False)
    left = np.array([-math.sin(yaw), math.cos(yaw)])  # the yaw frame's lateral axis, world
    np.testing.assert_allclose((mpc[:, 9:11] - command[:, 9:11]) @ left, -ref.lateral_trim, atol=1e-12)
    np.testing.assert_allclose(command[:, 9:11] @ left, ref.vel_body[1], atol=1e-12)
    for _ in range(2000):
        ref.update(DT_S, Command(vx=1.0), np.zeros(3), _world(yaw, ref.vel_body[0], 0.5))
    assert ref.lateral_trim == pytest.approx(LATERAL_TRIM_MAX_M_S)


def test_each_gait_keeps_its_own_trim_and_the_mpcs_trim_follows_at_a_bounded_rate() -> None:
    """Per gait: its trim integrates while it is in force and is kept while it is not; a gait
    without a gain has none. The trim handed to the MPC moves to the gait's at most
    LATERAL_TRIM_RATE_M_S2 x dt a step, so a switch does not step it, and while it slews the
    gait's own trim does not integrate (the error is then the switch's, not the gait's)."""
    ref = _reference()
    ref.set_trim_gains("gallop", 1.0, 0.0, 0.0)
    for _ in range(40):
        ref.update(DT_S, Command(), np.zeros(3), _world(0.0, 0.0, -0.2))
    gallop_trim = ref.gait_lateral_trim("gallop")
    assert gallop_trim == pytest.approx(-40 * DT_S * 0.2)
    assert ref.lateral_trim == pytest.approx(gallop_trim)  # 0.2 m/s^2: under the rate limit
    ref.set_trim_gains("bound", 0.0, 0.0, 0.0)  # no gain: the MPC's trim heads for 0, one step at a time
    ref.update(DT_S, Command(), np.zeros(3), np.zeros(3))
    assert ref.lateral_trim == pytest.approx(gallop_trim + LATERAL_TRIM_RATE_M_S2 * DT_S)
    for _ in range(26):  # 0.208 m/s at 0.3 m/s^2: 27 steps of 0.026 s
        ref.update(DT_S, Command(), np.zeros(3), np.zeros(3))
    assert ref.lateral_trim == 0.0
    copy = ref.copy()
    ref.set_trim_gains("gallop", 1.0, 0.0, 0.0)  # back in the gallop: the MPC's trim slews back first
    for _ in range(26):
        ref.update(DT_S, Command(), np.zeros(3), _world(0.0, 0.0, -0.2))
        assert ref.gait_lateral_trim("gallop") == gallop_trim  # no integration while it slews
    ref.update(DT_S, Command(), np.zeros(3), _world(0.0, 0.0, -0.2))  # within a step: it goes on
    assert ref.gait_lateral_trim("gallop") == pytest.approx(gallop_trim - DT_S * 0.2)
    assert copy.gait_lateral_trim("gallop") == gallop_trim  # the copy's trims are its own
    ref.reset(np.zeros(3), 0.0, np.zeros(2), 0.0)
    assert ref.lateral_trim == 0.0 and ref.gait_lateral_trim("gallop") == 0.0


def test_a_gait_without_its_own_gain_takes_the_references() -> None:
    ref = _reference(lateral_integral_gain_per_s=2.0)
    ref.set_trim_gains("walk", None, 0.0, 0.0)
    ref.update(DT_S, Command(), np.zeros(3), _world(0.0, 0.0, 0.1))
    assert ref.gait_lateral_trim("walk") == pytest.approx(2.0 * DT_S * 0.1)
    ref.set_trim_gains("walk", 0.0, 0.0, 0.0)  # its own gain of 0 turns it off
    ref.update(DT_S, Command(), np.zeros(3), _world(0.0, 0.0, 0.1))
    assert ref.gait_lateral_trim("walk") == pytest.approx(2.0 * DT_S * 0.1)


def test_a_negative_lateral_gain_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="lateral_integral_gain_per_s"):
        ReferenceConfig(lateral_integral_gain_per_s=-1.0)
    with pytest.raises(ConfigError, match="lateral_integral_gain_per_s"):
        GaitTuning(lateral_integral_gain_per_s=-1.0)


def test_the_attitude_trims_integrate_a_steady_tilt_and_stop_at_their_bound() -> None:
    """A robot running forward pitched 0.05 rad nose down and rolled 0.02 rad: each gait's trim
    falls by gain x dt x its angle a step (the known answer; slower than the rate limit), the
    MPC's roll and pitch references are the trims on every step of the horizon, the
    command's (trimmed=False) are 0; past ATTITUDE_TRIM_MAX_RAD they stop. A gain of 0 keeps
    its axis level."""
    ref = _reference(roll_integral_gain_per_s=2.0, pitch_integral_gain_per_s=3.0)
    for step in range(1, 11):
        ref.update(DT_S, Command(vx=1.0), np.zeros(3), _world(0.0, 1.0), (0.02, 0.05))
        assert ref.pitch_trim == pytest.approx(-step * 3.0 * DT_S * 0.05)
        assert ref.roll_trim == pytest.approx(-step * 2.0 * DT_S * 0.02)
    mpc, command = ref.trajectory(4, DT_S), ref.trajectory(4, DT_S, trimmed=False)
    np.testing.assert_array_equal(mpc[:, 0], ref.roll_trim)
    np.testing.assert_array_equal(mpc[:, 1], ref.pitch_trim)
    np.testing.assert_array_equal(command[:, 0:2], 0.0)
    np.testing.assert_array_equal(np.delete(mpc, [0, 1], axis=1), np.delete(command, [0, 1], axis=1))
    for _ in range(2000):
        ref.update(DT_S, Command(vx=1.0), np.zeros(3), _world(0.0, 1.0), (-0.3, 0.3))
    assert ref.pitch_trim == pytest.approx(-ATTITUDE_TRIM_MAX_RAD)
    assert ref.roll_trim == pytest.approx(ATTITUDE_TRIM_MAX_RAD)
    pitch_only = _reference(pitch_integral_gain_per_s=3.0)
    pitch_only.update(DT_S, Command(vx=1.0), np.zeros(3), _world(0.0, 1.0), (0.02, 0.05))
    assert pitch_only.roll_trim == 0.0 and pitch_only.pitch_trim < 0.0


def test_the_pitch_trim_holds_when_slow_or_unmeasured_and_is_off_by_default() -> None:
    """Below ATTITUDE_TRIM_MIN_SPEED_M_S, or without a measured attitude, the trim holds its
    value; the reference's default gains are 0 (no trim at all)."""
    ref = _reference(pitch_integral_gain_per_s=3.0)
    ref.update(DT_S, Command(vx=1.0), np.zeros(3), _world(0.0, 1.0), (0.0, 0.05))
    held = ref.pitch_trim
    assert held < 0.0
    slow = 0.5 * ATTITUDE_TRIM_MIN_SPEED_M_S
    ref.update(DT_S, Command(vx=slow), np.zeros(3), _world(0.0, slow), (0.0, 0.05))
    ref.update(DT_S, Command(vx=1.0), np.zeros(3), _world(0.0, 1.0), None)
    assert ref.pitch_trim == held
    default = _reference()
    default.update(DT_S, Command(vx=1.0), np.zeros(3), _world(0.0, 1.0), (0.0, 0.05))
    assert default.pitch_trim == 0.0 and default.roll_trim == 0.0
    np.testing.assert_array_equal(default.trajectory(3, DT_S)[:, 0:2], 0.0)


def test_each_gait_keeps_its_own_pitch_trim_and_the_mpcs_follows_at_a_bounded_rate() -> None:
    """The bound's pitch trim is kept while the gallop (no gain) is in force; the MPC's pitch
    reference moves to 0 at ATTITUDE_TRIM_RATE_RAD_S x dt a step, not at once, and back."""
    ref = _reference()
    ref.set_trim_gains("bound", 0.0, 0.0, 3.0)
    for _ in range(20):
        ref.update(DT_S, Command(vx=2.0), np.zeros(3), _world(0.0, 2.0), (0.0, 0.1))
    bound_trim = ref.gait_attitude_trim("bound")[1]
    assert bound_trim == pytest.approx(-20 * 3.0 * DT_S * 0.1)
    assert ref.pitch_trim == pytest.approx(bound_trim)
    ref.set_trim_gains("gallop", 0.0, 0.0, 0.0)
    ref.update(DT_S, Command(vx=2.0), np.zeros(3), _world(0.0, 2.0), (0.0, 0.1))
    assert ref.pitch_trim == pytest.approx(bound_trim + ATTITUDE_TRIM_RATE_RAD_S * DT_S)
    for _ in range(20):
        ref.update(DT_S, Command(vx=2.0), np.zeros(3), _world(0.0, 2.0), (0.0, 0.1))
    assert ref.pitch_trim == 0.0 and ref.gait_attitude_trim("gallop")[1] == 0.0
    assert ref.gait_attitude_trim("bound")[1] == bound_trim
    copy = ref.copy()
    ref.set_trim_gains("bound", 0.0, 0.0, 3.0)
    ref.update(DT_S, Command(vx=2.0), np.zeros(3), _world(0.0, 2.0), (0.0, 0.1))
    assert ref.pitch_trim == pytest.approx(-ATTITUDE_TRIM_RATE_RAD_S * DT_S)
    assert ref.gait_attitude_trim("bound")[1] == bound_trim  # no integration while it slews
    assert copy.pitch_trim == 0.0


@pytest.mark.parametrize("name", ["roll_integral_gain_per_s", "pitch_integral_gain_per_s"])
def test_a_negative_attitude_gain_is_refused_by_name(name: str) -> None:
    with pytest.raises(ConfigError, match=name):
        ReferenceConfig(**{name: -1.0})
    with pytest.raises(ConfigError, match=name):
        GaitTuning(**{name: -1.0})


@pytest.mark.parametrize("ramp_over_horizon", [True, False])
def test_the_horizon_ramps_on_toward_the_command(ramp_over_horizon: bool) -> None:
    """At 1 m/s forward, commanded to 3 m/s forward and 0.4 m/s to the right (the band wide): step
    k of the horizon runs at the speed of now moved toward the command by at most 2 m/s^2 x k x dt
    (reaching 3 m/s forward at step 38, the lateral command at step 7), and its positions
    integrate those speeds (Euler: step k's position from step k - 1's speed). Without the ramp
    the horizon holds the speed of now."""
    ref = _reference(max_speed_error_m_s=100.0, ramp_over_horizon=ramp_over_horizon)
    ref.reset(np.zeros(3), 0.0, np.array([1.0, 0.0]), 0.0)
    ref.update(DT_S, Command(vx=3.0, vy=-0.4), np.zeros(3), _world(0.0, 1.0))
    now = ref.vel_body.copy()
    np.testing.assert_allclose(now, [1.0 + 2.0 * DT_S, -2.0 * DT_S], atol=1e-12)
    x = ref.trajectory(45, DT_S)
    k = np.arange(1, 46)
    reach = 2.0 * DT_S * k if ramp_over_horizon else np.zeros(45)
    np.testing.assert_allclose(x[:, 9], now[0] + np.minimum(3.0 - now[0], reach), atol=1e-12)
    np.testing.assert_allclose(x[:, 10], now[1] - np.minimum(0.4 + now[1], reach), atol=1e-12)
    speeds = np.vstack([now, x[:-1, 9:11]])
    np.testing.assert_allclose(x[:, 3:5], ref.pos_xy + np.cumsum(speeds, axis=0) * DT_S, atol=1e-12)
    if ramp_over_horizon:
        assert x[37, 9] == pytest.approx(3.0) and x[36, 9] < 3.0
        assert x[6, 10] == pytest.approx(-0.4) and x[5, 10] > -0.4


def test_the_forward_trim_integrates_a_steady_deficit_once_the_ramp_is_done() -> None:
    """A robot that runs 0.1 m/s short of the reference: while the reference ramps to 0.5 m/s
    the trim stays 0 (the error is the ramp's); then it integrates gain x dt x 0.1 a step, raises
    the MPC's forward speed, over the whole horizon, by itself (not the untrimmed reference's),
    and stops at its bound."""
    ref = _reference(forward_integral_gain_per_s=2.0)
    ref.set_trim_gains("trot", None, None, None)
    ramped = 0
    for _ in range(120):
        coming = min(ref.vel_body[0] + 2.0 * DT_S, 0.5)  # the reference after this update
        ref.update(DT_S, Command(vx=0.5), np.zeros(3), _world(0.0, coming - 0.1))
        if ref.vel_body[0] < 0.5:
            assert ref.forward_trim == 0.0 and ref.gait_forward_trim("trot") == 0.0
            continue
        ramped += 1
        if ramped <= 20:  # 2 x 0.026 x 0.1 a step, under the handed trim's rate step
            assert ref.gait_forward_trim("trot") == pytest.approx(-ramped * 2.0 * DT_S * 0.1)
            assert ref.forward_trim == pytest.approx(ref.gait_forward_trim("trot"))
    assert 2.0 * DT_S * 0.1 < FORWARD_TRIM_RATE_M_S2 * DT_S
    assert ref.gait_forward_trim("trot") == pytest.approx(-FORWARD_TRIM_MAX_M_S)
    assert ref.forward_trim == pytest.approx(-FORWARD_TRIM_MAX_M_S)
    mpc, plain = ref.trajectory(10, DT_S), ref.trajectory(10, DT_S, trimmed=False)
    np.testing.assert_allclose(plain[:, 9], 0.5, atol=1e-12)
    np.testing.assert_allclose(mpc[:, 9], 0.5 + FORWARD_TRIM_MAX_M_S, atol=1e-12)
    copy = ref.copy()
    copy.update(DT_S, Command(vx=0.5), np.zeros(3), _world(0.0, 0.9))
    assert ref.gait_forward_trim("trot") == pytest.approx(-FORWARD_TRIM_MAX_M_S)  # the copy's own
    assert copy.gait_forward_trim("trot") > -FORWARD_TRIM_MAX_M_S


def test_the_forward_trim_is_off_with_a_zero_gain_and_a_negative_gain_is_refused() -> None:
    ref = _reference(forward_integral_gain_per_s=0.0)
    for _ in range(60):
        ref.update(DT_S, Command(vx=0.5), np.zeros(3), _world(0.0, ref.vel_body[0] - 0.1))
    assert ref.forward_trim == 0.0
    with pytest.raises(ConfigError, match="forward_integral_gain_per_s"):
        ReferenceConfig(forward_integral_gain_per_s=-1.0)
