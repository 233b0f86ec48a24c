"""The leg-control tick's arithmetic, compiled (numba): all four legs in one call.

With four legs of three joints, every array of the tick is 3 or 4 long: numpy spent its time
in per-call overhead (some 100 operations a tick) rather than in arithmetic. Here the same law
runs as scalar loops, compiled once and cached on disk (``cache=True``), so a new process loads
it instead of compiling it again.

What :func:`leg_tick` computes is, to float rounding, what
:func:`gait_env.control.leg_tick_twin.leg_torques_twin` computes with MuJoCo's and numpy's
functions (``tests/test_leg_tick.py``):

- the feet's translational Jacobians from the kinematics MuJoCo already holds after mj_step1
  (a hinge's column is ``axis x (foot - anchor)``, the free joint's ``I`` and
  ``R e_k x (foot - trunk)``; ``mj_jacSite`` gives the same to 1e-16 at four calls a tick);
- stance legs ``tau = J^T (-f + f_d) + h``, with ``f_d`` the stance damping (:func:`leg_tick`),
  swing legs the Bezier reference under Cartesian PD (gains in the trunk frame) plus
  ``M_leg J^-1 a_des``, late feet reaching down under the same PD;
- where asked, the whole-body stance map of :mod:`gait_env.control.whole_body`, with each stance foot's
  ``Jdot qdot`` from the chain's velocities instead of ``mj_jacDot``
  (:mod:`gait_env.core.kernels.whole_body_kernels`; the ``gains`` layout and the small solves are in
  :mod:`gait_env.core.kernels.kernel_basics`).

The on-disk cache is checked by numba against this file only: code compiled in from
``swing.py``, ``spatial.py`` and the other kernel modules would go stale, so
:mod:`gait_env.core.kernels.kernel_cache` drops caches older than any of them (and picks a temp folder
where numba has nowhere to cache).

Frames and units as in :mod:`gait_env.sim.robot`: world frame z up, ``qvel = [v (world), omega
(trunk frame), joint rates]``, SI units; the leg order of :mod:`gait_env.core.legs`; the dofs of
leg ``i`` are ``6 + 3 i + (0, 1, 2)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gait_env.core.kernels.kernel_basics import (  # noqa: F401  (the gains layout, re-exported)
    _BASE_DOF,
    _NUM_LEGS,
    GAIN_ACCEL_WEIGHT_INV,
    GAIN_APEX,
    GAIN_CTRL_HI,
    GAIN_CTRL_LO,
    GAIN_GROUND_Z,
    GAIN_INERTIA_INV,
    GAIN_KD,
    GAIN_KP,
    GAIN_MASS,
    GAIN_MU,
    GAIN_REACH_DOWN,
    GAIN_STANCE_KD,
    NUM_GAINS,
    _cross,
    _solve,
)
from gait_env.core.kernels.swing import swing_point
from gait_env.core.kernels.whole_body_kernels import _whole_body_map

# The same scalar swing arithmetic as the Python path, compiled (one source for both).
_swing_point = njit(cache=True)(swing_point)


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


# Inlined into packed_leg_tick, its one compiled caller: a call there would pass 24 array structs
# (with their reference counts) every tick.
@njit(cache=True, inline="always")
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
        gains: (NUM_GAINS,) see the ``GAIN_*`` layout (the arguments are few because numba's
            dispatcher unboxes each at every call).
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
    arm = np.empty(3)
    slip = np.empty(3)
    # The trunk's angular velocity in the world (qvel holds it in the trunk frame), for the
    # stance damping: the same for every leg.
    omega_world = np.empty(3)
    for r in range(3):
        s = 0.0
        for c in range(3):
            s += rot[3 * r + c] * qvel[3 + c]
        omega_world[r] = s
    # The ground's force each stance foot asks for, f - f_d, world, N: what the whole-body map
    # takes (it reads the contact legs' rows only, the ones written below).
    ground_forces = np.empty((_NUM_LEGS, 3))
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
            # Stance damping (Cheetah-Software's stance Kd): f_d = R (Kd R^T (omega x arm - v_foot)).
            # Over a planted foot it is R (Kd R^T (omega x arm)): it damps the trunk's rates
            # within the MPC step (a sliding foot's slip too).
            for r in range(3):
                arm[r] = p[r] - qpos[r]
            _cross(omega_world, arm, slip)
            for c in range(3):
                ve = 0.0
                for r in range(3):
                    ve += (slip[r] - feet_vel[i, r]) * rot[3 * r + c]
                err_body[c] = ve * gains[GAIN_STANCE_KD + c]
            for r in range(3):
                s = 0.0
                for c in range(3):
                    s += err_body[c] * rot[3 * r + c]
                force[r] = s - stance_forces[i, r]
                ground_forces[i, r] = -force[r]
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
                foot_sites, leg_joints, ground_forces, gains, jac, feet_vel, tau,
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


# Layout of the int array ``layout`` of :func:`packed_leg_tick`. Its first 17 entries are the
# ``ids`` of :func:`leg_tick`: the trunk's body id, the foot sites' (4) and the leg joints' (12).
LAYOUT_IDS = 17
# Where each MjData array the tick reads starts in the one float64 view of MjData's buffer
# (``mjdata`` of :func:`packed_leg_tick`), in float64 entries; a 2-d array's rows follow.
LAYOUT_QPOS = 17
LAYOUT_QVEL = 18
LAYOUT_SITE_XPOS = 19
LAYOUT_XMAT = 20
LAYOUT_XANCHOR = 21
LAYOUT_XAXIS = 22
LAYOUT_QFRC_BIAS = 23
LAYOUT_CTRL = 24
LAYOUT_M = 25  # the sparse mass matrix, MjData.M (what mj_fullM reads)
# The model's sizes: nq, nv, nsite, nbody, njnt, nu.
LAYOUT_NQ = 26
LAYOUT_NV = 27
LAYOUT_NSITE = 28
LAYOUT_NBODY = 29
LAYOUT_NJNT = 30
LAYOUT_NU = 31
# The gait's switches (0 or 1): the swing feed-forward, the whole-body map.
LAYOUT_FEEDFORWARD = 32
LAYOUT_WHOLE_BODY = 33
# nv * nv entries, row-major: 1 + the index in MjData.M of the dense mass matrix's entry
# (i, j), or 0 where it is a structural zero (mj_fullM's own scatter, recorded once).
LAYOUT_MASS_INDEX = 34


def layout_size(nv: int) -> int:
    """Length of the ``layout`` array of a model with ``nv`` dofs."""
    return LAYOUT_MASS_INDEX + nv * nv


def workspace_size(nv: int) -> int:
    """Length of the float64 ``work`` array of :func:`packed_leg_tick`: the gains
    (:data:`NUM_GAINS`), then the feet's Jacobians (4, 3, nv), their velocities (4, 3), the
    torques (4, 3) and the dense mass matrix (nv, nv), each row-major."""
    return NUM_GAINS + _NUM_LEGS * 3 * nv + 2 * _NUM_LEGS * 3 + nv * nv


@njit(cache=True)
def _rows(buf: np.ndarray, start: int, n: int, width: int) -> np.ndarray:
    """(n, width) view of ``buf[start:]``."""
    return buf[start : start + n * width].reshape((n, width))


@njit(cache=True)
def packed_leg_tick(
    mjdata: np.ndarray,
    layout: np.ndarray,
    work: np.ndarray,
    stance: np.ndarray,
    late: np.ndarray,
    stance_forces: np.ndarray,
    liftoff: np.ndarray,
    footholds: np.ndarray,
    swing_start: np.ndarray,
    swing_end: np.ndarray,
    time_s: float,
    to_ctrl: bool,
) -> None:
    """:func:`leg_tick` with MuJoCo's arrays and the scratch packed: half the arguments (numba's
    dispatcher unboxes each at every call), and the dense mass matrix filled here from
    ``MjData.M`` instead of by a call of mj_fullM (an exact copy either way).

    Args:
        mjdata: (n,) float64 view of MjData's buffer, from its first array the tick reads to
            the end of its last (see the ``LAYOUT_*`` offsets; nothing else in it is read).
        layout: (:func:`layout_size`,) int64, the ``LAYOUT_*`` layout.
        work: (:func:`workspace_size`,) float64: the gains (in), the Jacobians, feet
            velocities (scratch, out), the torques (out, N m, unclipped) and the mass matrix.
        stance ... time_s: as :func:`leg_tick`.
        to_ctrl: also write the clipped torques into MjData.ctrl.
    """
    nq, nv, nu = layout[LAYOUT_NQ], layout[LAYOUT_NV], layout[LAYOUT_NU]
    qpos = mjdata[layout[LAYOUT_QPOS] : layout[LAYOUT_QPOS] + nq]
    qvel = mjdata[layout[LAYOUT_QVEL] : layout[LAYOUT_QVEL] + nv]
    site_xpos = _rows(mjdata, layout[LAYOUT_SITE_XPOS], layout[LAYOUT_NSITE], 3)
    xmat = _rows(mjdata, layout[LAYOUT_XMAT], layout[LAYOUT_NBODY], 9)
    xanchor = _rows(mjdata, layout[LAYOUT_XANCHOR], layout[LAYOUT_NJNT], 3)
    xaxis = _rows(mjdata, layout[LAYOUT_XAXIS], layout[LAYOUT_NJNT], 3)
    qfrc_bias = mjdata[layout[LAYOUT_QFRC_BIAS] : layout[LAYOUT_QFRC_BIAS] + nv]
    ctrl = mjdata[layout[LAYOUT_CTRL] : layout[LAYOUT_CTRL] + (nu if to_ctrl else 0)]
    gains = work[:NUM_GAINS]
    at = NUM_GAINS
    jac = work[at : at + _NUM_LEGS * 3 * nv].reshape((_NUM_LEGS, 3, nv))
    at += _NUM_LEGS * 3 * nv
    feet_vel = _rows(work, at, _NUM_LEGS, 3)
    tau = _rows(work, at + _NUM_LEGS * 3, _NUM_LEGS, 3)
    mass = _rows(work, at + 2 * _NUM_LEGS * 3, nv, nv)
    # mj_fullM's copy: every entry of the dense matrix from its place in M, or zero.
    m_start = layout[LAYOUT_M]
    for i in range(nv):
        for j in range(nv):
            k = layout[LAYOUT_MASS_INDEX + i * nv + j]
            mass[i, j] = mjdata[m_start + k - 1] if k > 0 else 0.0
    leg_tick(
        qpos, qvel, site_xpos, xmat, xanchor, xaxis, qfrc_bias, mass, layout[:LAYOUT_IDS], stance, late,
        stance_forces, liftoff, footholds, swing_start, swing_end, time_s, gains,
        layout[LAYOUT_FEEDFORWARD] != 0, layout[LAYOUT_WHOLE_BODY] != 0, jac, feet_vel, tau, ctrl,
    )  # fmt: skip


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
