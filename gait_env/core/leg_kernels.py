"""The leg-control tick's arithmetic, compiled (numba): all four legs in one call.

With four legs of three joints, every array of the tick is 3 or 4 long: numpy spent its time
in per-call overhead (about 1 us an operation, some 100 operations a tick) rather than in
arithmetic. Here the same law runs as scalar loops, compiled once and cached on disk
(``cache=True``), so a new process loads it instead of compiling it again.

What :func:`leg_tick` computes is, to float rounding, what
:func:`gait_env.leg_tick_reference.reference_leg_torques` computes with MuJoCo's and numpy's
functions (``tests/test_leg_tick.py``):

- the feet's translational Jacobians from the kinematics MuJoCo already holds after mj_step1
  (a hinge's column is ``axis x (foot - anchor)``, the free joint's ``I`` and
  ``R e_k x (foot - trunk)``; ``mj_jacSite`` gives the same to 1e-16 at four calls a tick);
- stance legs ``tau = -J^T f + h``, swing legs the Bezier reference under Cartesian PD (gains
  in the trunk frame) plus ``M_leg J^-1 a_des``, late feet reaching down under the same PD;
- where asked, the whole-body stance map of :mod:`gait_env.whole_body`, with each stance foot's
  ``Jdot qdot`` from the chain's velocities instead of ``mj_jacDot``.

Frames and units as in :mod:`gait_env.robot`: world frame z up, ``qvel = [v (world), omega
(trunk frame), joint rates]``, SI units; the leg order of :mod:`gait_env.core.legs`; the dofs of
leg ``i`` are ``6 + 3 i + (0, 1, 2)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.core.swing import swing_point

# The same scalar swing arithmetic as the Python path, compiled (one source for both).
_swing_point = njit(cache=True)(swing_point)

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
NUM_GAINS = 50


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


@njit(cache=True)
def foot_kinematics(
    qpos: np.ndarray,
    qvel: np.ndarray,
    site_xpos: np.ndarray,
    xmat: np.ndarray,
    xanchor: np.ndarray,
    xaxis: np.ndarray,
    trunk: int,
    foot_sites: np.ndarray,
    leg_joints: np.ndarray,
    jac: np.ndarray,
    feet_vel: np.ndarray,
) -> None:
    """Fill each foot's translational Jacobian and velocity, world frame.

    Args:
        qpos: (nq,), its first three the free joint's position: the trunk's origin (MuJoCo copies
            it to ``xpos``). qvel: (nv,). site_xpos, xanchor, xaxis: MuJoCo's (nsite, 3),
            (njnt, 3), (njnt, 3). xmat: (nbody, 9) body-to-world rotations, row-major.
        trunk: the trunk's body id. foot_sites: (4,) site ids. leg_joints: (12,) joint ids,
            leg-major (leg i's abad, hip, knee at 3 i + 0, 1, 2).
        jac: (4, 3, nv) out; only the base columns and the leg's own are written (the rest
            must be zero, as foot i moves with no other leg).
        feet_vel: (4, 3) out, m/s.
    """
    rel = np.empty(3)
    col = np.empty(3)
    ax = np.empty(3)
    for i in range(_NUM_LEGS):
        p = site_xpos[foot_sites[i]]
        for c in range(3):
            rel[c] = p[c] - qpos[c]
        for r in range(3):
            for c in range(3):
                jac[i, r, c] = 1.0 if r == c else 0.0
        for k in range(3):
            # The free joint's angular velocity is in the trunk frame: axis k is R[:, k].
            for r in range(3):
                ax[r] = xmat[trunk, 3 * r + k]
            _cross(ax, rel, col)
            for r in range(3):
                jac[i, r, 3 + k] = col[r]
        for j in range(3):
            jnt = leg_joints[3 * i + j]
            dof = _BASE_DOF + 3 * i + j
            arm = p - xanchor[jnt]
            _cross(xaxis[jnt], arm, col)
            for r in range(3):
                jac[i, r, dof] = col[r]
        for r in range(3):
            v = 0.0
            for c in range(_BASE_DOF):
                v += jac[i, r, c] * qvel[c]
            for j in range(3):
                dof = _BASE_DOF + 3 * i + j
                v += jac[i, r, dof] * qvel[dof]
            feet_vel[i, r] = v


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
    :meth:`gait_env.whole_body.WholeBodyStance.solve`, the same steps)."""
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


