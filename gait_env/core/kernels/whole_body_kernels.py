"""The whole-body stance map of the compiled leg tick (numba): :func:`_whole_body_map`.

The scalar-loop form of :class:`gait_env.control.whole_body.WholeBodyStance` that
:func:`gait_env.core.kernels.leg_kernels.leg_tick` calls, with each stance foot's ``Jdot qdot`` from the
chain's velocities (:func:`_foot_accel_bias`) instead of ``mj_jacDot``. Frames, units and the
``gains`` layout as in :mod:`gait_env.core.kernels.leg_kernels` (:mod:`gait_env.core.kernels.kernel_basics`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gait_env.core.kernels.kernel_basics import (
    _BASE_DOF,
    _NUM_LEGS,
    GAIN_ACCEL_WEIGHT_INV,
    GAIN_INERTIA_INV,
    GAIN_MASS,
    GAIN_MU,
    _cross,
    _solve,
)
from gait_env.core.spatial import GRAVITY_M_S2


@njit(cache=True)
def _foot_accel_bias(
    i: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    site_xpos: np.ndarray,
    xmat: np.ndarray,
    xanchor: np.ndarray,
    xaxis: np.ndarray,
    trunk: int,
    foot_sites: np.ndarray,
    leg_joints: np.ndarray,
    foot_vel: np.ndarray,
    out: np.ndarray,
) -> None:
    """(3,) Jdot qdot of foot i, world frame, m/s^2: its acceleration with every qacc zero.

    For a point p on the chain trunk -> abad -> thigh -> shank, with the trunk's velocity v0 and
    world angular velocity w0, hinge axes a_j at anchors c_j and rates qd_j:
    ``w0 x (v_p - v0) + sum_j qd_j ((w_parent(j) x a_j) x (p - c_j) + a_j x (v_p - v_cj))``
    (an axis turns with the body it is fixed in; the anchor moves with the parent chain).
    """
    w0 = np.zeros(3)
    for r in range(3):
        for k in range(3):
            w0[r] += xmat[trunk, 3 * r + k] * qvel[3 + k]
    p = site_xpos[foot_sites[i]]
    tmp = np.empty(3)
    tmp2 = np.empty(3)
    for r in range(3):
        tmp[r] = foot_vel[r] - qvel[r]
    _cross(w0, tmp, out)
    w_parent = np.empty(3)
    for r in range(3):
        w_parent[r] = w0[r]
    for j in range(3):
        jnt = leg_joints[3 * i + j]
        a = xaxis[jnt]
        anchor = xanchor[jnt]
        # Velocity of the anchor, through the trunk and the joints above it.
        for r in range(3):
            tmp[r] = anchor[r] - qpos[r]
        v_anchor = np.empty(3)
        _cross(w0, tmp, v_anchor)
        for r in range(3):
            v_anchor[r] += qvel[r]
        for m in range(j):
            upper = leg_joints[3 * i + m]
            for r in range(3):
                tmp[r] = anchor[r] - xanchor[upper, r]
            _cross(xaxis[upper], tmp, tmp2)
            qd_m = qvel[_BASE_DOF + 3 * i + m]
            for r in range(3):
                v_anchor[r] += qd_m * tmp2[r]
        qd = qvel[_BASE_DOF + 3 * i + j]
        a_dot = np.empty(3)
        _cross(w_parent, a, a_dot)
        for r in range(3):
            tmp[r] = p[r] - anchor[r]
        _cross(a_dot, tmp, tmp2)
        for r in range(3):
            out[r] += qd * tmp2[r]
            tmp[r] = foot_vel[r] - v_anchor[r]
        _cross(a, tmp, tmp2)
        for r in range(3):
            out[r] += qd * tmp2[r]
            w_parent[r] += a[r] * qd


@njit(cache=True)
def _whole_body_map(
    contact: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    site_xpos: np.ndarray,
    xmat: np.ndarray,
    xanchor: np.ndarray,
    xaxis: np.ndarray,
    qfrc_bias: np.ndarray,
    mass: np.ndarray,
    trunk: int,
    foot_sites: np.ndarray,
    leg_joints: np.ndarray,
    stance_forces: np.ndarray,
    gains: np.ndarray,
    jac: np.ndarray,
    feet_vel: np.ndarray,
    tau: np.ndarray,
) -> None:
    """Replace the contact legs' rows of ``tau`` by the whole-body map's (see
    :meth:`gait_env.control.whole_body.WholeBodyStance.solve`, the same steps)."""
    # (Plain loops rather than np.flatnonzero or array expressions: they compile several
    # times faster, and the compile is what a fresh checkout waits for.)
    legs = np.empty(_NUM_LEGS, dtype=np.int64)
    nc = 0
    for k in range(_NUM_LEGS):
        if contact[k]:
            legs[nc] = k
            nc += 1
    nf = 3 * nc
    mass_kg, mu = gains[GAIN_MASS], gains[GAIN_MU]
    # The MPC model's trunk acceleration a0 for the planned forces f0.
    f0 = np.empty((nc, 3))
    for c in range(nc):
        for r in range(3):
            f0[c, r] = stance_forces[legs[c], r]
    a0 = np.zeros(6)
    for r in range(3):
        s = 0.0
        for c in range(nc):
            s += f0[c, r]
        a0[r] = s / mass_kg
    a0[2] -= GRAVITY_M_S2
    torque_world = np.zeros(3)
    arm = np.empty(3)
    arm_x_f = np.empty(3)
    for c in range(nc):
        p = site_xpos[foot_sites[legs[c]]]
        for r in range(3):
            arm[r] = p[r] - qpos[r]
        _cross(arm, f0[c], arm_x_f)
        for r in range(3):
            torque_world[r] += arm_x_f[r]
    torque_body = np.zeros(3)
    for r in range(3):
        for k in range(3):
            torque_body[r] += xmat[trunk, 3 * k + r] * torque_world[k]
    for r in range(3):
        s = 0.0
        for k in range(3):
            s += gains[GAIN_INERTIA_INV + 3 * r + k] * torque_body[k]
        a0[3 + r] = s
    # Each leg's joint accelerations, affine in the trunk's: qdd_k = p_mat_k a_b + p_vec_k.
    p_mat = np.empty((_NUM_LEGS, 3, 6))
    p_vec = np.empty((_NUM_LEGS, 3))
    lhs = np.empty((3, 3))
    rhs = np.empty((3, 7))
    bias_acc = np.empty(3)
    for k in range(_NUM_LEGS):
        d0 = _BASE_DOF + 3 * k
        if contact[k]:
            # Stance: J_leg qdd_k = -J_base a_b - Jdot qdot (the foot stays put).
            _foot_accel_bias(
                k, qpos, qvel, site_xpos, xmat, xanchor, xaxis, trunk, foot_sites, leg_joints,
                feet_vel[k], bias_acc,
            )  # fmt: skip
            for r in range(3):
                for j in range(3):
                    lhs[r, j] = jac[k, r, d0 + j]
                for j in range(6):
                    rhs[r, j] = jac[k, r, j]
                rhs[r, 6] = -bias_acc[r]
        else:
            # Swing: M_kk qdd_k = tau_k - h_k - M_kb a_b (the leg moves under its own torques).
            for r in range(3):
                for j in range(3):
                    lhs[r, j] = mass[d0 + r, d0 + j]
                for j in range(6):
                    rhs[r, j] = mass[d0 + r, j]
                rhs[r, 6] = tau[k, r] - qfrc_bias[d0 + r]
        _solve(lhs, rhs)
        for r in range(3):
            for j in range(6):
                p_mat[k, r, j] = -rhs[r, j]
            p_vec[k, r] = rhs[r, 6]
    # Trunk rows, linear in a_b: A a_b + c = G f.
    a_mat = np.empty((6, 6))
    c_vec = np.empty(6)
    for r in range(6):
        for j in range(6):
            a_mat[r, j] = mass[r, j]
        c_vec[r] = qfrc_bias[r]
    for k in range(_NUM_LEGS):
        d0 = _BASE_DOF + 3 * k
        for r in range(6):
            for j in range(6):
                s = 0.0
                for m in range(3):
                    s += mass[d0 + m, r] * p_mat[k, m, j]
                a_mat[r, j] += s
            s = 0.0
            for m in range(3):
                s += mass[d0 + m, r] * p_vec[k, m]
            c_vec[r] += s
    # Nearest (f, a_b) to (f0, a0) with G f - A a_b = c: weighted minimum norm, B = [G, -A].
    b_mat = np.empty((6, nf + 6))
    for c in range(nc):
        for j in range(3):
            for r in range(6):
                b_mat[r, 3 * c + j] = jac[legs[c], j, r]
    for r in range(6):
        for j in range(6):
            b_mat[r, nf + j] = -a_mat[r, j]
    w_inv = np.empty(nf + 6)
    for j in range(nf):
        w_inv[j] = 1.0
    for j in range(6):
        w_inv[nf + j] = gains[GAIN_ACCEL_WEIGHT_INV + j]
    lam = np.empty((6, 1))
    for r in range(6):
        s = c_vec[r]
        for j in range(6):
            s += a_mat[r, j] * a0[j]
        for c in range(nc):
            for j in range(3):
                s -= b_mat[r, 3 * c + j] * f0[c, j]
        lam[r, 0] = s
    normal = np.empty((6, 6))
    for r in range(6):
        for q in range(6):
            s = 0.0
            for j in range(nf + 6):
                s += b_mat[r, j] * w_inv[j] * b_mat[q, j]
            normal[r, q] = s
    _solve(normal, lam)
    step = np.empty(nf + 6)
    for j in range(nf + 6):
        s = 0.0
        for r in range(6):
            s += b_mat[r, j] * lam[r, 0]
        step[j] = w_inv[j] * s
    a_b = np.empty(6)
    for j in range(6):
        a_b[j] = a0[j] + step[nf + j]
    f = np.empty(3)
    qdd = np.empty(3)
    for c in range(nc):
        k = legs[c]
        d0 = _BASE_DOF + 3 * k
        for j in range(3):
            f[j] = f0[c, j] + step[3 * c + j]
        # The MPC's friction pyramid.
        f[2] = max(f[2], 0.0)
        limit = mu * f[2]
        for j in range(2):
            f[j] = min(max(f[j], -limit), limit)
        # Stance legs' joint rows: tau_k = M_kb a_b + M_kk qdd_k + h_k - J_k^T f_k.
        for r in range(3):
            s = p_vec[k, r]
            for j in range(6):
                s += p_mat[k, r, j] * a_b[j]
            qdd[r] = s
        for r in range(3):
            s = 0.0
            for j in range(6):
                s += mass[d0 + r, j] * a_b[j]
            for j in range(3):
                s += mass[d0 + r, d0 + j] * qdd[j]
            s += qfrc_bias[d0 + r]
            for j in range(3):
                s -= jac[k, j, d0 + r] * f[j]
            tau[k, r] = s
