"""Swing-foot trajectories from lift-off to the planned foothold (after Cheetah-Software).

Height: up to ``max(z_start, z_end) + apex`` over the first half of the swing and
down to the foothold over the second, each half the cubic Bezier blend
b(u) = u^2 (3 - 2 u) (zero velocity at lift-off, apex and touchdown).
Horizontally the foot moves with the same blend, over the part of the swing after
``LIFT_FRACTION`` only: it rises before it travels, so it does not scuff the
ground at lift-off.

Vectorized over legs: positions (n, 3), world frame, m; progress s in [0, 1];
durations in s.
"""

from __future__ import annotations

import numpy as np

# Fraction of the swing, at lift-off, during which the foot moves only vertically.
LIFT_FRACTION = 0.1


def _blend(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """b(u) = u^2 (3 - 2 u) and its first and second derivatives, for u in [0, 1]."""
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u), 6.0 - 12.0 * u


def swing_reference(
    start: np.ndarray,
    end: np.ndarray,
    apex_height_m: float,
    progress: np.ndarray,
    duration_s: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired foot position, velocity and acceleration, each (n, 3), world frame (m, m/s, m/s^2).

    Args:
        start: (n, 3) lift-off positions. end: (n, 3) footholds.
        apex_height_m: rise above the higher of lift-off and foothold at mid-swing, m.
        progress: (n,) fraction of swing done. duration_s: (n,) swing duration, s.
    """
    s = np.minimum(np.maximum(progress, 0.0), 1.0)
    rate = 1.0 / np.maximum(duration_s, 1e-3)
    delta = end - start
    # Horizontal: the blend over [LIFT_FRACTION, 1].
    stretch = 1.0 / (1.0 - LIFT_FRACTION)
    u = np.minimum(np.maximum((s - LIFT_FRACTION) * stretch, 0.0), 1.0)
    b, db, ddb = _blend(u)
    ddb = np.where(s > LIFT_FRACTION, ddb, 0.0)
    speed = stretch * rate
    pos = start + b[:, None] * delta
    vel = (db * speed)[:, None] * delta
    acc = (ddb * speed * speed)[:, None] * delta
    # Vertical: up over the first half, down over the second.
    apex = np.maximum(start[:, 2], end[:, 2]) + apex_height_m
    rising = s < 0.5
    h, dh, ddh = _blend(np.where(rising, 2.0 * s, 2.0 * s - 1.0))
    z_from = np.where(rising, start[:, 2], apex)
    rise = np.where(rising, apex - start[:, 2], end[:, 2] - apex)
    pos[:, 2] = z_from + h * rise
    vel[:, 2] = dh * rise * 2.0 * rate
    acc[:, 2] = ddh * rise * 4.0 * rate * rate
    return pos, vel, acc
