r"""The MPC's QP posed for a dense solver: friction coordinates, tables per horizon.

The QP is the one of :mod:`gait_env.core.mpc.condensed_qp` (same cost, same constraints, same optimum);
this module poses it so that it builds and solves faster, for the default solver ``daqp``
and for ``piqp`` (the solvers themselves: :mod:`gait_env.core.mpc.daqp_dense`,
:mod:`gait_env.core.mpc.piqp_dense`):

**Friction coordinates.** Each stance force f = (f_x, f_y, f_z), N, world frame, is
written through y = (s, a, c) / sigma (see Units):
    s = 2 mu f_z,   a = mu f_z - f_x,   c = mu f_z + f_y,     f = sigma T y,
    T = [[1/2, -1, 0], [-1/2, 0, 1], [1/(2 mu), 0, 0]].
The pyramid |f_x| <= mu f_z, |f_y| <= mu f_z and 0 <= f_z <= f_max become the bounds
0 <= s <= 2 mu f_max / sigma, a >= 0, c >= 0 and two rows per foot, a - s <= 0 and
c - s <= 0 (f_x >= -mu f_z, f_y <= mu f_z). A square pyramid with a cap has five faces and
no two parallel, so three variables can carry at most three of them as bounds: two rows
per foot is the least. The original form has four rows per foot plus six bounds; piqp's
dense solver forms G^T W G at every iteration, so fewer rows is what pays.

**Units.** y is in units of sigma = :data:`FORCE_SCALE_N` = 1000 N (y of order 0.01 to
0.1): posed so, piqp needs no rescaling of its own and stops after fewer iterations
(:mod:`gait_env.core.mpc.piqp_dense`).

**Build only what changes.** Write the effect of step s's forces as the change of angular
velocity dw_s they make (rad/s) and their sum F_s (N). The cost is quadratic in these:
- the linear part, from F_s moving p_{k+1} by (k - s) dt^2 / m and v_{k+1} by dt / m for
  k >= s, depends on the horizon, dt, m and the weights only: a table (``lin_y``, already
  written in y);
- the angular part, from dw_s moving omega_{k+1} by dw_s and Theta_{k+1} by (C_k - C_s) dw_s
  for k >= s (C_k = sum_{i<=k} R_z(psi_i)^T dt), is M_w = Theta_gain^T Q Theta_gain plus a
  table for omega: it depends on the yaw sequence only (:func:`step_terms`);
- the gradient needs the free response, affine in (x0, x_ref) but for the C_k omega_0 term:
  one table matrix gives the residual, the moment arms' origin and the gradient's linear and
  omega parts.
Force j (step s_j, arm r_j) makes dw = S_j y_j, S_j = I_w(psi_s)^-1 [r_j]_x dt sigma T, and
F = sigma T y_j, so H[j, l] = S_j^T M_w[s_j, s_l] S_l + lin_y[s_j, s_l] + 2 alpha sigma^2 T^T T
(j = l), gathered from the (s_j, s_l) blocks (:func:`plan_problem`). Only the contact plan
(which blocks), the feet (S) and the yaw (M_w, C) change from step to step; the rest is built
once per horizon and weight set (:class:`HorizonTables`). The tests compare H, q and the
constant with :meth:`ConvexMPC.build` to rounding.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from gait_env._moved import renamed
from gait_env.core.kernels import mpc_kernels
from gait_env.core.mpc.lumped_model import STATE_DIM

# sigma: the unit of the friction coordinates y, N (see the module docstring).
FORCE_SCALE_N = 1000.0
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


@functools.lru_cache(maxsize=16)
def _fixed_tables(
    horizon: int,
    state_weights: tuple[float, ...],
    dt_s: float,
    mass_kg: float,
    force_weight: float,
    transform_bytes: bytes,
) -> dict[str, np.ndarray]:
    """The part of :class:`HorizonTables` that the inertia leaves alone, by attribute name: made
    once per process for each horizon, weight set, dt, mass, alpha and sigma T (its bytes), as a
    reset's new MPC rebuilt it for 1 ms (the inertia, read at each reset's pose, is not in it)."""
    h, dt, m = horizon, dt_s, mass_kg
    transform = np.frombuffer(transform_bytes).reshape(3, 3)
    t: dict[str, np.ndarray] = {}
    # The factor 2 of H = 2 (...) and q = 2 (...) rides on these weights.
    t["q2"] = 2.0 * np.append(np.asarray(state_weights, dtype=float), 0.0)  # (13,)
    k = np.arange(h)
    later = (k[:, None] >= k[None, :]).astype(float)  # [k, s]: x_{k+1} feels step s
    eye3 = np.eye(3)
    t["lower"] = later  # C_k = sum_{i <= k} R_z(psi_i)^T dt
    t["later_theta"] = later[:, None, :, None]  # (k, ., s, .)
    t["q2_theta"] = np.tile(t["q2"][0:3], h)[:, None]  # (3h, 1), rows (k, axis)
    # omega_{k+1} = omega_0 + sum_{s <= k} dw_s: the same for every yaw.
    t["omega_gain"] = np.kron(later, eye3)  # (3h, 3h)
    t["omega_weighted"] = t["omega_gain"].T @ (np.tile(t["q2"][6:9], h)[:, None] * t["omega_gain"])
    # Linear part: F_s moves p_{k+1} by (k - s) dt^2 / m and v_{k+1} by dt / m, k >= s.
    p_gain = np.maximum(k[:, None] - k[None, :], 0) * (dt * dt / m)  # (k, s)
    v_gain = later * (dt / m)
    t["pv_gain"] = np.vstack([p_gain, v_gain])  # (2h, h)
    qp, qv = t["q2"][3:6], t["q2"][9:12]
    m_lin = np.einsum("ks,kt,a->sta", p_gain, p_gain, qp) + np.einsum("ks,kt,a->sta", v_gain, v_gain, qv)
    # ... in y: (sigma T)^T diag(m_lin[s, t]) (sigma T), per (s, t) block: (3h, 3h).
    t["lin_y"] = np.einsum("sta,ab,ac->sbtc", m_lin, transform, transform).reshape(3 * h, 3 * h)

    # One matrix from (x0, x_ref) to [residual but C_k omega_0 (13h); arm origins (3h);
    # (sigma T)^T times the linear part of the gradient per step (3h); its omega part (3h)].
    n_in = STATE_DIM * (h + 1)
    res = np.zeros((h, STATE_DIM, n_in))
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
        res[i, :, STATE_DIM * (i + 1) : STATE_DIM * (i + 2)] -= np.eye(STATE_DIM)
    # Arm origins (mpc.linearization_positions): p_0, moved on by v_0 and the reference velocities.
    org = np.zeros((h, 3, n_in))
    org[:, :, 3:6] = eye3
    for i in range(1, h):
        org[i, 0:2, 9:11] += dt * np.eye(2)
        for j in range(1, i):
            org[i, 0:2, STATE_DIM * j + 9 : STATE_DIM * j + 11] += dt * np.eye(2)  # x_ref[j - 1]
    glin = np.einsum("ks,a,kan->san", p_gain, qp, res[:, 3:6]) + np.einsum(
        "ks,a,kan->san", v_gain, qv, res[:, 9:12]
    )
    glin_y = np.einsum("ab,san->sbn", transform, glin)  # (sigma T)^T g_lin
    # The omega rows of the gradient per dw: sum_{k >= s} 2 Q_w (omega_0 - omega_ref,k).
    gomega = np.einsum("ks,a,kan->san", later, t["q2"][6:9], res[:, 6:9])
    t["affine"] = np.vstack([res.reshape(-1, n_in), org.reshape(-1, n_in), glin_y.reshape(-1, n_in)])
    t["affine"] = np.vstack([t["affine"], gomega.reshape(-1, n_in)])
    t["arm_to_phi"] = (_SKEW_BASIS.reshape(3, 3, 3) @ transform * dt).reshape(3, 9)
    t["force_reg_block"] = 2.0 * force_weight * transform.T @ transform  # (3, 3) per force
    t["rot_t_basis"] = np.swapaxes(_ROT_BASIS.reshape(3, 3, 3), 1, 2).reshape(3, 9) * dt
    return t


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
        self.horizon, self.dt_s = horizon, dt_s
        fixed = _fixed_tables(
            horizon,
            tuple(state_weights),
            dt_s,
            mass_kg,
            force_weight,
            np.asarray(transform, dtype=float).tobytes(),
        )
        # Copies: the cache's arrays stay as made whatever a table's user does with its own.
        for name, table in fixed.items():
            setattr(self, name, table.copy())
        self.transform = transform
        self.inertia_inv = np.ascontiguousarray(inertia_inv, dtype=float)
        rot = _ROT_BASIS.reshape(3, 3, 3)
        # I_w^-1 = R I^-1 R^T is quadratic in (cos, sin, 1): their products @ this.
        self.inertia_basis = np.einsum("iab,bc,jdc->ijad", rot, inertia_inv, rot).reshape(9, 9)
        self.in_buffer = np.empty(STATE_DIM * (horizon + 1))
        self.cs1 = np.ones((horizon, 3))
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
            reg = self._reg[n] = np.kron(np.eye(n), self.force_reg_block)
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
        """Eq. 14 at y (3n,) (compiled: :func:`mpc_kernels.quadratic_cost`)."""
        y = np.ascontiguousarray(y, dtype=float)
        return mpc_kernels.quadratic_cost(self.hessian, self.gradient, y) + self.constant

    def forces(self, y: np.ndarray) -> np.ndarray:
        """(n, 3) stance forces, world frame, N."""
        return y.reshape(-1, 3) @ self.tables.transform.T

    def predict(self, y: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """(h, 13) predicted x_1 .. x_h for the solution y (3n,) and its stance forces (n, 3)
        (compiled: :func:`mpc_kernels.predict_kernel`; :func:`gait_env.core.twins.predict_twin`
        is the plain one)."""
        return mpc_kernels.predict_kernel(
            np.ascontiguousarray(forces, dtype=float),
            np.ascontiguousarray(y, dtype=float),
            self.step_of,
            self.angular,
            self.free,
            self.theta_gain,
            self.tables.pv_gain,
        )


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
    """The part of the QP set by the state, the reference and the yaw: shared by every contact plan.

    Compiled (:func:`mpc_kernels.step_terms_kernel`); :func:`gait_env.core.twins.step_terms_twin` is
    the same in numpy.
    """
    tb = tables
    h = tb.horizon
    # Fresh arrays each step (a StepTerms may be kept), filled by the kernel: zeroed where it
    # writes the nonzero blocks only.
    free, origins, inertia_inv = np.empty((h, STATE_DIM)), np.empty((h, 3)), np.empty((h, 3, 3))
    theta, weighted_ang = np.zeros((3 * h, 3 * h)), np.zeros((3 * h, 3 * h))
    grad_ang, grad_lin_y = np.empty(3 * h), np.zeros((h, 3))
    constant = mpc_kernels.step_terms_kernel(
        np.ascontiguousarray(x0, dtype=float),
        np.ascontiguousarray(x_ref, dtype=float),
        tb.dt_s,
        tb.q2,
        tb.inertia_inv,
        tb.pv_gain,
        tb.transform,
        free,
        origins,
        inertia_inv,
        theta,
        weighted_ang,
        grad_ang,
        grad_lin_y,
    )
    return StepTerms(free, constant, origins, inertia_inv, theta, weighted_ang, grad_ang, grad_lin_y, tb)


def kernel_tables(terms: StepTerms) -> tuple[np.ndarray, ...]:
    """The arrays the plan kernels (:func:`mpc_kernels.plan_kernel`, ``batch_kernel``) take after
    the plans and the feet, in their order."""
    tb = terms.tables
    return (
        terms.origins,
        terms.inertia_inv,
        terms.weighted_ang,
        terms.grad_ang,
        terms.grad_lin_y,
        tb.lin_y,
        tb.arm_to_phi,
        tb.force_reg_block,
    )


def plan_problem(terms: StepTerms, feet_world: np.ndarray, contact_plan: np.ndarray) -> DenseProblem:
    """The QP in y of one contact plan (h, 4) and its feet ((h, 4, 3) or (4, 3), world, m).

    Compiled (:func:`mpc_kernels.plan_kernel`); :func:`gait_env.core.twins.plan_problem_twin` is the
    same in numpy.
    """
    tb = terms.tables
    active = np.ascontiguousarray(contact_plan, dtype=bool)
    feet = np.asarray(feet_world, dtype=float)
    if feet.ndim == 2:
        feet = np.broadcast_to(feet, (tb.horizon, *feet.shape))
    n = int(np.count_nonzero(active))
    hessian, gradient = np.empty((3 * n, 3 * n)), np.empty(3 * n)
    step_of, ang = np.empty(n, dtype=np.int64), np.empty((n, 3, 3))
    mpc_kernels.plan_kernel(
        active, np.ascontiguousarray(feet), *kernel_tables(terms), hessian, gradient, step_of, ang
    )
    return DenseProblem(
        hessian, gradient, terms.constant, active, step_of, ang, terms.free, terms.theta_gain, tb
    )


def condense(
    tables: HorizonTables, x0: np.ndarray, x_ref: np.ndarray, feet_world: np.ndarray, contact_plan: np.ndarray
) -> DenseProblem:
    """The QP of one MPC step in y (arguments as :meth:`ConvexMPC.build`)."""
    return plan_problem(step_terms(tables, x0, x_ref), feet_world, contact_plan)


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
