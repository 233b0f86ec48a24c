"""Swing-foot trajectories from lift-off to the planned foothold (after Cheetah-Software).

Height: up to ``max(z_start, z_end) + apex`` over the first half of the swing and
down to the foothold over the second, each half the cubic Bezier blend
b(u) = u^2 (3 - 2 u) (zero velocity at lift-off, apex and touchdown).
Horizontally the foot moves with the same blend, over the part of the swing after
``LIFT_FRACTION`` only: it rises before it travels, so it does not scuff the
ground at lift-off.

Positions are world frame, m; progress s in [0, 1]; durations in s. The arithmetic
is scalar, one leg at a time: with at most four legs, numpy's per-call overhead
made the vectorized form four times slower, and this runs 500 times a simulated
second. The controller's tick runs :func:`swing_point` compiled by numba
(:mod:`gait_env.core.kernels.leg_kernels`), so it must stay in the subset numba compiles (floats,
tuples, min and max).
"""

from __future__ import annotations

import numpy as np

# Fraction of the swing, at lift-off, during which the foot moves only vertically.
LIFT_FRACTION = 0.1
_STRETCH = 1.0 / (1.0 - LIFT_FRACTION)

Vec3 = tuple[float, float, float]


def swing_point(
    start: Vec3, end: Vec3, apex_height_m: float, progress: float, duration_s: float
) -> tuple[Vec3, Vec3, Vec3]:
    """Position, velocity and acceleration of one foot at ``progress`` through its swing."""
    sx, sy, sz = start
    ex, ey, ez = end
    s = min(max(progress, 0.0), 1.0)
    rate = 1.0 / max(duration_s, 1e-3)
    # Horizontal: the blend over [LIFT_FRACTION, 1].
    u = min(max((s - LIFT_FRACTION) * _STRETCH, 0.0), 1.0)
    speed = _STRETCH * rate
    b = u * u * (3.0 - 2.0 * u)
    db = 6.0 * u * (1.0 - u) * speed
    ddb = (6.0 - 12.0 * u) * speed * speed if s > LIFT_FRACTION else 0.0
    dx, dy = ex - sx, ey - sy
    # Vertical: up over the first half, down over the second.
    apex = max(sz, ez) + apex_height_m
    if s < 0.5:
        v, z_from, rise = 2.0 * s, sz, apex - sz
    else:
        v, z_from, rise = 2.0 * s - 1.0, apex, ez - apex
    h = v * v * (3.0 - 2.0 * v)
    return (
        (sx + b * dx, sy + b * dy, z_from + h * rise),
        (db * dx, db * dy, 6.0 * v * (1.0 - v) * rise * 2.0 * rate),
        (ddb * dx, ddb * dy, (6.0 - 12.0 * v) * rise * 4.0 * rate * rate),
    )


def swing_reference(
    start: np.ndarray,
    end: np.ndarray,
    apex_height_m: float,
    progress: np.ndarray,
    duration_s: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired foot positions, velocities and accelerations of n feet, each (n, 3).

    Args:
        start: (n, 3) lift-off positions. end: (n, 3) footholds.
        apex_height_m: rise above the higher of lift-off and foothold at mid-swing, m.
        progress: (n,) fraction of swing done. duration_s: (n,) swing duration, s.
    """
    points = np.array(
        [
            swing_point(a, b, apex_height_m, s, d)
            for a, b, s, d in zip(
                start.tolist(), end.tolist(), progress.tolist(), duration_s.tolist(), strict=True
            )
        ]
    ).reshape(-1, 3, 3)
    return points[:, 0], points[:, 1], points[:, 2]