@njit(cache=True)
def leg_tick(
    qpos: np.ndarray,
    qvel: np.ndarray,
    site_xpos: np.ndarray,
    xmat: np.ndarray,
    xanchor: np.ndarray,
    xaxis: np.ndarray,
    qfrc_bias: np.ndarray,
    mass: np.ndarray,
    ids: np.ndarray,
    stance: np.ndarray,
    late: np.ndarray,
    stance_forces: np.ndarray,
    liftoff: np.ndarray,
    footholds: np.ndarray,
    swing_start: np.ndarray,
    swing_end: np.ndarray,
    time_s: float,
    gains: np.ndarray,
    feedforward: bool,
    whole_body: bool,
    jac: np.ndarray,
    feet_vel: np.ndarray,
    tau: np.ndarray,
    ctrl: np.ndarray,
) -> None:
    """The (4, 3) joint torques of one tick into ``tau``, N m (unclipped), and clipped to the
    actuators' range into ``ctrl`` (12,) unless it is empty.

    Args:
        qpos, qvel, site_xpos, xmat, xanchor, xaxis, qfrc_bias: MuJoCo's arrays after
            mj_step1 (shapes as in ``MjData``). mass: (nv, nv) the full mass matrix
            (``mj_fullM``), read for the swing feed-forward and the whole-body map.
        ids: (17,) int, the trunk's body id, the foot sites' (4) and the leg joints' (12), see
            :func:`foot_kinematics`.
        stance: (4,) bool, planned stance. late: (4,) bool, stance feet not yet down.
        stance_forces: (4, 3) the MPC's ground forces on the feet, world, N.
        liftoff, footholds: (4, 3) each swing's start and end, world, m.
        swing_start, swing_end: (4,) each swing's start and end times, s. time_s: now, s.
        gains: (NUM_GAINS,) see the ``GAIN_*`` layout (the arguments are few because each
            costs numba's dispatcher some 0.2 us a call).
        feedforward: add the swing legs' ``M_leg J^-1 a_des``.
        whole_body: replace the contact legs' torques by the whole-body map's.
        jac: (4, 3, nv) scratch, out: the feet's Jacobians. feet_vel: (4, 3) scratch, out.
        tau: (4, 3) out.
    """
    trunk, foot_sites, leg_joints = ids[0], ids[1:5], ids[5:17]
    foot_kinematics(qpos, qvel, site_xpos, xmat, xanchor, xaxis, trunk, foot_sites, leg_joints, jac, feet_vel)
    rot = xmat[trunk]  # (9,) row-major body-to-world
    force = np.empty(3)
    target = np.empty(3)
    target_vel = np.empty(3)
    err_body = np.empty(3)
    lhs = np.empty((3, 3))
    acc = np.empty((3, 1))
    for i in range(_NUM_LEGS):
        p = site_xpos[foot_sites[i]]
        swing = not stance[i]
        acc_des = (0.0, 0.0, 0.0)
        if swing or late[i]:
            if swing:
                start = swing_start[i]
                duration = swing_end[i] - start
                progress = (time_s - start) / max(duration, 1e-9)
                pos, vel, acc_des = _swing_point(
                    (liftoff[i, 0], liftoff[i, 1], liftoff[i, 2]),
                    (footholds[i, 0], footholds[i, 1], footholds[i, 2]),
                    gains[GAIN_APEX],
                    progress,
                    duration,
                )
                for r in range(3):
                    target[r] = pos[r]
                    target_vel[r] = vel[r]
            else:
                # A late foot reaches straight down, below the ground, until it touches.
                target[0], target[1] = p[0], p[1]
                target[2] = gains[GAIN_GROUND_Z] - gains[GAIN_REACH_DOWN]
                for r in range(3):
                    target_vel[r] = 0.0
            # Cartesian PD, gains along the trunk's axes: R (K (R^T e)).
            for c in range(3):
                pe, ve = 0.0, 0.0
                for r in range(3):
                    pe += (target[r] - p[r]) * rot[3 * r + c]
                    ve += (target_vel[r] - feet_vel[i, r]) * rot[3 * r + c]
                err_body[c] = pe * gains[GAIN_KP + c] + ve * gains[GAIN_KD + c]
            for r in range(3):
                s = 0.0
                for c in range(3):
                    s += err_body[c] * rot[3 * r + c]
                force[r] = s
        else:
            for r in range(3):
                force[r] = -stance_forces[i, r]
        d0 = _BASE_DOF + 3 * i
        for j in range(3):
            s = 0.0
            for r in range(3):
                s += jac[i, r, d0 + j] * force[r]
            tau[i, j] = s + qfrc_bias[d0 + j]
        if swing and feedforward:
            # M_leg J^-1 a_des: the torques that give the leg the trajectory's acceleration.
            for r in range(3):
                for j in range(3):
                    lhs[r, j] = jac[i, r, d0 + j]
                acc[r, 0] = acc_des[r]
            _solve(lhs, acc)
            for r in range(3):
                s = 0.0
                for j in range(3):
                    s += mass[d0 + r, d0 + j] * acc[j, 0]
                tau[i, r] += s
    if whole_body:
        contact = np.empty(_NUM_LEGS, dtype=np.bool_)
        any_contact = False
        for k in range(_NUM_LEGS):
            contact[k] = stance[k] and not late[k]
            any_contact = any_contact or contact[k]
        if any_contact:
            _whole_body_map(
                contact, qpos, qvel, site_xpos, xmat, xanchor, xaxis, qfrc_bias, mass, trunk,
                foot_sites, leg_joints, stance_forces, gains, jac, feet_vel, tau,
            )  # fmt: skip
    if ctrl.size:
        # np.clip's arithmetic (a NaN passes through).
        for j in range(ctrl.size):
            v = tau[j // 3, j % 3]
            if v < gains[GAIN_CTRL_LO + j]:
                v = gains[GAIN_CTRL_LO + j]
            elif v > gains[GAIN_CTRL_HI + j]:
                v = gains[GAIN_CTRL_HI + j]
            ctrl[j] = v


@njit(cache=True)
def positive_power_w(actuator_force: np.ndarray, qvel: np.ndarray) -> float:
    """sum_j max(tau_j qdot_j, 0) over the leg joints, W: actuator_force (12,) N m, qvel (nv,)
    whose leg rates start at dof 6.

    Summed in numpy's pairwise order (8 partial sums, then the rest: what
    ``np.maximum(...).sum()`` does for up to 128 terms), so the energy is the same to the bit.
    """
    n = actuator_force.size
    terms = np.empty(n)
    for j in range(n):
        p = actuator_force[j] * qvel[_BASE_DOF + j]
        terms[j] = 0.0 if p < 0.0 else p  # a NaN passes, as through np.maximum
    if n < 8:
        res = 0.0
        for j in range(n):
            res += terms[j]
        return res
    r = np.empty(8)
    for k in range(8):
        r[k] = terms[k]
    tail = n - n % 8
    for i in range(8, tail, 8):
        for k in range(8):
            r[k] += terms[i + k]
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    for j in range(tail, n):
        res += terms[j]
    return res
