"""The MPC's lumped single-rigid-body model, written plainly: one step's matrices, the rollout, the cost.

The state x (13,) and the dynamics are those of :mod:`gait_env.core.mpc.condensed_qp` (its docstring states
them). These are the reference definitions: the condensed forms (``ConvexMPC.build`` and
:mod:`gait_env.core.mpc.mpc_dense`) are checked against :func:`rollout`, and the realized cost of
a run, the env's reward and the rollout score of a candidate use :func:`stage_cost_terms`.
"""

from __future__ import annotations

import numpy as np

from gait_env.core.legs import NUM_LEGS
from gait_env.core.spatial import rot_z, skew

STATE_DIM = 13


def stage_cost_terms(
    state: np.ndarray,
    reference: np.ndarray,
    forces: np.ndarray,
    state_weights: np.ndarray,
    force_weight: float,
) -> tuple[float, float]:
    """The MPC's stage cost in its two terms: (||x - x_ref||_Q^2, alpha ||f||^2).

    ``state`` and ``reference`` are (13,) states (or longer rows); the first
    ``len(state_weights)`` entries of their difference are weighted by the diagonal Q =
    ``state_weights``; ``forces`` (4, 3) N are the foot forces, alpha = ``force_weight``.
    The project's one definition: the realized cost of a run, the env's reward and the
    rollout score of a candidate all use it.
    """
    err = (state - reference)[: len(state_weights)]
    return float(err @ (state_weights * err)), force_weight * float(np.sum(forces * forces))


def step_matrices(
    yaw: float, moment_arms: np.ndarray, mass_kg: float, inertia_body: np.ndarray, dt_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """A_k (13, 13) and B_k (13, 3 n) of eq. 12 and 13 for n feet with moment arms (n, 3)."""
    rz = rot_z(yaw)
    a = np.eye(STATE_DIM)
    a[0:3, 6:9] = rz.T * dt_s
    a[3:6, 9:12] = np.eye(3) * dt_s
    a[11, 12] = dt_s
    inertia_world_inv = rz @ np.linalg.inv(inertia_body) @ rz.T
    n = len(moment_arms)
    b = np.zeros((STATE_DIM, 3 * n))
    for j, r in enumerate(moment_arms):
        b[6:9, 3 * j : 3 * j + 3] = inertia_world_inv @ skew(r) * dt_s
        b[9:12, 3 * j : 3 * j + 3] = np.eye(3) * (dt_s / mass_kg)
    return a, b


def linearization_positions(x0: np.ndarray, x_ref: np.ndarray, dt_s: float) -> np.ndarray:
    """(h, 3) body positions p_k about which the moment arms of step k are taken, world, m.

    p_0 is the measured position; later steps move it on horizontally with the measured
    velocity for the first step and the reference velocity after (the same Euler rule as
    the dynamics), at the measured height. So the arms follow the robot, not the
    reference position, which may lag or lead it by up to 0.1 m.
    """
    x0 = np.asarray(x0, dtype=float)
    h = len(x_ref)
    step_vel = np.empty((h, 3))
    step_vel[0] = x0[9:12]
    step_vel[1:] = np.asarray(x_ref, dtype=float)[: h - 1, 9:12]
    step_vel[:, 2] = 0.0
    positions = np.empty((h, 3))
    positions[0] = x0[3:6]
    positions[1:] = x0[3:6] + np.cumsum(step_vel[:-1], axis=0) * dt_s
    return positions


def rollout(
    x0: np.ndarray,
    x_ref: np.ndarray,
    feet_world: np.ndarray,
    forces: np.ndarray,
    mass_kg: float,
    inertia_body: np.ndarray,
    dt_s: float,
) -> np.ndarray:
    """Step-by-step rollout of eq. 8 with the same linearization as the MPC: (h, 13).

    ``forces`` is (h, 4, 3); feet with zero force may be in swing. This is the
    plain definition the condensed form is checked against.
    """
    h = len(x_ref)
    feet_world = np.broadcast_to(feet_world, (h, NUM_LEGS, 3))
    states = np.empty((h, STATE_DIM))
    x = np.asarray(x0, dtype=float)
    arm_origin = linearization_positions(x0, x_ref, dt_s)
    for k in range(h):
        yaw = x_ref[k - 1][2] if k > 0 else x[2]
        a_k, b_k = step_matrices(yaw, feet_world[k] - arm_origin[k], mass_kg, inertia_body, dt_s)
        x = a_k @ x + b_k @ forces[k].reshape(-1)
        states[k] = x
    return states
