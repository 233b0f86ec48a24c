"""Footstep planner (the paper's eq. 1 to 4, after Kim et al. 2019).

    r_i = p_shoulder,i + p_symmetry + p_centrifugal                          (1)
    p_shoulder,i = p + R_z(psi) l_i        (the hip, where it will be at touchdown)  (2)
    p_symmetry = (t_stance / 2) v + k (v - v_cmd)           (Raibert heuristic)  (3)
    p_centrifugal = 1/2 (h / g) v x w_cmd                                     (4)

All vectors are in the world frame, m and m/s. The symmetry and centrifugal
terms are clipped to a reachable range around the hip.

l_i is the hip's *stance point*, as in Cheetah-Software: the ab/ad joint moved
outward by the hip link (``lateral_offset_m``, 0.062 m), where the foot stands in the
home pose. Stepping under the ab/ad joint itself makes the stance 0.10 m wide instead
of 0.22 m: a trot at 1 m/s turning at 1 rad/s then rolled 5.8 degrees and drifted
outward at 0.12 m/s; with the offset, 1.6 degrees and 0.02 m/s (8 s runs).
Cheetah-Software also rotates the hip on by half the stance's yaw; that changed
nothing measurable here, so it is left out.

Eq. 4 is used as Cheetah-Software computes it, with h / g. The paper prints
sqrt(h / g), which is not a length (s m/s^2 = m/s): with it the offset is six
times larger at h = 0.29 m and a 0.5 m/s trot turning at 1 rad/s falls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gait_env.config_loader import check_range
from gait_env.core.spatial import GRAVITY_M_S2


@dataclass(frozen=True)
class FootstepConfig:
    """Settings of the footstep planner.

    Attributes:
        raibert_gain: k of eq. 3, s.
        max_offset_m: the horizontal offset of a foothold from its hip is clipped to +- this, m.
        use_centrifugal: include eq. 4.
        centrifugal_gain: the factor of eq. 4's (h / g) v x w, 1/2 in the paper and
            Cheetah-Software (see :data:`CENTRIFUGAL_GAIN`).
        lateral_offset_m: the stance point of each leg lies this far outward of its ab/ad
            joint, m (the hip link; the home pose's feet).
    """

    raibert_gain: float = 0.03
    max_offset_m: float = 0.2
    use_centrifugal: bool = True
    lateral_offset_m: float = 0.062
    centrifugal_gain: float = 0.5

    def __post_init__(self) -> None:
        check_range("raibert_gain", self.raibert_gain, 0.0, 1.0)
        check_range("max_offset_m", self.max_offset_m, 0.0, 0.4)
        check_range("lateral_offset_m", self.lateral_offset_m, 0.0, 0.2)
        check_range("centrifugal_gain", self.centrifugal_gain, 0.0, 2.0)


def centrifugal_setting(config: FootstepConfig) -> float:
    """The factor of eq. 4 as :func:`gait_env.core.kernels.plan_kernels.footholds` takes it (0.0: off)."""
    return config.centrifugal_gain if config.use_centrifugal else 0.0


def plan_footholds(
    hip_pos_body: np.ndarray,
    base_pos_world: np.ndarray,
    yaw: float,
    base_vel_world: np.ndarray,
    vel_cmd_world: np.ndarray,
    yaw_rate_cmd: float,
    time_to_touchdown_s: np.ndarray,
    stance_duration_s: np.ndarray,
    ground_height_m: float,
    config: FootstepConfig,
) -> np.ndarray:
    """Planned touchdown point of each foot, world frame, m: shape (4, 3).

    Args:
        hip_pos_body: (4, 3) hip (ab/ad joint) positions in the body frame, m; the stance
            points lie ``config.lateral_offset_m`` outward of them.
        base_pos_world: (3,) body position now, m.
        yaw: body yaw now, rad.
        base_vel_world: (3,) body velocity now, m/s.
        vel_cmd_world: (3,) commanded body velocity, m/s.
        yaw_rate_cmd: commanded yaw rate, rad/s.
        time_to_touchdown_s: (4,) time until each foot lands, s (0 for a foot in stance).
        stance_duration_s: (4,) stance time of each foot's coming stance, s.
        ground_height_m: z of the footholds (the foot-centre height on flat ground), m.
        config: planner settings.
    """
    time_to_touchdown_s = np.where(np.isfinite(time_to_touchdown_s), time_to_touchdown_s, 0.0)
    vel_xy = np.array([base_vel_world[0], base_vel_world[1], 0.0])
    cmd_xy = np.array([vel_cmd_world[0], vel_cmd_world[1], 0.0])
    # Where each hip's stance point will be at touchdown, the body moving and turning with
    # the command (eq. 2).
    yaw_td = yaw + yaw_rate_cmd * time_to_touchdown_s  # (4,)
    c, s = np.cos(yaw_td), np.sin(yaw_td)
    hips = np.array(hip_pos_body, dtype=float)
    hips[:, 1] += np.sign(hips[:, 1]) * config.lateral_offset_m
    hip_world = np.empty_like(hips)
    hip_world[:, 0] = c * hips[:, 0] - s * hips[:, 1]
    hip_world[:, 1] = s * hips[:, 0] + c * hips[:, 1]
    hip_world[:, 2] = hips[:, 2]
    hip_world += base_pos_world + time_to_touchdown_s[:, None] * cmd_xy
    # Raibert symmetry term (eq. 3) and centrifugal term (eq. 4).
    offset = 0.5 * stance_duration_s[:, None] * vel_xy + config.raibert_gain * (vel_xy - cmd_xy)
    if config.use_centrifugal:
        height = max(float(base_pos_world[2]), 0.05)
        # np.cross(vel_xy, (0, 0, yaw_rate_cmd)) written out (np.cross is slow on 3-vectors):
        # the same products and differences as numpy's, so the same bits.
        vx, vy, r = vel_xy[0], vel_xy[1], yaw_rate_cmd
        turn = np.array([vy * r - 0.0 * 0.0, 0.0 * 0.0 - vx * r, vx * 0.0 - vy * 0.0])
        offset += config.centrifugal_gain * (height / GRAVITY_M_S2) * turn
    footholds = hip_world + np.clip(offset, -config.max_offset_m, config.max_offset_m)
    footholds[:, 2] = ground_height_m
    return footholds
