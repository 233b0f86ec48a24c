"""Commands and the body reference the MPC tracks.

The command is a body-frame forward and lateral speed and a yaw rate. The
reference starts at the measured state and ramps to the command with bounded
accelerations; its desired position integrates the reference velocity and is
kept within ``max_position_error_m`` of the measured one, so that a push or a
slip does not wind up a large position error. Its speed likewise runs at most
``max_speed_error_m_s`` ahead of the measured speed: a reference that ramps on while
the robot cannot follow makes the MPC push ever harder for a speed it cannot reach.
Slowing down is not held back: a reference held near a robot that brakes slowly kept
it fast, and a gallop-to-trot switch fell.

**The ramp over the horizon.** With ``ramp_over_horizon`` (on by default) the reference's
velocity over the MPC horizon goes on ramping toward the command at ``max_accel_m_s2``, from
the speed the band allows now, instead of holding that speed for the whole horizon: the MPC plans
the acceleration the ramp asks for, not only the band's step. A bound commanded from a stand to
3 m/s turning at 0.75 rad/s was at 1.14 m/s after 1 s and 2.00 after 1.5 s with a flat horizon,
1.70 and 2.71 with the ramp; the horizon's end runs at most ``max_accel_m_s2`` x the horizon
(0.52 m/s over 0.26 s) ahead of the band, so a robot that cannot follow is not pushed ever harder.

**Forward integral action.** The lumped model also leaves a steady forward speed deficit (the
gallop at 3.5 m/s turning at 0.75 rad/s held 0.09 m/s under its command). With a forward
integral gain (``forward_integral_gain_per_s``, one for every gait, each gait and mirror image
its own trim) the reference integrates the measured forward speed's error against its own and
hands the MPC a forward speed raised by that integral (at most ``forward_trim_max_m_s``,
moving at most ``forward_trim_rate_m_s2``, with the lateral trim's anti-windup). It
integrates only once the ramp has reached the command: during a ramp the error is the band's,
not a bias. The env's tracking cost is measured against the untrimmed reference.

**Lateral integral action.** A gait may carry a steady sideways speed error the MPC's lumped
model does not explain (the trot at 2.5 m/s turning with a lateral command slid outward at
0.4 m/s). With a lateral integral gain (the gait's ``lateral_integral_gain_per_s``, or the
reference's own), the reference integrates the measured lateral speed's error against it and
hands the MPC a lateral speed lowered by that integral (the *trim*, yaw frame, at most
``lateral_trim_max_m_s``): offset-free tracking of the lateral speed. Each gait (and
mirror image) keeps its own trim, since each has its own bias; a gait without a gain uses
none. The trim the MPC is handed moves toward the gait's at most ``lateral_trim_rate_m_s2``
fast, so that a gait switch does not step the MPC's lateral speed (stepped, argmin's phase
fell in the switch table's gallop to trot turning left). The trim changes what the MPC tracks
(:meth:`BodyReference.trajectory`), not the reference the env's tracking cost is measured
against (``trajectory(..., trimmed=False)``). The switch candidates' predicted costs (eq. 16)
are taken against the trimmed reference, the one the MPC tracks, on a copy that integrates the
trim of the gait in force (after a switch the MPC's trim differs from it by at most one rate
step, 0.008 m/s); the footstep planner uses the untrimmed reference velocity.

**Roll and pitch compensation** (as Cheetah-Software's ConvexMPCLocomotion does it). The bound
rides nose down on average (mean pitch 5.4 degrees at 2.5 m/s straight; peak 25 to 27 turning
at 0.75 rad/s), and the fast trot turning rolls outward (9.4 to 9.8 degrees on average at
2.5 m/s and 0.75 rad/s against 0.4 m/s outward): the MPC's lumped model does not explain the
legs' moments. With an attitude integral gain (the gait's ``roll_integral_gain_per_s`` and
``pitch_integral_gain_per_s``, or the reference's own), the reference integrates the measured
roll and pitch against the MPC's references of 0 and hands the MPC references of minus those
integrals (the *attitude trims*, at most ``attitude_trim_max_rad``), so the attitude
averages level. They integrate only while the measured forward speed (yaw frame, either way)
exceeds ``attitude_trim_min_speed_m_s``, and hold their value below it (Cheetah-Software
gates its pitch term so, and fades the term with the speed; here a gait slowed to a stand keeps
its trims, at most a few degrees). Each gait keeps its own, the trims handed to the MPC move
toward them at most ``attitude_trim_rate_rad_s`` fast, and they integrate only once the MPC's
have caught up, as the lateral trim does. The candidates' copy integrates the gait in force, as
for the lateral trim: after a switch the MPC's attitude trims differ from the copy's by at most
one rate step (0.013 rad). The env's tracking cost is measured against a level trunk
(``trajectory(..., trimmed=False)``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from gait_env.config_loader import check_fields
from gait_env.core.mpc.convex_mpc import STATE_DIM
from gait_env.core.settings import own_or_default

# The defaults of the trims' limits, rates and speed gate (ReferenceConfig's fields; the reasons
# are in docs/controller.md, one section per setting, gait_env.core.settings).
# The lateral trim's largest magnitude, m/s: the size of a bias worth cancelling (the trot's
# 0.4 m/s slide above needed 0.2 to 0.3), not of a command.
LATERAL_TRIM_MAX_M_S = 0.3
# How fast the trim handed to the MPC may change, m/s per s: the integral's own pace on a bias of
# 0.3 m/s at a gain of 1/s, far below a step at a gait switch. While the MPC's trim slews (after
# a switch, or behind a faster-growing integral) the gait's own trim does not integrate: the
# error then is the switch's transient, not the gait's bias (anti-windup).
LATERAL_TRIM_RATE_M_S2 = 0.3
# The forward trim's largest magnitude and rate: the lateral trim's (a bias of up to 0.1 m/s is
# what the gallop needs).
FORWARD_TRIM_MAX_M_S = LATERAL_TRIM_MAX_M_S
FORWARD_TRIM_RATE_M_S2 = LATERAL_TRIM_RATE_M_S2
# An attitude trim's largest magnitude, rad (11.5 degrees): about twice the mean tilts it
# cancels (5 to 8 degrees); Cheetah-Software clamps its integral at 0.25 rad s/m x v.
ATTITUDE_TRIM_MAX_RAD = 0.2
# How fast an attitude trim handed to the MPC may change, rad/s: the bound's pitch trim of
# 0.09 rad reaches 0 in 0.2 s after a switch to a gait without one, instead of stepping.
ATTITUDE_TRIM_RATE_RAD_S = 0.5
# The attitude trims integrate only above this measured forward speed, m/s (Cheetah-Software's).
ATTITUDE_TRIM_MIN_SPEED_M_S = 0.2


@dataclass(frozen=True)
class Command:
    """A velocity command.

    Attributes:
        vx: forward speed, body (yaw) frame, m/s.
        vy: lateral speed, body (yaw) frame, m/s (positive to the left).
        yaw_rate: rad/s (positive counter-clockwise seen from above).
    """

    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0


@dataclass(frozen=True)
class ReferenceConfig:
    """Settings of the body reference.

    Attributes:
        max_accel_m_s2: largest change of the reference speed, m/s^2.
        max_yaw_accel_rad_s2: largest change of the reference yaw rate, rad/s^2.
        max_position_error_m: the desired xy position stays within this of the measured one, m.
        max_speed_error_m_s: the reference's forward and lateral speeds (yaw frame) are at most
            this larger in magnitude than the measured ones, m/s (100: in effect no limit).
        lateral_integral_gain_per_s: the lateral integral action's gain, 1/s (0: off; a gait's
            ``lateral_integral_gain_per_s`` overrides it while the gait is in force).
        roll_integral_gain_per_s, pitch_integral_gain_per_s: the attitude compensation's gains,
            1/s (0: off; a gait's own override them while the gait is in force).
        ramp_over_horizon: the reference velocity over the horizon goes on ramping toward the
            command at ``max_accel_m_s2`` (False: it holds the speed of now).
        forward_integral_gain_per_s: the forward integral action's gain, every gait's, 1/s (0: off).
        lateral_trim_max_m_s, forward_trim_max_m_s: the lateral and forward trims' largest
            magnitudes, m/s (:data:`LATERAL_TRIM_MAX_M_S`, :data:`FORWARD_TRIM_MAX_M_S`).
        lateral_trim_rate_m_s2, forward_trim_rate_m_s2: how fast the lateral and forward trims
            handed to the MPC may move, m/s^2 (:data:`LATERAL_TRIM_RATE_M_S2`,
            :data:`FORWARD_TRIM_RATE_M_S2`).
        attitude_trim_max_rad: the roll and pitch trims' largest magnitude, rad
            (:data:`ATTITUDE_TRIM_MAX_RAD`).
        attitude_trim_rate_rad_s: how fast the attitude trims handed to the MPC may move, rad/s
            (:data:`ATTITUDE_TRIM_RATE_RAD_S`).
        attitude_trim_min_speed_m_s: the attitude trims integrate only while the measured
            forward speed (yaw frame, either way) exceeds this, m/s
            (:data:`ATTITUDE_TRIM_MIN_SPEED_M_S`).
    """

    max_accel_m_s2: float = 2.0
    max_yaw_accel_rad_s2: float = 4.0
    max_position_error_m: float = 0.1
    max_speed_error_m_s: float = 0.3
    lateral_integral_gain_per_s: float = 0.0
    roll_integral_gain_per_s: float = 0.0
    pitch_integral_gain_per_s: float = 0.0
    ramp_over_horizon: bool = True
    forward_integral_gain_per_s: float = 1.0
    lateral_trim_max_m_s: float = LATERAL_TRIM_MAX_M_S
    lateral_trim_rate_m_s2: float = LATERAL_TRIM_RATE_M_S2
    forward_trim_max_m_s: float = FORWARD_TRIM_MAX_M_S
    forward_trim_rate_m_s2: float = FORWARD_TRIM_RATE_M_S2
    attitude_trim_max_rad: float = ATTITUDE_TRIM_MAX_RAD
    attitude_trim_rate_rad_s: float = ATTITUDE_TRIM_RATE_RAD_S
    attitude_trim_min_speed_m_s: float = ATTITUDE_TRIM_MIN_SPEED_M_S

    def __post_init__(self) -> None:
        check_fields(
            self,
            max_accel_m_s2=(0.01, 100.0),
            max_yaw_accel_rad_s2=(0.01, 100.0),
            max_position_error_m=(0.0, 10.0),
            max_speed_error_m_s=(0.0, 100.0),
            lateral_integral_gain_per_s=(0.0, 100.0),
            roll_integral_gain_per_s=(0.0, 100.0),
            pitch_integral_gain_per_s=(0.0, 100.0),
            forward_integral_gain_per_s=(0.0, 100.0),
            lateral_trim_max_m_s=(0.0, 10.0),
            lateral_trim_rate_m_s2=(0.0, 100.0),
            forward_trim_max_m_s=(0.0, 10.0),
            forward_trim_rate_m_s2=(0.0, 100.0),
            attitude_trim_max_rad=(0.0, 1.0),
            attitude_trim_rate_rad_s=(0.0, 100.0),
            attitude_trim_min_speed_m_s=(0.0, 10.0),
        )


@functools.cache
def _plan_kernels() -> ModuleType:
    """:mod:`gait_env.core.kernels.plan_kernels`, imported at the first trajectory (the settings here stay
    importable without numba's start-up) and kept: a ``from ... import`` inside
    :meth:`BodyReference.trajectory` would be paid at every call."""
    from gait_env.core.kernels import plan_kernels

    return plan_kernels


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def _ahead_at_most(reference: float, measured: float, band: float) -> float:
    """``reference`` (a speed, m/s), its magnitude cut to at most ``band`` more than ``measured``'s."""
    limit = abs(measured) + band
    return min(max(reference, -limit), limit)


class _Trim:
    """One integral trim: each gait's own (by key), and the one handed to the MPC.

    Args:
        limit: the largest magnitude of a gait's trim.
        rate_per_s: how fast the handed trim may move toward the gait's, per s.
    """

    def __init__(self, limit: float, rate_per_s: float) -> None:
        self.limit = limit
        self.rate_per_s = rate_per_s
        self.handed = 0.0
        self.own: dict[object, float] = {}

    def copy(self) -> _Trim:
        other = object.__new__(_Trim)
        other.__dict__.update(self.__dict__)
        other.own = dict(self.own)
        return other

    def update(self, key: object, gain_per_s: float, dt_s: float, error: float | None) -> None:
        """Integrate ``key``'s trim by ``gain_per_s x dt_s x error`` (None: hold it) while the
        handed trim is within one rate step of it (anti-windup), then move the handed trim
        toward it by at most one rate step. A gait without a gain has no trim (0)."""
        step = self.rate_per_s * dt_s
        target = 0.0
        if gain_per_s > 0.0:
            target = self.own.get(key, 0.0)
            if error is not None and abs(target - self.handed) <= step:
                target += gain_per_s * dt_s * error
                target = min(max(target, -self.limit), self.limit)
                self.own[key] = target
        self.handed += min(max(target - self.handed, -step), step)


class BodyReference:
    """The reference trajectory of the lumped body over the MPC horizon.

    Args:
        nominal_height_m: body height to hold, m.
        config: ramp limits.
    """

    def __init__(self, nominal_height_m: float, config: ReferenceConfig) -> None:
        self.nominal_height_m = nominal_height_m
        self.config = config
        self.vel_body = np.zeros(2)
        self.target_body = (0.0, 0.0)  # the command's (vx, vy) the ramp goes to, yaw frame, m/s
        self.yaw_rate = 0.0
        self.yaw = 0.0
        self.pos_xy = np.zeros(2)
        self.trim_key: object = None  # whose trims integrate (the gait in force)
        self.lateral_gain_per_s = config.lateral_integral_gain_per_s
        self.roll_gain_per_s = config.roll_integral_gain_per_s
        self.pitch_gain_per_s = config.pitch_integral_gain_per_s
        self._clear_trims()

    def _clear_trims(self) -> None:
        cfg = self.config
        self._lateral = _Trim(cfg.lateral_trim_max_m_s, cfg.lateral_trim_rate_m_s2)
        self._forward = _Trim(cfg.forward_trim_max_m_s, cfg.forward_trim_rate_m_s2)
        self._roll = _Trim(cfg.attitude_trim_max_rad, cfg.attitude_trim_rate_rad_s)
        self._pitch = _Trim(cfg.attitude_trim_max_rad, cfg.attitude_trim_rate_rad_s)

    @property
    def lateral_trim(self) -> float:
        """The lateral trim handed to the MPC, m/s, yaw frame: it tracks ``vel_body[1]`` less this."""
        return self._lateral.handed

    @property
    def forward_trim(self) -> float:
        """The forward trim handed to the MPC, m/s, yaw frame: it tracks ``vel_body[0]`` less this
        (negative while the robot runs short of its reference)."""
        return self._forward.handed

    @property
    def roll_trim(self) -> float:
        """The roll reference handed to the MPC, rad (positive left side up, as the MPC's roll)."""
        return self._roll.handed

    @property
    def pitch_trim(self) -> float:
        """The pitch reference handed to the MPC, rad (positive nose down, as the MPC's pitch)."""
        return self._pitch.handed

    def reset(self, pos_world: np.ndarray, yaw: float, vel_body_xy: np.ndarray, yaw_rate: float) -> None:
        """Start the reference at the measured state."""
        self.pos_xy = np.array(pos_world[:2], dtype=float)
        self.yaw = float(yaw)
        self.vel_body = np.array(vel_body_xy[:2], dtype=float)
        self.target_body = (float(self.vel_body[0]), float(self.vel_body[1]))
        self.yaw_rate = float(yaw_rate)
        self._clear_trims()

    def gait_lateral_trim(self, key: object) -> float:
        """``key``'s own integrated lateral trim, m/s (0 before it integrated)."""
        return self._lateral.own.get(key, 0.0)

    def gait_forward_trim(self, key: object) -> float:
        """``key``'s own integrated forward trim, m/s (0 before it integrated)."""
        return self._forward.own.get(key, 0.0)

    def gait_attitude_trim(self, key: object) -> tuple[float, float]:
        """``key``'s own integrated roll and pitch trims, rad (0 before they integrated)."""
        return self._roll.own.get(key, 0.0), self._pitch.own.get(key, 0.0)

    def set_trim_gains(
        self,
        key: object,
        lateral_gain_per_s: float | None,
        roll_gain_per_s: float | None,
        pitch_gain_per_s: float | None,
    ) -> None:
        """Integrate ``key``'s trims (a gait's) with these gains, 1/s, from the next update on
        (0: no trim). The controller hands a gait's resolved gains and ``trim_key``
        (:func:`gait_env.core.settings.resolve`); None keeps the reference's own gain."""
        cfg = self.config
        self.trim_key = key
        self.lateral_gain_per_s = own_or_default(lateral_gain_per_s, cfg.lateral_integral_gain_per_s)
        self.roll_gain_per_s = own_or_default(roll_gain_per_s, cfg.roll_integral_gain_per_s)
        self.pitch_gain_per_s = own_or_default(pitch_gain_per_s, cfg.pitch_integral_gain_per_s)

    def copy(self) -> BodyReference:
        """An independent copy (the config is frozen and shared): a deepcopy's result, cheaply."""
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        other.vel_body, other.pos_xy = self.vel_body.copy(), self.pos_xy.copy()
        other._lateral = self._lateral.copy()
        other._forward = self._forward.copy()
        other._roll, other._pitch = self._roll.copy(), self._pitch.copy()
        return other

    def unwrap_yaw(self, measured_yaw: float) -> float:
        """The measured yaw on the branch nearest the reference yaw (the MPC needs no jumps)."""
        # wrap_angle in float arithmetic (Python's % on floats is numpy's np.mod, bit for bit).
        return self.yaw + ((float(measured_yaw) - self.yaw + math.pi) % (2.0 * math.pi) - math.pi)

    def update(
        self,
        dt_s: float,
        command: Command,
        measured_pos_world: np.ndarray,
        measured_vel_world: np.ndarray,
        measured_roll_pitch_rad: tuple[float, float] | None = None,
    ) -> None:
        """Ramp toward ``command``, integrate the desired pose over ``dt_s``, and the trims.

        Scalar arithmetic, op for op what the (2,)-vector form did (np.clip is min(max)):
        on 2-vectors numpy's per-call overhead is most of the cost.

        Args:
            dt_s: time step, s.
            command: the velocity command to ramp to.
            measured_pos_world: (3,) measured body position, world frame, m.
            measured_vel_world: (3,) measured body velocity, world frame, m/s.
            measured_roll_pitch_rad: the trunk's measured roll and pitch, rad (the MPC's signs);
                None: the attitude trims do not integrate.
        """
        cfg = self.config
        vx, vy = self.vel_body.tolist()
        step = cfg.max_accel_m_s2 * dt_s
        self.target_body = (command.vx, command.vy)
        vx += min(max(command.vx - vx, -step), step)
        vy += min(max(command.vy - vy, -step), step)
        # The measured velocity in the reference's yaw frame, where vel_body lives.
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        mx, my = float(measured_vel_world[0]), float(measured_vel_world[1])
        measured_x, measured_y = c * mx + s * my, -s * mx + c * my
        ramp_done = vx == command.vx  # before the band: a band-cut speed still counts as a bias
        vx = _ahead_at_most(vx, measured_x, cfg.max_speed_error_m_s)
        vy = _ahead_at_most(vy, measured_y, cfg.max_speed_error_m_s)
        self._lateral.update(self.trim_key, self.lateral_gain_per_s, dt_s, measured_y - vy)
        forward_error = measured_x - vx if ramp_done else None
        self._forward.update(self.trim_key, cfg.forward_integral_gain_per_s, dt_s, forward_error)
        roll_error = pitch_error = None
        if measured_roll_pitch_rad is not None and abs(measured_x) > cfg.attitude_trim_min_speed_m_s:
            roll_error, pitch_error = -float(measured_roll_pitch_rad[0]), -float(measured_roll_pitch_rad[1])
        self._roll.update(self.trim_key, self.roll_gain_per_s, dt_s, roll_error)
        self._pitch.update(self.trim_key, self.pitch_gain_per_s, dt_s, pitch_error)
        yaw_step = cfg.max_yaw_accel_rad_s2 * dt_s
        self.yaw_rate += min(max(command.yaw_rate - self.yaw_rate, -yaw_step), yaw_step)
        px, py = self.pos_xy.tolist()
        px += dt_s * (c * vx - s * vy)
        py += dt_s * (s * vx + c * vy)
        self.yaw += self.yaw_rate * dt_s
        limit = cfg.max_position_error_m
        mx, my = float(measured_pos_world[0]), float(measured_pos_world[1])
        self.vel_body = np.array([vx, vy])
        self.pos_xy = np.array([mx + min(max(px - mx, -limit), limit), my + min(max(py - my, -limit), limit)])

    def vel_world(self) -> np.ndarray:
        """(3,) reference velocity now, world frame, m/s."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        vx, vy = self.vel_body.tolist()
        return np.array([c * vx - s * vy, s * vx + c * vy, 0.0])

    def trajectory(self, horizon: int, dt_s: float, trimmed: bool = True) -> np.ndarray:
        """(horizon, 13) reference states x_1 .. x_h (height nominal): the MPC's, with the
        lateral and forward trims taken off the speeds and the attitude trims as the roll and
        pitch (``trimmed=False``: without the trims, roll and pitch 0). With
        ``ramp_over_horizon`` step k's speed is the speed of now moved toward the command (less
        the trims) by at most ``max_accel_m_s2 x k x dt_s``.

        Compiled (:func:`gait_env.core.kernels.plan_kernels.reference_states`), each op the one the
        (h,)-vector form did (``arange * dt``, the sequential cumsum of the positions): on 10
        entries numpy's per-call overhead is most of the cost.
        """
        vx, vy = self.vel_body.tolist()
        tx, ty = self.target_body
        if trimmed:
            vx -= self._forward.handed
            vy -= self.lateral_trim
            tx -= self._forward.handed
            ty -= self.lateral_trim
        px, py = self.pos_xy.tolist()
        ref = np.empty((horizon, STATE_DIM))
        accel_step = self.config.max_accel_m_s2 * dt_s if self.config.ramp_over_horizon else 0.0
        _plan_kernels().reference_states(
            self.yaw, self.yaw_rate, vx, vy, px, py, self.nominal_height_m, dt_s, ref, tx, ty, accel_step
        )
        if trimmed:
            if self._roll.handed != 0.0:
                ref[:, 0] = self._roll.handed
            if self._pitch.handed != 0.0:
                ref[:, 1] = self._pitch.handed
        return ref
