"""Physical constants and small rotations shared by the core (world frame z up)."""

from __future__ import annotations

import numpy as np

GRAVITY_M_S2 = 9.81


def skew(v: np.ndarray) -> np.ndarray:
    """(3, 3) cross-product matrix [v]_x."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_z(yaw: float) -> np.ndarray:
    """(3, 3) rotation about z by ``yaw`` rad (body to world for a yawed body)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
