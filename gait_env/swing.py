"""Swing-foot trajectories from lift-off to the planned foothold.

The foot moves along ``start + b(s) (end - start)`` with the cubic Bezier blend
b(s) = s^2 (3 - 2 s) (zero velocity at both ends), and rises by a smooth bump
``apex * 64 s^3 (1 - s)^3`` that peaks at mid-swing with zero velocity at lift-off
and touchdown. Vectorized over legs: positions (n, 3), world frame, m; progress
s in [0, 1]; durations in s.
"""

from __future__ import annotations

import numpy as np


def swing_reference(
    start: np.ndarray,
    end: np.ndarray,
    apex_height_m: float,
    progress: np.ndarray,
    duration_s: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Desired foot position and velocity, each (n, 3), world frame, m and m/s.

    Args:
        start: (n, 3) lift-off positions. end: (n, 3) footholds.
        apex_height_m: rise above the straight line at mid-swing, m.
        progress: (n,) fraction of swing done. duration_s: (n,) swing duration, s.
    """
    s = np.minimum(np.maximum(progress, 0.0), 1.0)[:, None]
    rate = 1.0 / np.maximum(duration_s, 1e-3)[:, None]
    one_minus = 1.0 - s
    delta = end - start
    pos = start + (s * s * (3.0 - 2.0 * s)) * delta
    vel = (6.0 * s * one_minus * rate) * delta
    cubic = s * one_minus
    pos[:, 2] += apex_height_m * 64.0 * (cubic * cubic * cubic)[:, 0]
    vel[:, 2] += apex_height_m * 192.0 * (cubic * cubic * (1.0 - 2.0 * s) * rate)[:, 0]
    return pos, vel
