r"""The MPC's QP for piqp's dense solver: friction coordinates, tables per horizon, one solver per size.

The QP is the one of :mod:`gait_env.core.mpc` (same cost, same constraints, same optimum);
this module poses and solves it faster, for the default solver ``piqp``:

**Friction coordinates.** Each stance force f = (f_x, f_y, f_z), N, world frame, is
written through y = (s, a, c) / sigma, sigma = :data:`FORCE_SCALE_N`:
    s = 2 mu f_z,   a = mu f_z - f_x,   c = mu f_z + f_y,     f = sigma T y,
    T = [[1/2, -1, 0], [-1/2, 0, 1], [1/(2 mu), 0, 0]].
The pyramid |f_x| <= mu f_z, |f_y| <= mu f_z and 0 <= f_z <= f_max become the bounds
0 <= s <= 2 mu f_max / sigma, a >= 0, c >= 0 and two rows per foot, a - s <= 0 and
c - s <= 0 (f_x >= -mu f_z, f_y <= mu f_z). A square pyramid with a cap has five faces and
no two parallel, so three variables can carry at most three of them as bounds: two rows
per foot is the least. The original form has four rows per foot plus six bounds; piqp's
dense solver forms G^T W G at every iteration, so fewer rows is what pays.

**Units, and piqp's preconditioner off.** y is in units of sigma = 1000 N (y of order 0.01
to 0.1), and piqp's own Ruiz preconditioning is switched off: posed in these units the QP
needs no rescaling, and piqp's would undo the choice of sigma (it did: with it on, sigma made
no difference) and costs time at every setup. Measured on the bench's recorded trot, piqp
then stops after 4 to 5 iterations instead of 8 to 9 (sigma 22 N with the preconditioner,
the first version); on 150 generated problems of every gait, 6.5 against 8.3 on average,
with no failure. Residuals are held to :data:`PIQP_RESIDUAL_N` newtons whatever sigma.

**Rows only when needed.** piqp first solves with the rows dropped. If that optimum keeps
to the two dropped faces too, it is feasible for the QP and optimal for a relaxation of it,
so it is the QP's optimum; otherwise the QP is solved again with the rows. The bounds hold
the faces that running forward presses: in the bench's 1 m/s trot f_x = mu f_z is reached
in 5 to 27 of 116 QPs, f_x = -mu f_z and f_y = mu f_z in at most 1, so the second solve is
rare (the JSON's ``second_solve_share``); a relaxed solve takes about 60 % of the full one.

**Build only what changes.** Write the effect of step s's forces as a 6-vector
z_s = (tau_s, F_s): the world-frame angular impulse sum_j r_j x f_j dt and the summed
force sum_j f_j, N. The cost is quadratic in z = (z_0 .. z_{h-1}):
    J = z^T M z + 2 g^T z + const,    M = blockdiag over (ang, lin) of M_ang, M_lin.
- M_lin (3h, 3h) depends on the horizon, dt, m and the weights only: a table.
- M_ang = A^T Q A with A (6h, 3h) the response of (Theta, omega) at x_1 .. x_h to tau:
  omega_{k+1} += I_w(psi_s)^-1 tau_s, Theta_{k+1} += (C_k - C_s) I_w(psi_s)^-1 tau_s for
  k >= s (C_k = sum_{i<=k} R_z(psi_i)^T dt). It depends on the yaw sequence only.
- g = Psi^T Q (A_qp x0 - X_ref) needs the free response, affine in (x0, x_ref) but for the
  C_k omega_0 term: one table matrix gives the residual and the moment arms' origin.
Each stance force j (step s_j, arm r_j) maps into z_{s_j} through Phi_j = [[r_j]_x dt; I] sigma T
(6, 3), so the Hessian in y is H = 2 Phi^T M Phi + 2 alpha sigma^2 blockdiag(T^T T), gathered
from M's (s_j, s_l) blocks. Only the contact plan (which blocks), the feet (Phi) and the yaw
(M_ang, C) change from step to step; the rest is built once per horizon and weight set
(:class:`HorizonTables`). The tests compare H, q and the constant with
:meth:`ConvexMPC.build` to rounding.

**The solver.** :class:`PiqpDense` keeps one ``piqp.DenseSolver`` per number of stance
forces (the trot's plans all hold the same number) with its constant rows and bounds, and
sets it up with each step's P and c (not ``update``: see the class for why; it costs the
same). piqp 0.7 has no warm start (an interior point method starts from its own point;
upstream's warm-start work is not released), so nothing of the last plan is passed on.

**Tolerance.** piqp stops on an absolute duality gap of :data:`PIQP_GAP_ABS` (no relative
term) and absolute residuals of :data:`PIQP_RESIDUAL_N` N. The Hessian is at least
2 alpha I, so an objective within delta of the optimum leaves the forces at most
sqrt(delta / alpha) from it (2-norm): with delta = 1e-8 and alpha = 4e-5, 0.016 N
(:data:`FORCE_BOUND_N`). The gap was chosen from measurements against clarabel at 1e-12:
from 1e-5 down to 1e-8 piqp takes the same iterations (it converges fast enough to
overshoot any of them) and the forces the same error, so the tightest of them is free. At
1e-8, on the bench's recorded 1 m/s trot (116 QPs per horizon; the ``mpc`` section's
``*_accuracy`` rows), the forces lie within 3.5e-7 N (2-norm) of clarabel's at horizon 10
and 5.2e-5 N at horizon 16; on 150 generated problems of every gait, 3.1e-3 N.
``tests/test_mpc_dense.py`` holds generated problems to the stated bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import piqp

# Keep in step with gait_env.core.mpc (which imports this module, so it cannot import mpc).
_STATE = 13
_LEGS = 4
# sigma: the unit of the friction coordinates y, N (see the module docstring).
FORCE_SCALE_N = 1000.0
# piqp's stopping rule (see the module docstring for the force bound it gives).
PIQP_GAP_ABS = 1e-8
PIQP_RESIDUAL_N = 1e-7  # passed to piqp in y units, divided by sigma
FORCE_BOUND_N = 0.016  # sqrt(PIQP_GAP_ABS / alpha) at alpha = 4e-5, the default force weight
# Where the optimal cost is itself the result (scoring transition candidates, eq. 16), the
# gap is the cost's error: candidate costs are 1.4 to 3.8 (trot at 1 and 2 m/s into gallop or
# bound), and 1e-10 keeps them within 3e-11 relative of clarabel's at 1e-13 (1e-9: 2e-10).
COST_GAP_ABS = 1e-10
# A relaxed optimum that leaves a dropped face by at most this, N, counts as inside: well
# below the 1e-6 N the pyramid is held to.
RELAXED_SLACK_N = 1e-9

# rot_z(psi) flattened row-major = (cos psi, sin psi, 1) @ _ROT_BASIS.
_ROT_BASIS = np.zeros((3, 9))
_ROT_BASIS[0, [0, 4]] = 1.0
_ROT_BASIS[1, 1], _ROT_BASIS[1, 3] = -1.0, 1.0
_ROT_BASIS[2, 8] = 1.0
# [r]_x flattened row-major = r @ _SKEW_BASIS.
_SKEW_BASIS = np.zeros((3, 9))
_SKEW_BASIS[0, 5], _SKEW_BASIS[0, 7] = -1.0, 1.0
_SKEW_BASIS[1, 2], _SKEW_BASIS[1, 6] = 1.0, -1.0
_SKEW_BASIS[2, 1], _SKEW_BASIS[2, 3] = -1.0, 1.0


def friction_transform(mu: float, scale_n: float = FORCE_SCALE_N) -> np.ndarray:
    """(3, 3) sigma T: f = (sigma T) y for one foot (see the module docstring)."""
    t = np.array([[0.5, -1.0, 0.0], [-0.5, 0.0, 1.0], [0.5 / mu, 0.0, 0.0]])
    return scale_n * t


def friction_constraints(
    num_forces: int, mu: float, fz_max_n: float, scale_n: float = FORCE_SCALE_N
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """G (2 n, 3 n) F-ordered, h_u (2 n,) and bounds x_l, x_u (3 n,) of n forces in y."""
    rows = np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])
    g = np.asfortranarray(np.kron(np.eye(num_forces), rows))
    lower = np.zeros(3 * num_forces)
    upper = np.tile([2.0 * mu * fz_max_n / scale_n, np.inf, np.inf], num_forces)
    return g, np.zeros(2 * num_forces), lower, upper


class HorizonTables:
    """Everything of the condensed QP that is fixed for one horizon and one weight set.

    Args:
        horizon: h, MPC steps.
        state_weights: (12,) diagonal of Q.
        dt_s, mass_kg: MPC step, s, and lumped mass, kg.
        inertia_inv: (3, 3) inverse body inertia, body frame, 1/(kg m^2).
        force_weight: alpha, 1/N^2.
        transform: (3, 3) sigma T of :func:`friction_transform`.
    """

    def __init__(
        self,
        horizon: int,
        state_weights: tuple[float, ...],
        dt_s: float,
        mass_kg: float,
        inertia_inv: np.ndarray,
        force_weight: float,
        transform: np.ndarray,
    ) -> None:
        h, dt, m = horizon, dt_s, mass_kg
        self.horizon, self.dt_s = h, dt
        # The factor 2 of H = 2 (...) and q = 2 (...) rides on these weights.
        self.q2 = 2.0 * np.append(np.asarray(state_weights, dtype=float), 0.0)  # (13,)
        k = np.arange(h)
        later = (k[:, None] >= k[None, :]).astype(float)  # [k, s]: x_{k+1} feels step s
        eye3 = np.eye(3)
        self.lower = later  # C_k = sum_{i <= k} R_z(psi_i)^T dt
        self.later_theta = later[:, None, :, None]  # (k, ., s, .)
        self.q2_theta = np.tile(self.q2[0:3], h)[:, None]  # (3h, 1), rows (k, axis)
        # omega_{k+1} = omega_0 + sum_{s <= k} dw_s: the same for every yaw.
        self.omega_gain = np.kron(later, eye3)  # (3h, 3h)
        self.omega_weighted = self.omega_gain.T @ (np.tile(self.q2[6:9], h)[:, None] * self.omega_gain)
        # Linear part: F_s moves p_{k+1} by (k - s) dt^2 / m and v_{k+1} by dt / m, k >= s.
        p_gain = np.maximum(k[:, None] - k[None, :], 0) * (dt * dt / m)  # (k, s)
        v_gain = later * (dt / m)
        self.pv_gain = np.vstack([p_gain, v_gain])  # (2h, h)
        qp, qv = self.q2[3:6], self.q2[9:12]
        m_lin = np.einsum("ks,kt,a->sta", p_gain, p_gain, qp) + np.einsum("ks,kt,a->sta", v_gain, v_gain, qv)
        # ... in y: (sigma T)^T diag(m_lin[s, t]) (sigma T), per (s, t) block: (3h, 3h).
        self.lin_y = np.einsum("sta,ab,ac->sbtc", m_lin, transform, transform).reshape(3 * h, 3 * h)

        # One matrix from (x0, x_ref) to [residual but C_k omega_0 (13h); arm origins (3h);
        # (sigma T)^T times the linear part of the gradient per step (3h); its omega part (3h)].
        n_in = _STATE * (h + 1)
        res = np.zeros((h, _STATE, n_in))
        k1 = (k + 1.0)[:, None, None]
        res[:, 0:3, 0:3] = eye3  # Theta_0 (+ C_k omega_0, added per call)
        res[:, 3:6, 3:6] = eye3
        res[:, 3:6, 9:12] = k1 * dt * eye3
        res[:, 5, 12] = (k * (k + 1) / 2.0) * dt * dt  # gravity, carried as state 12
        res[:, 6:9, 6:9] = eye3
        res[:, 9:12, 9:12] = eye3
        res[:, 11, 12] = (k + 1.0) * dt
        res[:, 12, 12] = 1.0
        for i in range(h):  # minus x_ref
            res[i, :, _STATE * (i + 1) : _STATE * (i + 2)] -= np.eye(_STATE)
        # Arm origins (mpc.linearization_positions): p_0, moved on by v_0 and the reference velocities.
        org = np.zeros((h, 3, n_in))
        org[:, :, 3:6] = eye3
        for i in range(1, h):
            org[i, 0:2, 9:11] += dt * np.eye(2)
            for j in range(1, i):
                org[i, 0:2, _STATE * j + 9 : _STATE * j + 11] += dt * np.eye(2)  # x_ref[j - 1]
        glin = np.einsum("ks,a,kan->san", p_gain, qp, res[:, 3:6]) + np.einsum(
            "ks,a,kan->san", v_gain, qv, res[:, 9:12]
        )
        glin_y = np.einsum("ab,san->sbn", transform, glin)  # (sigma T)^T g_lin
        # The omega rows of the gradient per dw: sum_{k >= s} 2 Q_w (omega_0 - omega_ref,k).
        gomega = np.einsum("ks,a,kan->san", later, self.q2[6:9], res[:, 6:9])
        self.affine = np.vstack([res.reshape(-1, n_in), org.reshape(-1, n_in), glin_y.reshape(-1, n_in)])
        self.affine = np.vstack([self.affine, gomega.reshape(-1, n_in)])
        self.transform = transform
        self.arm_to_phi = (_SKEW_BASIS.reshape(3, 3, 3) @ transform * dt).reshape(3, 9)
        self._force_reg = 2.0 * force_weight * transform.T @ transform  # (3, 3) per force
        rot = _ROT_BASIS.reshape(3, 3, 3)
        self.rot_t_basis = np.swapaxes(rot, 1, 2).reshape(3, 9) * dt
        # I_w^-1 = R I^-1 R^T is quadratic in (cos, sin, 1): their products @ this.
        self.inertia_basis = np.einsum("iab,bc,jdc->ijad", rot, inertia_inv, rot).reshape(9, 9)
        self.in_buffer = np.empty(n_in)
        self.cs1 = np.ones((h, 3))
        self._gather: dict[bytes, np.ndarray] = {}
        self._reg: dict[int, np.ndarray] = {}
        self._per_step: dict[bytes, np.ndarray] = {}

    def gather_index(self, step_of: np.ndarray) -> np.ndarray:
        """Flat index of the (3n, 3n) blocks (s_j, s_l) in a (3h, 3h) matrix (cached per plan shape)."""
        key = step_of.tobytes()
        index = self._gather.get(key)
        if index is None:
            rows = (step_of[:, None] * 3 + np.arange(3)).reshape(-1)
            index = self._gather[key] = (rows[:, None] * (3 * self.horizon) + rows[None, :]).reshape(-1)
        return index

    def per_step(self, step_of: np.ndarray) -> np.ndarray:
        """(h, n) 0/1: which forces act at each step (cached per plan shape)."""
        key = step_of.tobytes()
        matrix = self._per_step.get(key)
        if matrix is None:
            matrix = (step_of[None, :] == np.arange(self.horizon)[:, None]).astype(float)
            self._per_step[key] = matrix
        return matrix

    def force_reg(self, n: int) -> np.ndarray:
        """(3n, 3n) 2 alpha (sigma T)^T (sigma T) per force, block-diagonal (cached per n)."""
        reg = self._reg.get(n)
        if reg is None:
            reg = self._reg[n] = np.kron(np.eye(n), self._force_reg)
        return reg


@dataclass
class DenseProblem:
    """The QP of one MPC step in friction coordinates, and what maps its solution back.

    Attributes:
        hessian: (3n, 3n) H in y; gradient: (3n,) q in y; constant: the cost at zero force.
        active: (h, 4) bool contact plan; step_of: (n,) step of each force.
        angular: (n, 3, 3) S_j = I_w(psi_s)^-1 [r_j]_x dt sigma T, the change of angular
            velocity that force j makes per y_j.
        free: (h, 13) x_1 .. x_h with no force.
        theta_gain: (3h, 3h) Theta_{k+1} per angular velocity change dw_s: C_k - C_s, k >= s
            (omega_{k+1} is omega_0 plus the sum of dw_s, s <= k).
        tables: the horizon's tables.
    """

    hessian: np.ndarray
    gradient: np.ndarray
    constant: float
    active: np.ndarray
    step_of: np.ndarray
    angular: np.ndarray
    free: np.ndarray
    theta_gain: np.ndarray
    tables: HorizonTables

    @property
    def num_forces(self) -> int:
        return len(self.step_of)

    def cost(self, y: np.ndarray) -> float:
        """Eq. 14 at y (3n,)."""
        return float(0.5 * y @ (self.hessian @ y) + self.gradient @ y + self.constant)

    def forces(self, y: np.ndarray) -> np.ndarray:
        """(n, 3) stance forces, world frame, N."""
        return y.reshape(-1, 3) @ self.tables.transform.T

    def predict(self, y: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """(h, 13) predicted x_1 .. x_h for the solution y (3n,) and its stance forces (n, 3)."""
        tb = self.tables
        h = tb.horizon
        per_step = tb.per_step(self.step_of)  # (h, n): sums the forces of each step
        d_omega = (per_step @ (self.angular @ y.reshape(-1, 3, 1))[:, :, 0]).reshape(-1)  # dw_s
        lin = tb.pv_gain @ (per_step @ forces)  # (2h, 3): p then v
        states = self.free.copy()
        states[:, 0:3] += (self.theta_gain @ d_omega).reshape(h, 3)
        states[:, 6:9] += np.cumsum(d_omega.reshape(h, 3), axis=0)
        states[:, 3:6] += lin[:h]
        states[:, 9:12] += lin[h:]
        return states


@dataclass
class StepTerms:
    """What one MPC step's QP needs beyond the contact plan and the feet (x0, x_ref, yaw).

    Attributes:
        free: (h, 13) x_1 .. x_h with no force; constant: the cost at zero force.
        origins: (h, 3) moment arms' origin per step, world, m.
        inertia_inv: (h, 3, 3) I_w(psi_k)^-1, world frame.
        theta_gain: (3h, 3h) Theta_{k+1} per dw_s (see :class:`DenseProblem`).
        weighted_ang: (3h, 3h) 2 M per angular velocity change; grad_ang: (3h,) its gradient.
        grad_lin_y: (h, 3) (sigma T)^T times the linear part of the gradient per step.
    """

    free: np.ndarray
    constant: float
    origins: np.ndarray
    inertia_inv: np.ndarray
    theta_gain: np.ndarray
    weighted_ang: np.ndarray
    grad_ang: np.ndarray
    grad_lin_y: np.ndarray
    tables: HorizonTables


def step_terms(tables: HorizonTables, x0: np.ndarray, x_ref: np.ndarray) -> StepTerms:
    """The part of the QP set by the state, the reference and the yaw: shared by every contact plan."""
    tb = tables
    h = tb.horizon
    # Yaw of each step's linearization: the measured one, then the reference's.
    cs1 = tb.cs1
    cs1[0, 0], cs1[0, 1] = np.cos(x0[2]), np.sin(x0[2])
    cs1[1:, 0] = np.cos(x_ref[:-1, 2])
    cs1[1:, 1] = np.sin(x_ref[:-1, 2])
    cum_rot_t = ((tb.lower @ cs1) @ tb.rot_t_basis).reshape(h, 3, 3)  # C_k
    inertia_inv = ((cs1[:, :, None] * cs1[:, None, :]).reshape(h, 9) @ tb.inertia_basis).reshape(h, 3, 3)

    buf = tb.in_buffer
    buf[:_STATE] = x0
    buf[_STATE:] = x_ref.reshape(-1)
    lin = tb.affine @ buf
    n_res = _STATE * h
    residual = lin[:n_res].reshape(h, _STATE)
    residual[:, 0:3] += cum_rot_t @ x0[6:9]
    origins = lin[n_res : n_res + 3 * h].reshape(h, 3)
    grad_lin_y = lin[n_res + 3 * h : n_res + 6 * h].reshape(h, 3)
    grad_omega = lin[n_res + 6 * h :]  # omega rows of the gradient per dw, (3h,)
    res_q2 = residual * tb.q2
    constant = 0.5 * float(np.vdot(residual, res_q2))

    # Theta_{k+1} per dw_s: C_k - C_s for k >= s, rows (k, axis), columns (s, axis).
    theta = cum_rot_t[:, :, None, :] - np.swapaxes(cum_rot_t, 0, 1)[None]
    theta *= tb.later_theta
    theta = theta.reshape(3 * h, 3 * h)
    weighted_ang = theta.T @ (tb.q2_theta * theta) + tb.omega_weighted  # 2 M per dw, (3h, 3h)
    grad_ang = theta.T @ res_q2[:, 0:3].reshape(-1) + grad_omega
    free = residual + x_ref
    return StepTerms(free, constant, origins, inertia_inv, theta, weighted_ang, grad_ang, grad_lin_y, tb)


def plan_problem(terms: StepTerms, feet_world: np.ndarray, contact_plan: np.ndarray) -> DenseProblem:
    """The QP in y of one contact plan (h, 4) and its feet ((h, 4, 3) or (4, 3), world, m)."""
    tb = terms.tables
    h = tb.horizon
    active = np.asarray(contact_plan, dtype=bool)
    step_of, leg_of = np.nonzero(active)
    n = len(step_of)
    feet = feet_world[leg_of] if feet_world.ndim == 2 else feet_world[step_of, leg_of]
    arms = feet - terms.origins[step_of]
    # dw of force j per y_j: I_w(psi_s)^-1 [r_j]_x dt sigma T.
    ang = terms.inertia_inv[step_of] @ (arms @ tb.arm_to_phi).reshape(n, 3, 3)
    ang_t = np.swapaxes(ang, 1, 2)
    # H[(j, a), (l, c)] = S_j^T M_w[s_j, s_l] S_l + (sigma T)^T M_lin[s_j, s_l] (sigma T) + reg.
    index = tb.gather_index(step_of)
    right = ang_t @ terms.weighted_ang.take(index).reshape(n, 3, 3 * n)  # (l, c, (j, b)): M is symmetric
    both = right.reshape(3 * n, n, 3).transpose(1, 0, 2) @ ang  # (j, (l, c), a)
    hessian = np.add(both.transpose(0, 2, 1), tb.lin_y.take(index).reshape(n, 3, 3 * n)).reshape(3 * n, 3 * n)
    hessian += tb.force_reg(n)
    gradient = (ang_t @ terms.grad_ang.reshape(h, 3)[step_of][:, :, None]).reshape(-1)
    gradient += terms.grad_lin_y[step_of].reshape(-1)
    return DenseProblem(
        hessian, gradient, terms.constant, active, step_of, ang, terms.free, terms.theta_gain, tb
    )


def condense(
    tables: HorizonTables, x0: np.ndarray, x_ref: np.ndarray, feet_world: np.ndarray, contact_plan: np.ndarray
) -> DenseProblem:
    """The QP of one MPC step in y (arguments as :meth:`ConvexMPC.build`)."""
    return plan_problem(step_terms(tables, x0, x_ref), feet_world, contact_plan)


class PiqpDense:
    """piqp's dense solver, one per number of stance forces, set up with each step's P and c.

    Each solve first drops the two rows per foot (the relaxation keeps the three faces
    that are bounds); if its optimum keeps to the dropped faces as well it is the QP's
    optimum, else the QP is solved again with the rows (see the module docstring).

    Why ``setup`` and not ``update`` each step: piqp's update carries the solver's
    regularization from the last solve into the next, so the forces would depend on the
    solver's history (by 1e-14 N here), and an env's same-seed episodes, or a controller
    restored from a snapshot (a copy of this object has no solvers), would no longer replay
    bit for bit. Set up again, a solve depends on its QP only, and it costs the same: on the
    bench's recorded trot 0.31 ms either way at horizon 10, 0.80 against 0.81 ms at 16. The
    constant parts (G, h, the bounds) are made once per size and passed again.

    Args:
        mu, fz_max_n: the friction pyramid (see :func:`friction_constraints`).
        gap_abs: piqp's absolute duality gap (:data:`PIQP_GAP_ABS`, or :data:`COST_GAP_ABS`
            where the cost is the result).
        scale_n: sigma, N (the same as the problem's :func:`friction_transform`).
        relax_first: try without the rows first. False where the dropped faces bind often:
            the candidates' gallop and bound entries press them in 40 to 60 % of their QPs,
            and there the rows from the start are 15 to 20 % faster.
    """

    def __init__(
        self,
        mu: float,
        fz_max_n: float,
        gap_abs: float = PIQP_GAP_ABS,
        relax_first: bool = True,
        scale_n: float = FORCE_SCALE_N,
    ) -> None:
        self.mu, self.fz_max_n, self.gap_abs, self.relax_first = mu, fz_max_n, gap_abs, relax_first
        self.scale_n = scale_n
        self._relaxed: dict[int, tuple[piqp.DenseSolver, tuple]] = {}
        self._full: dict[int, tuple[piqp.DenseSolver, tuple]] = {}
        self.solves = 0  # QPs asked for
        self.second_solves = 0  # of those, how many needed the rows

    def __getstate__(self) -> dict:
        # piqp's solvers cannot be pickled or copied; they hold nothing a solve depends on.
        state = dict(self.__dict__)
        state["_relaxed"], state["_full"] = {}, {}
        return state

    def _solver(self, n3: int, rows: bool) -> tuple[piqp.DenseSolver, tuple]:
        solvers = self._full if rows else self._relaxed
        entry = solvers.get(n3)
        if entry is None:
            solver = piqp.DenseSolver()
            settings = solver.settings
            settings.eps_abs = PIQP_RESIDUAL_N / self.scale_n
            settings.preconditioner_iter = 0  # posed in its own units (module docstring)
            settings.eps_rel = 0.0
            settings.eps_duality_gap_abs = self.gap_abs
            settings.eps_duality_gap_rel = 0.0
            g, h_u, lower, upper = friction_constraints(n3 // 3, self.mu, self.fz_max_n, self.scale_n)
            constant = (None, None, g, None, h_u, lower, upper) if rows else (None,) * 5 + (lower, upper)
            entry = solvers[n3] = (solver, constant)
        return entry

    def _run(self, hessian: np.ndarray, gradient: np.ndarray, rows: bool) -> np.ndarray | None:
        solver, constant = self._solver(len(gradient), rows)
        solver.setup(hessian.T, gradient, *constant)
        if solver.solve() != piqp.PIQP_SOLVED:
            return None
        return solver.result.x.copy()

    def solve(self, hessian: np.ndarray, gradient: np.ndarray) -> np.ndarray | None:
        """y (3n,) minimizing 1/2 y^T H y + q^T y in the friction pyramid, or None if piqp fails.

        ``hessian`` (3n, 3n) symmetric, C-ordered (its transpose is passed, F-ordered, no copy).
        """
        self.solves += 1
        if not self.relax_first:
            return self._run(hessian, gradient, rows=True)
        y = self._run(hessian, gradient, rows=False)
        if y is not None:
            per_foot = y.reshape(-1, 3)
            if np.all(per_foot[:, 1:] - per_foot[:, :1] <= RELAXED_SLACK_N / self.scale_n):
                return y
        self.second_solves += 1
        return self._run(hessian, gradient, rows=True)
