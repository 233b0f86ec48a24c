"""Shared fixtures of the pure-core tests: a lumped body and random MPC problems (no MuJoCo)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from gait_env.core.gait.gaits import default_library
from gait_env.core.kernels import kernel_cache
from gait_env.core.mpc.convex_mpc import STATE_DIM
from gait_env.core.spatial import GRAVITY_M_S2

# numba checks a cached kernel against its own file only: drop the caches older than swing.py,
# spatial.py or another kernel module before any test loads them (importing the kernels does it
# too; here it runs even if a test imported none yet).
kernel_cache.drop_stale_caches()

# A Mini Cheetah-like lumped body (about the model's values), kg and kg m^2, body frame.
MASS_KG = 8.912
INERTIA_BODY = np.array([[0.084, 0.0009, -0.0079], [0.0009, 0.255, 0.0], [-0.0079, 0.0, 0.308]])
NOMINAL_HEIGHT_M = 0.29
# Hip positions in the body frame, (4, 3) in the order FR, FL, HR, HL, m.
HIP_POS_BODY = np.array([[0.19, -0.049, 0.0], [0.19, 0.049, 0.0], [-0.19, -0.049, 0.0], [-0.19, 0.049, 0.0]])
# Standing footholds relative to the body position, world frame (yaw 0), m.
FEET_UNDER_HIPS = np.array(
    [
        [0.19, -0.11, -NOMINAL_HEIGHT_M],
        [0.19, 0.11, -NOMINAL_HEIGHT_M],
        [-0.19, -0.11, -NOMINAL_HEIGHT_M],
        [-0.19, 0.11, -NOMINAL_HEIGHT_M],
    ]
)


@dataclass
class Problem:
    """One MPC problem: x0 (13,), x_ref (h, 13), feet (h, 4, 3) world, plan (h, 4) bool."""

    x0: np.ndarray
    x_ref: np.ndarray
    feet: np.ndarray
    plan: np.ndarray


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def standing_state(pos_xy: tuple[float, float] = (0.0, 0.0), yaw: float = 0.0) -> np.ndarray:
    """(13,) the body at rest at the nominal height."""
    x = np.zeros(STATE_DIM)
    x[2] = yaw
    x[3:5] = pos_xy
    x[5] = NOMINAL_HEIGHT_M
    x[12] = -GRAVITY_M_S2
    return x


def random_problem(rng: np.random.Generator, horizon: int = 10, dt_s: float = 0.026) -> Problem:
    """A moving, perturbed, yawed body with a gait's contact plan (at least one stance foot)."""
    yaw = rng.uniform(-np.pi, np.pi)
    yaw_rate = rng.uniform(-1.0, 1.0)
    vel_body = np.array([rng.uniform(-0.5, 1.5), rng.uniform(-0.3, 0.3)])
    x0 = standing_state(tuple(rng.uniform(-2.0, 2.0, 2)), yaw)
    x0[0:2] = rng.normal(0.0, 0.05, 2)
    x0[5] += rng.normal(0.0, 0.02)
    x0[6:9] = rng.normal(0.0, 0.3, 3)
    x0[9:11] = rot_z(yaw)[:2, :2] @ vel_body + rng.normal(0.0, 0.1, 2)
    x0[11] = rng.normal(0.0, 0.1)
    x_ref = np.tile(standing_state(), (horizon, 1))
    k = np.arange(1, horizon + 1) * dt_s
    x_ref[:, 2] = yaw + yaw_rate * k
    x_ref[:, 8] = yaw_rate
    for i, (t, psi) in enumerate(zip(k, x_ref[:, 2], strict=True)):
        v = rot_z(psi)[:2, :2] @ vel_body
        x_ref[i, 9:11] = v
        x_ref[i, 3:5] = x0[3:5] + t * v
    gaits = [g for g in default_library().values() if g.name != "stand"]
    gait = gaits[rng.integers(len(gaits))]
    phase = rng.uniform()
    plan = gait.contacts(phase + (np.arange(horizon) + 0.5) * dt_s / gait.period_s)
    if not plan.any():
        plan[0, 0] = True
    feet = np.empty((horizon, 4, 3))
    for i in range(horizon):
        ref = x_ref[i - 1] if i > 0 else x0
        feet[i] = ref[3:6] + FEET_UNDER_HIPS @ rot_z(ref[2]).T + rng.normal(0.0, 0.03, (4, 3))
    feet[..., 2] = np.abs(rng.normal(0.0, 0.005, (horizon, 4)))
    return Problem(x0, x_ref, feet, plan)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
