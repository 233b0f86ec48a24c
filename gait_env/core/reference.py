"""Commands and the body reference the MPC tracks.

The command is a body-frame forward and lateral speed and a yaw rate. The
reference starts at the measured state and ramps to the command with bounded
accelerations; its desired position integrates the reference velocity and is
kept within ``max_position_error_m`` of the measured one, so that a push or a
slip does not wind up a large position error. Its speed likewise stays within
``max_speed_error_m_s`` of the measured speed: a reference that ramps on while the
robot cannot follow makes the MPC push ever harder for a speed it cannot reach,
and enters the next gait at a speed the robot does not have.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gait_env.config_loader import check_fields
from gait_env.core.mpc import STATE_DIM
from gait_env.core.spatial import GRAVITY_M_S2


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
        max_speed_error_m_s: the reference's forward and lateral speeds (yaw frame) stay within
            this of the measured ones, m/s (100: in effect no limit).
    """

    max_accel_m_s2: float = 2.0
    max_yaw_accel_rad_s2: float = 4.0
    max_position_error_m: float = 0.1
    max_speed_error_m_s: float = 0.3

    def __post_init__(self) -> None:
        check_fields(
            self,
            max_accel_m_s2=(0.01, 100.0),
            max_yaw_accel_rad_s2=(0.01, 100.0),
            max_position_error_m=(0.0, 10.0),
            max_speed_error_m_s=(0.0, 100.0),
        )


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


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
        self.yaw_rate = 0.0
        self.yaw = 0.0
        self.pos_xy = np.zeros(2)

    def reset(self, pos_world: np.ndarray, yaw: float, vel_body_xy: np.ndarray, yaw_rate: float) -> None:
        """Start the reference at the measured state."""
        self.pos_xy = np.array(pos_world[:2], dtype=float)
        self.yaw = float(yaw)
        self.vel_body = np.array(vel_body_xy[:2], dtype=float)
        self.yaw_rate = float(yaw_rate)

    def copy(self) -> BodyReference:
        """An independent copy (the config is frozen and shared): a deepcopy's result, cheaply."""
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        other.vel_body, other.pos_xy = self.vel_body.copy(), self.pos_xy.copy()
        return other

    def unwrap_yaw(self, measured_yaw: float) -> float:
        """The measured yaw on the branch nearest the reference yaw (the MPC needs no jumps)."""
        return self.yaw + float(wrap_angle(measured_yaw - self.yaw))

    def update(
        self, dt_s: float, command: Command, measured_pos_world: np.ndarray, measured_vel_world: np.ndarray
    ) -> None:
        """Ramp toward ``command`` and integrate the desired pose over ``dt_s``.

        Args:
            dt_s: time step, s.
            command: the velocity command to ramp to.
            measured_pos_world: (3,) measured body position, world frame, m.
            measured_vel_world: (3,) measured body velocity, world frame, m/s.
        """
        target = np.array([command.vx, command.vy])
        step = self.config.max_accel_m_s2 * dt_s
        self.vel_body += np.clip(target - self.vel_body, -step, step)
        # The measured velocity in the reference's yaw frame, where vel_body lives.
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        vx, vy = float(measured_vel_world[0]), float(measured_vel_world[1])
        measured_vel = np.array([c * vx + s * vy, -s * vx + c * vy])
        band = self.config.max_speed_error_m_s
        self.vel_body = measured_vel + np.clip(self.vel_body - measured_vel, -band, band)
        yaw_step = self.config.max_yaw_accel_rad_s2 * dt_s
        self.yaw_rate += float(np.clip(command.yaw_rate - self.yaw_rate, -yaw_step, yaw_step))
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        self.pos_xy += dt_s * np.array(
            [c * self.vel_body[0] - s * self.vel_body[1], s * self.vel_body[0] + c * self.vel_body[1]]
        )
        self.yaw += self.yaw_rate * dt_s
        limit = self.config.max_position_error_m
        measured = np.asarray(measured_pos_world[:2])
        self.pos_xy = measured + np.clip(self.pos_xy - measured, -limit, limit)

    def vel_world(self) -> np.ndarray:
        """(3,) reference velocity now, world frame, m/s."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        vx, vy = self.vel_body
        return np.array([c * vx - s * vy, s * vx + c * vy, 0.0])

    def trajectory(self, horizon: int, dt_s: float) -> np.ndarray:
        """(horizon, 13) reference states x_1 .. x_h (roll = pitch = 0, height nominal)."""
        k = np.arange(1, horizon + 1) * dt_s
        yaw = self.yaw + self.yaw_rate * k
        c, s = np.cos(yaw), np.sin(yaw)
        vx, vy = self.vel_body
        vel_x, vel_y = c * vx - s * vy, s * vx + c * vy
        ref = np.zeros((horizon, STATE_DIM))
        ref[:, 2] = yaw
        # Position: integrate the (rotating) velocity with the same Euler rule as the MPC.
        ref[:, 3] = (
            self.pos_xy[0]
            + np.cumsum(np.concatenate([[np.cos(self.yaw) * vx - np.sin(self.yaw) * vy], vel_x[:-1]])) * dt_s
        )
        ref[:, 4] = (
            self.pos_xy[1]
            + np.cumsum(np.concatenate([[np.sin(self.yaw) * vx + np.cos(self.yaw) * vy], vel_y[:-1]])) * dt_s
        )
        ref[:, 5] = self.nominal_height_m
        ref[:, 8] = self.yaw_rate
        ref[:, 9] = vel_x
        ref[:, 10] = vel_y
        ref[:, 12] = -GRAVITY_M_S2
        return ref
