"""What the compiled leg-tick kernels share: the ``gains`` layout and small scalar-loop linear algebra.

Imported by :mod:`gait_env.core.kernels.leg_kernels` and :mod:`gait_env.core.kernels.whole_body_kernels`
(compiled with numba, cached on disk as they are).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gait_env.core.kernels import kernel_cache

# Before any @njit(cache=True) of the kernels (each kernel module imports this one first): a
# cache folder where numba would find none, and stale caches dropped.
kernel_cache.configure()

_NUM_LEGS = 4
_BASE_DOF = 6

# Layout of the ``gains`` array of :func:`leg_tick`.
GAIN_KP = 0  # 3 entries: swing stiffness, trunk frame x y z, N/m
GAIN_KD = 3  # 3 entries: swing damping, trunk frame, N s/m
GAIN_APEX = 6  # swing apex height, m
GAIN_GROUND_Z = 7  # foot-centre height on the floor, m
GAIN_REACH_DOWN = 8  # how far below the floor a late foot reaches, m
GAIN_MASS = 9  # the MPC's mass, kg (whole-body map)
GAIN_MU = 10  # friction coefficient of the map's pyramid
GAIN_ACCEL_WEIGHT_INV = 11  # 6 entries: the map's inverse acceleration weights
GAIN_INERTIA_INV = 17  # 9 entries: the map's (3, 3) inverse lumped inertia, row-major
GAIN_CTRL_LO = 26  # 12 entries: the actuators' lower torque limits, N m, leg-major
GAIN_CTRL_HI = 38  # 12 entries: their upper limits
GAIN_STANCE_KD = 50  # 3 entries: stance damping, trunk frame x y z, N s/m
NUM_GAINS = 53


@njit(cache=True)
def _solve(a: np.ndarray, b: np.ndarray) -> None:
    """Solve ``a x = b`` in place, x into ``b``: a (n, n) (overwritten), b (n, m).
    LU with partial pivoting, as LAPACK's gesv that ``np.linalg.solve`` calls."""
    n, m = a.shape[0], b.shape[1]
    for col in range(n):
        pivot, best = col, abs(a[col, col])
        for row in range(col + 1, n):
            if abs(a[row, col]) > best:
                pivot, best = row, abs(a[row, col])
        if pivot != col:
            for k in range(n):
                a[col, k], a[pivot, k] = a[pivot, k], a[col, k]
            for k in range(m):
                b[col, k], b[pivot, k] = b[pivot, k], b[col, k]
        for row in range(col + 1, n):
            factor = a[row, col] / a[col, col]
            for k in range(col + 1, n):
                a[row, k] -= factor * a[col, k]
            for k in range(m):
                b[row, k] -= factor * b[col, k]
    for col in range(n - 1, -1, -1):
        for k in range(m):
            s = b[col, k]
            for j in range(col + 1, n):
                s -= a[col, j] * b[j, k]
            b[col, k] = s / a[col, col]


@njit(cache=True)
def _cross(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a x b, (3,) each."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
