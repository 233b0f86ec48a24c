r"""Normal-force caps that keep a stance leg's joints inside their torque limits.

The convex MPC plans ground forces for a lumped body: it knows the friction pyramid and a
fixed normal-force cap (``mpc.fz_max_n``), not what each leg's motors can push in its pose.
A gait can ask for a tighter, pose-dependent cap on the forces the MPC's first step applies
(the gait's ``stance_torque_margin``, :class:`gait_env.core.gait.gaits.GaitTuning`).

**The cap.** A stance foot's force f (world frame, N) loads its leg's joints with
``tau = -J^T f`` (J: the foot's (3, 3) translational Jacobian over its leg's three joints,
world frame, m/rad). For any f in the friction pyramid ``|f_x|, |f_y| <= mu f_z``:

    |tau_j| = |J_xj f_x + J_yj f_y + J_zj f_z| <= (mu (|J_xj| + |J_yj|) + |J_zj|) f_z

so ``f_z <= margin * tau_max_j / (mu (|J_xj| + |J_yj|) + |J_zj|)`` for every joint j keeps
``|J^T f|`` within ``margin`` of the limits wherever in the pyramid the force lies. The cap
is the least of the three joints' (and of ``fz_max_n``); it is tight: at a corner of the
pyramid whose signs match the binding joint's Jacobian row, that joint reaches exactly
``margin * tau_max``.

**Why a margin below 1.** The torques a leg applies are not ``-J^T f`` alone: where the gait
maps the forces through the whole robot's dynamics (:mod:`gait_env.control.whole_body`) the map moves
the forces and adds the legs' own inertial and bias torques, and the force is held for an MPC
step while the leg moves. The margin leaves that room; its value and
the runs behind it are in ``docs/controller.md#stance_torque_margin``.
"""

from __future__ import annotations

import numpy as np

from gait_env.core.legs import NUM_LEGS


def stance_force_caps(
    jacobians_world: np.ndarray, torque_limits: np.ndarray, mu: float, margin: float, fz_max_n: float
) -> np.ndarray:
    """(4,) each foot's normal-force cap, N: the largest f_z whose whole friction pyramid keeps
    ``|J^T f|`` within ``margin`` times every joint's torque limit, and at most ``fz_max_n``.

    Args:
        jacobians_world: (4, 3, 3) each foot's translational Jacobian, rows world x y z,
            columns its leg's ab/ad, hip and knee joints, m/rad
            (:meth:`gait_env.sim.robot.MiniCheetah.foot_jacobians_world`).
        torque_limits: (4, 3) or (12,) the joints' torque limits, N m.
        mu: the pyramid's friction coefficient (the MPC's).
        margin: the share of each limit the forces may use, in (0, 1].
        fz_max_n: the MPC's own cap, N.
    """
    if not 0.0 < margin <= 1.0:
        raise ValueError(f"margin must be in (0, 1], got {margin}")
    jac = np.asarray(jacobians_world, dtype=float).reshape(NUM_LEGS, 3, 3)
    limits = np.asarray(torque_limits, dtype=float).reshape(NUM_LEGS, 3)
    # Per leg and joint (4, 3): the torque one newton of f_z can make at the pyramid's worst corner.
    worst_per_newton = mu * (np.abs(jac[:, 0, :]) + np.abs(jac[:, 1, :])) + np.abs(jac[:, 2, :])
    per_joint = margin * limits / np.maximum(worst_per_newton, 1e-9)
    return np.minimum(per_joint.min(axis=1), fz_max_n)


def first_step_caps(active: np.ndarray, first_step_fz_max: np.ndarray, fz_max_n: float) -> np.ndarray:
    """(n,) the normal-force cap of each of a plan's n stance forces, N, in the QP's order
    (step by step, legs FR FL HR HL within a step): ``first_step_fz_max[leg]`` for the first
    step's forces, ``fz_max_n`` for the rest.

    Args:
        active: (h, 4) bool contact plan.
        first_step_fz_max: (4,) caps of the first step's feet, N (:func:`stance_force_caps`).
        fz_max_n: the MPC's own cap, N.
    """
    active = np.asarray(active, dtype=bool)
    caps = np.full(int(np.count_nonzero(active)), float(fz_max_n))
    first = np.flatnonzero(active[0])
    caps[: len(first)] = np.minimum(np.asarray(first_step_fz_max, dtype=float)[first], fz_max_n)
    return caps
