r"""The MPC's QP for the foot forces, condensed over the horizon (the paper's eq. 5 to 15, Di Carlo 2018).

State (13,), world frame:  x = [Theta, p, omega, v, g]
    Theta = (roll, pitch, yaw) rad, p = body position m, omega = angular velocity
    rad/s, v = linear velocity m/s, and g = -9.81 m/s^2 carried as a constant state
    so that gravity enters the linear dynamics (eq. 8, 11).
Input per MPC step: the forces of the feet in stance, f_i in R^3, N, world frame.

Dynamics of step k (eq. 8, 12, 13), with small roll and pitch (eq. 5, 6, 7):
    x_{k+1} = A_k x_k + B_k f_k
    A_k: Theta += R_z(psi_k)^T omega dt,  p += v dt,  v_z += g dt
    B_k: omega += I_w^{-1} [r_i]_x f_i dt,  v += f_i dt / m
    I_w = R_z(psi_k) I_body R_z(psi_k)^T,  r_i = foot_i - p_k  (moment arms)
(The paper writes R_z(psi) for the world-to-yaw-frame rotation; with the usual
R_z it is its transpose.) psi_k comes from the reference, the contact plan and the
feet from the footstep plan, and p_k, the body position the moment arms are taken
about, from the *measured* position moved on by the reference velocity
(:func:`lumped_model.linearization_positions`), so the dynamics are linear in (x, f).
One step's A_k and B_k, written plainly, are :func:`lumped_model.step_matrices`.

Why the measured position: the reference position may sit up to
``max_position_error_m`` (0.1 m) from the robot, and in a steady turn it sits inward
the whole time. Arms taken about it carry a roll-torque model error of several N m per
stance foot; a trot at 1 m/s turning at 1 rad/s then rolled outward by 24 degrees and
fell. Cheetah-Software takes r = foot - estimated body position, as here.

Condensed over the horizon h:  X = A_qp x_0 + B_qp F, with X = (x_1 .. x_h).
Cost (eq. 14):  J = ||X - X_ref||_Q^2 + alpha ||F||^2
QP:   min_F  1/2 F^T H F + q^T F     H = 2 (B_qp^T Q B_qp + alpha I)
                                     q = 2 B_qp^T Q (A_qp x_0 - X_ref)
s.t. friction pyramid (eq. 15) |f_x| <= mu f_z, |f_y| <= mu f_z, and
     0 <= f_z <= f_max.
Feet in swing carry no force: their variables are not in the QP at all (F holds
only stance feet), which makes it several times smaller than the pinned form.

Here: :func:`condense_qp` builds H, q and the constant in closed form (a :class:`CondensedQP`),
and :class:`FrictionPyramid` gives the constraints in qpsolvers' form. The solvers are in
:mod:`gait_env.core.mpc.convex_mpc`; :mod:`gait_env.core.mpc.mpc_dense` poses the same QP for the
dense paths (daqp, piqp).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gait_env.core.legs import NUM_LEGS
from gait_env.core.mpc.lumped_model import STATE_DIM, linearization_positions


@dataclass
class CondensedQP:
    """The condensed QP of one MPC problem (see the module docstring).

    Attributes:
        free_response: (h, 13) x_1 .. x_h with no force (A_qp x_0).
        b_qp: (13 h, 3 n) response of X to the n stacked stance forces.
        active: (h, 4) bool contact plan: which (step, foot) pairs own variables, row-major.
        x0: (13,) initial (measured) state; x_ref: (h, 13) reference.
        hessian: (3 n, 3 n) H; gradient: (3 n,) q; constant: ||A_qp x0 - X_ref||_Q^2.
    """

    free_response: np.ndarray
    b_qp: np.ndarray
    active: np.ndarray
    x0: np.ndarray
    x_ref: np.ndarray
    hessian: np.ndarray
    gradient: np.ndarray
    constant: float

    @property
    def num_forces(self) -> int:
        return int(self.active.sum())

    def cost(self, forces_flat: np.ndarray) -> float:
        """Eq. 14 at stacked stance forces (3 n,)."""
        return float(
            0.5 * forces_flat @ self.hessian @ forces_flat + self.gradient @ forces_flat + self.constant
        )

    def predict(self, forces_flat: np.ndarray) -> np.ndarray:
        """(h, 13) predicted states x_1 .. x_h for stacked stance forces (3 n,)."""
        return self.free_response + (self.b_qp @ forces_flat).reshape(-1, STATE_DIM)

    def unflatten(self, forces_flat: np.ndarray) -> np.ndarray:
        """(h, 4, 3) forces with zeros for swing feet."""
        forces = np.zeros((*self.active.shape, 3))
        forces[self.active] = forces_flat.reshape(-1, 3)
        return forces


def condense_qp(
    x0: np.ndarray,
    x_ref: np.ndarray,
    feet_world: np.ndarray,
    contact_plan: np.ndarray,
    *,
    dt_s: float,
    mass_kg: float,
    inertia_inv: np.ndarray,
    q_diag: np.ndarray,
    force_weight: float,
) -> CondensedQP:
    """Condense the MPC over the horizon.

    Args:
        x0: (13,) measured state (x0[12] = -9.81).
        x_ref: (h, 13) reference for x_1 .. x_h; its yaw gives psi_k, its velocity moves the
            moment arms' origin on (:func:`linearization_positions`).
        feet_world: (h, 4, 3) or (4, 3) foot positions (stance points) over the horizon, m.
        contact_plan: (h, 4) bool, True where a foot is in stance at step k.
        dt_s: length of one MPC step, s.
        mass_kg: lumped mass, kg.
        inertia_inv: (3, 3) inverse of the lumped inertia about the COM, body frame, 1/(kg m^2).
        q_diag: (13 h,) diagonal of Q over the horizon (0 for the gravity state).
        force_weight: alpha, 1/N^2.

    The products of A_k are written in closed form: A_k differs from the identity
    only in Theta += R_z^T omega dt, p += v dt and v_z += g dt, and no force
    changes Theta or p directly. So a force f_j applied at step s_j (feet n, with
    angular effect W_j = I_w^-1 [r_j]_x dt) moves x_{k+1}, for k >= s_j, by
        Theta: (C_k - C_{s_j}) W_j f,  p: (k - s_j) dt^2 / m f,
        omega: W_j f,                  v: dt / m f,
    with C_k = sum_{i <= k} R_z(psi_i)^T dt. ``rollout`` checks it step by step.
    """
    dt, mass = dt_s, mass_kg
    x0 = np.asarray(x0, dtype=float)
    x_ref = np.asarray(x_ref, dtype=float)
    h = len(x_ref)
    feet_world = np.broadcast_to(feet_world, (h, NUM_LEGS, 3))
    active = np.asarray(contact_plan, dtype=bool)
    # The linearization of step k uses the reference of the state it starts from.
    ref_prev = np.vstack([x0[None], x_ref[:-1]])
    yaw = ref_prev[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.zeros((h, 3, 3))
    rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
    cum_rzt = np.cumsum(np.swapaxes(rz, 1, 2), axis=0) * dt  # (h, 3, 3): C_k

    # Free response A_qp x0, in closed form.
    k1 = np.arange(1, h + 1)[:, None]
    free = np.empty((h, STATE_DIM))
    free[:, 0:3] = x0[0:3] + cum_rzt @ x0[6:9]
    gravity = np.array([0.0, 0.0, x0[12]])
    free[:, 3:6] = x0[3:6] + k1 * dt * x0[9:12] + (k1 - 1) * k1 / 2 * dt**2 * gravity
    free[:, 6:9] = x0[6:9]
    free[:, 9:12] = x0[9:12] + k1 * dt * gravity
    free[:, 12] = x0[12]

    # Forced response B_qp, one (3,)-column block per (step, stance foot).
    step_of = np.nonzero(active)[0]  # (n,) step index of each force
    n = len(step_of)
    arms = feet_world[active] - linearization_positions(x0, x_ref, dt)[step_of]  # (n, 3)
    skew_arms = np.zeros((n, 3, 3))
    skew_arms[:, 0, 1], skew_arms[:, 0, 2] = -arms[:, 2], arms[:, 1]
    skew_arms[:, 1, 0], skew_arms[:, 1, 2] = arms[:, 2], -arms[:, 0]
    skew_arms[:, 2, 0], skew_arms[:, 2, 1] = -arms[:, 1], arms[:, 0]
    inertia_world_inv = rz @ inertia_inv @ np.swapaxes(rz, 1, 2)  # (h, 3, 3)
    ang = inertia_world_inv[step_of] @ skew_arms * dt  # (n, 3, 3): W_j
    b = np.zeros((h, STATE_DIM, n, 3))
    later = np.arange(h)[:, None] >= step_of[None, :]  # (h, n): x_{k+1} feels f_j
    lag = (np.arange(h)[:, None] - step_of[None, :]) * later  # (h, n): k - s_j
    theta_gain = cum_rzt[:, None] - cum_rzt[step_of][None]  # (h, n, 3, 3)
    b[:, 0:3] = np.einsum("knab,nbc->kanc", theta_gain, ang) * later[:, None, :, None]
    eye = np.eye(3)
    b[:, 3:6] = (lag * (dt * dt / mass))[:, None, :, None] * eye[None, :, None, :]
    b[:, 6:9] = np.swapaxes(ang, 0, 1)[None] * later[:, None, :, None]
    b[:, 9:12] = (later * (dt / mass))[:, None, :, None] * eye[None, :, None, :]
    b_qp = b.reshape(h * STATE_DIM, 3 * n)

    residual = free.reshape(-1) - x_ref.reshape(-1)
    bt_q = b_qp.T * q_diag
    hessian = bt_q @ b_qp
    hessian *= 2.0
    hessian[np.diag_indices_from(hessian)] += 2.0 * force_weight
    gradient = 2.0 * (bt_q @ residual)
    constant = float(residual @ (q_diag * residual))
    return CondensedQP(free, b_qp, active, x0, x_ref, hessian, gradient, constant)


class FrictionPyramid:
    """The QP's constraints (eq. 15) in qpsolvers' form, G F <= h and lb <= F <= ub.

    Args:
        mu: friction coefficient.
        fz_max_n: largest normal force of one foot, N.
        max_forces: the number of stance forces to precompute for (more are made on demand).
    """

    def __init__(self, mu: float, fz_max_n: float, max_forces: int) -> None:
        self.mu = mu
        self.fz_max_n = fz_max_n
        # One foot's friction pyramid rows, C f <= 0 (eq. 15).
        self._pyramid = np.array([[1.0, 0.0, -mu], [-1.0, 0.0, -mu], [0.0, 1.0, -mu], [0.0, -1.0, -mu]])
        self._allocate(max_forces)

    def _allocate(self, max_forces: int) -> None:
        """Precompute the pyramid and bounds of ``max_forces`` forces; block-diagonal, so
        the leading blocks serve any smaller problem."""
        mu, fz_max = self.mu, self.fz_max_n
        self._pyramid_all = np.kron(np.eye(max_forces), self._pyramid)
        self._lb_all = np.tile([-mu * fz_max, -mu * fz_max, 0.0], max_forces)
        self._ub_all = np.tile([mu * fz_max, mu * fz_max, fz_max], max_forces)

    def constraints(self, num_forces: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """G (4 n, 3 n), h (4 n,) of the pyramid and the bounds lb, ub (3 n,) for n = ``num_forces``.

        The x and y bounds +- mu f_max are implied by the pyramid; they keep every bound finite.
        """
        if num_forces > len(self._lb_all) // 3:
            self._allocate(num_forces)
        g = self._pyramid_all[: 4 * num_forces, : 3 * num_forces]
        return g, np.zeros(4 * num_forces), self._lb_all[: 3 * num_forces], self._ub_all[: 3 * num_forces]
