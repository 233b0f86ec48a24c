"""Stance torques from the whole robot's rigid-body dynamics (a reduced WBIC).

The convex MPC plans ground forces for a single rigid body with the whole robot's mass and
inertia. The Mini Cheetah's legs are 60 % of its mass: a swinging leg pushes the trunk back,
and the stance legs must accelerate too when the trunk does. Mapped through ``tau = -J^T f``
alone, the MPC's forces then do not give the trunk the acceleration the MPC predicted.

This module closes that gap each leg tick, in the spirit of Cheetah-Software's WBIC (Kim et al.
2019) but with one task only, the trunk's acceleration:

- the target trunk acceleration ``a0`` is the one the MPC's own model gives for its forces
  ``f0``: linear ``sum f0 / m + g`` (world), angular ``I^-1 sum r x f0`` (lumped inertia, trunk
  frame);
- a stance foot does not move: ``J_i qdd + Jdot_i qdot = 0`` gives its leg's joint accelerations;
- a swing leg moves under the torques the swing controller chose: ``qdd_k = M_kk^-1 (tau_k -
  h_k - M_kb a_b)`` (legs are separate branches of the tree, so no leg-leg mass coupling);
- the six trunk rows of ``M qdd + h = S^T tau + J^T f`` are then linear in the trunk
  acceleration ``a_b`` and the forces ``f``. Among the ``(f, a_b)`` that satisfy them, the one
  nearest ``(f0, a0)`` in a weighted norm is taken (closed form, a 6 x 6 solve), its forces
  clipped to the friction pyramid, and the stance legs' joint rows give their torques
  ``tau_k = M_kb a_b + M_kk qdd_k + h_k - J_k^T f_k``.

Frames and units: MuJoCo's free joint, ``qvel = [v (world, m/s), omega (trunk frame, rad/s),
joint rates]``; forces are the ground's on the feet, world frame, N.

The controller's tick runs the same steps compiled (``_whole_body_map`` in
:mod:`gait_env.core.kernels.leg_kernels`); :meth:`WholeBodyStance.solve` is their numpy statement, the
reference ``tests/test_leg_tick.py`` holds the compiled map to, and it returns the forces and
accelerations too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.sim.robot import MiniCheetah

_BASE = slice(0, 6)
_Y_Z_X = [1, 2, 0]
_Z_X_Y = [2, 0, 1]


@dataclass(frozen=True)
class StanceSolution:
    """One tick's answer of :meth:`WholeBodyStance.solve`.

    Attributes:
        torques: (4, 3) joint torques, N m (the swing legs' rows as given).
        forces: (nc, 3) ground forces on the stance feet, world frame, N, in stance-leg order.
        trunk_accel: (6,) trunk acceleration the forces give, ``qacc[0:6]`` (linear world m/s^2,
            angular trunk frame rad/s^2), before the forces were clipped to the pyramid.
        target_accel: (6,) the MPC model's trunk acceleration for its forces, same frames.
    """

    torques: np.ndarray
    forces: np.ndarray
    trunk_accel: np.ndarray
    target_accel: np.ndarray


class WholeBodyStance:
    """Stance-leg torques that give the trunk the MPC model's acceleration (see the module doc).

    Args:
        robot: the simulated robot (read after ``begin_step``: mass matrix, bias, Jacobians).
        mass_kg: the MPC's mass.
        inertia_body: (3, 3) the MPC's lumped inertia, trunk frame, kg m^2.
        accel_weight: how much more a unit of trunk-acceleration error costs than a unit of
            force change, with accelerations scaled to the force they take (m a, I alpha).
        mu: friction coefficient of the pyramid the forces are clipped to.
    """

    def __init__(
        self, robot: MiniCheetah, mass_kg: float, inertia_body: np.ndarray, accel_weight: float, mu: float
    ) -> None:
        self.robot = robot
        self.mass_kg = mass_kg
        self.inertia_body = np.asarray(inertia_body, dtype=float)
        self.inertia_inv = np.linalg.inv(self.inertia_body)
        self.mu = mu
        scale = np.concatenate([np.full(3, mass_kg), np.diag(self.inertia_body)])
        self.accel_weight_inv = 1.0 / (accel_weight * scale**2)
        self._leg_dofs = robot.leg_dofs  # (4, 3)
        self._leg_blocks = (self._leg_dofs[:, :, None], self._leg_dofs[:, None, :])

    def stance_torques(self, stance: np.ndarray, forces: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """(4, 3) joint torques: ``tau`` with the stance legs' rows replaced (see :meth:`solve`)."""
        return self.solve(stance, forces, tau).torques

    def solve(self, stance: np.ndarray, forces: np.ndarray, tau: np.ndarray) -> StanceSolution:
        """The stance legs' torques, forces and the trunk acceleration they give.

        Args:
            stance: (4,) bool, the legs in contact (at least one).
            forces: (4, 3) the MPC's ground forces on the feet, world frame, N.
            tau: (4, 3) the torques of the usual law (the swing legs' rows are kept).
        """
        robot = self.robot
        data = robot.data
        mass = robot.full_mass_matrix()
        bias = data.qfrc_bias
        jac = robot.foot_jacobians_full()  # (4, 3, nv), filled by leg_kinematics this tick
        feet = robot.feet_pos_world()
        contact = np.flatnonzero(stance)
        f0 = forces[contact]
        g_mat = jac[contact][:, :, _BASE].transpose(2, 0, 1).reshape(6, -1)  # (6, 3 nc)
        # The MPC model's trunk acceleration for f0. (The other candidate, the acceleration f0
        # would give the robot with its joints locked, M_bb^-1 (G f0 - h_b), was tried on one
        # 2 m/s trot only: with the stance taken from the measured contact it rolled to 25
        # degrees where this target stayed under 1.)
        a0 = np.empty(6)
        a0[0:3] = f0.sum(axis=0) / self.mass_kg
        a0[2] -= GRAVITY_M_S2
        arm = feet[contact] - data.qpos[0:3]
        # sum of arm x f0 (np.cross is slow on small arrays)
        torque_world = (arm[:, _Y_Z_X] * f0[:, _Z_X_Y] - arm[:, _Z_X_Y] * f0[:, _Y_Z_X]).sum(axis=0)
        a0[3:6] = self.inertia_inv @ (robot.base_rot_world().T @ torque_world)
        # Each leg's joint accelerations, affine in the trunk's: qdd_k = -L_k^-1 R_k a_b + L_k^-1 v_k.
        # Stance: L = J_leg, R = J_base, v = -Jdot qdot (the foot stays put).
        # Swing: L = M_kk, R = M_kb, v = tau_k - h_k (the leg moves under its own torques).
        m_kb = mass[self._leg_dofs, _BASE]  # (4, 3, 6)
        m_kk = mass[self._leg_blocks]  # (4, 3, 3)
        j_leg = robot.leg_jacobians()  # (4, 3, 3)
        j_base = jac[:, :, _BASE]  # (4, 3, 6)
        vec = tau - bias[self._leg_dofs]
        vec[contact] = -robot.foot_accel_bias(contact)
        lhs = np.where(stance[:, None, None], j_leg, m_kk)
        rhs = np.concatenate([np.where(stance[:, None, None], j_base, m_kb), vec[:, :, None]], axis=2)
        sol = np.linalg.solve(lhs, rhs)  # (4, 3, 7)
        p_mat, p_vec = -sol[:, :, :6], sol[:, :, 6]
        # Trunk rows, linear in a_b: A a_b + c = G f.
        m_bk = m_kb.transpose(0, 2, 1)  # (4, 6, 3)
        a_mat = mass[_BASE, _BASE] + np.einsum("kij,kjl->il", m_bk, p_mat)
        c_vec = bias[_BASE] + np.einsum("kij,kj->i", m_bk, p_vec)
        # Nearest (f, a_b) to (f0, a0) with G f - A a_b = c: weighted minimum norm.
        residual = c_vec + a_mat @ a0 - g_mat @ f0.reshape(-1)
        b_mat = np.concatenate([g_mat, -a_mat], axis=1)
        w_inv = np.concatenate([np.ones(3 * contact.size), self.accel_weight_inv])
        lam = np.linalg.solve((b_mat * w_inv) @ b_mat.T, residual)
        step = w_inv * (b_mat.T @ lam)
        f = f0 + step[: 3 * contact.size].reshape(-1, 3)
        a_b = a0 + step[3 * contact.size :]
        # The pyramid is the MPC's; a clipped force changes the trunk acceleration a little,
        # which the next MPC step sees.
        f[:, 2] = np.maximum(f[:, 2], 0.0)
        limit = self.mu * f[:, 2:3]
        f[:, 0:2] = np.clip(f[:, 0:2], -limit, limit)
        # Stance legs' joint rows: tau_k = M_kb a_b + M_kk qdd_k + h_k - J_k^T f_k.
        qdd = p_mat[contact] @ a_b + p_vec[contact]
        torques = tau.copy()
        torques[contact] = (
            m_kb[contact] @ a_b
            + np.einsum("kij,kj->ki", m_kk[contact], qdd)
            + bias[self._leg_dofs[contact]]
            - np.einsum("kji,kj->ki", j_leg[contact], f)
        )
        return StanceSolution(torques, f, a_b, a0)
