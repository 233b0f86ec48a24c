r"""Convex MPC for the foot forces (seed eq. 5 to 15, after Di Carlo et al. 2018).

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
(The seed writes R_z(psi) for the world-to-yaw-frame rotation; with the usual
R_z it is its transpose.) psi_k comes from the reference, the contact plan and the
feet from the footstep plan, and p_k, the body position the moment arms are taken
about, from the *measured* position moved on by the reference velocity
(:func:`lumped_model.linearization_positions`), so the dynamics are linear in (x, f).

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
The solver is named explicitly; every solve returns a status. The default, ``piqp``,
takes a fast path: the same QP written in friction coordinates and condensed from
tables kept per horizon (:mod:`gait_env.core.mpc_dense`), solved by piqp's dense solver
kept per problem size and set up with each step's matrices
(:mod:`gait_env.core.piqp_dense`). Its tolerance leaves
the forces within 0.016 N of the optimum (``piqp_dense.FORCE_BOUND_N``; measured against
clarabel on a recorded trot: 5e-5 N). Every other solver, and piqp with
``piqp_dense=False``, goes through qpsolvers from :meth:`ConvexMPC.build`.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import qpsolvers

from gait_env.config_loader import check_range
from gait_env.core.legs import NUM_LEGS
from gait_env.core.lumped_model import (
    STATE_DIM,
    linearization_positions,
    rollout,
    stage_cost_terms,
    step_matrices,
)
from gait_env.core.mpc_dense import DenseProblem, HorizonTables, condense, friction_transform
from gait_env.core.piqp_dense import COST_GAP_ABS, PiqpDense
from gait_env.errors import ConfigError

# The lumped model's definitions are imported from here across the project.
__all__ = [
    "CHEETAH_STATE_WEIGHTS",
    "DEFAULT_STATE_WEIGHTS",
    "SOLVER_OPTIONS",
    "STATE_DIM",
    "CondensedQP",
    "ConvexMPC",
    "MPCConfig",
    "MPCSolution",
    "SolveStatus",
    "linearization_positions",
    "rollout",
    "stage_cost_terms",
    "step_matrices",
]

# MIT Cheetah-Software weights, order (roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz).
CHEETAH_STATE_WEIGHTS = (0.25, 0.25, 10.0, 2.0, 2.0, 50.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1)
# The project's default: Cheetah-Software's, with the height weight raised from 50 to 200
# and the horizontal position weight from 2 to 5. With 50 the trunk rides 1.6 cm above the
# reference in a 1 m/s trot; with position weight 2 a straight trot drifts sideways and
# rolls 22 degrees (10 s at 1 m/s), with 5 it holds within 6 degrees.
DEFAULT_STATE_WEIGHTS = (0.25, 0.25, 10.0, 5.0, 5.0, 200.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1)

# Solver options through qpsolvers: tight enough for the friction pyramid to hold to 1e-6 N.
# (piqp's own dense path sets its tolerance in gait_env.core.mpc_dense.)
SOLVER_OPTIONS: dict[str, dict[str, object]] = {
    "piqp": {"backend": "dense", "eps_abs": 1e-7, "eps_rel": 1e-7},
    "daqp": {},
    "proxqp": {"eps_abs": 1e-7, "eps_rel": 0.0},
    "clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9},
    "quadprog": {},
    "osqp": {"eps_abs": 1e-7, "eps_rel": 1e-7, "polish": True},
}


@dataclass(frozen=True)
class MPCConfig:
    """Settings of the convex MPC.

    Attributes:
        horizon_steps: MPC steps over the horizon.
        dt_s: length of one MPC step, s (Cheetah-Software: 13 ticks of 0.002 s).
        mu: friction coefficient of the pyramid.
        fz_max_n: largest normal force of one foot, N.
        state_weights: (12,) diagonal of Q, order roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz.
        force_weight: alpha, R = alpha I, 1/N^2.
        solver: a qpsolvers solver name (piqp, daqp, proxqp, clarabel, quadprog, osqp).
    """

    horizon_steps: int = 10
    dt_s: float = 0.026
    mu: float = 0.4
    # Cheetah-Software caps a foot at 120 N. Here the bound and gallop press against that cap
    # in their one- and two-foot stances, and a bound turning at 2 to 3 m/s fell (2 of 12
    # commands of an 8 s sweep); at 180 N none fell. The joints stay within their limits at
    # 2.5 m/s; a bound at 3 m/s turning at 0.75 rad/s clips its torques 5 to 18% of the time
    # (1 to 4% at 120 N, where it rolled to 30 degrees).
    fz_max_n: float = 180.0
    state_weights: tuple[float, ...] = DEFAULT_STATE_WEIGHTS
    force_weight: float = 4e-5
    solver: str = "piqp"

    def __post_init__(self) -> None:
        check_range("horizon_steps", self.horizon_steps, 1, 100)
        check_range("dt_s", self.dt_s, 1e-3, 0.2)
        check_range("mu", self.mu, 0.01, 2.0)
        check_range("fz_max_n", self.fz_max_n, 1.0, 2000.0)
        check_range("force_weight", self.force_weight, 0.0, 1e3)
        if len(self.state_weights) != 12:
            raise ConfigError(f"state_weights needs 12 values, got {len(self.state_weights)}")
        for i, w in enumerate(self.state_weights):
            check_range(f"state_weights[{i}]", w, 0.0, 1e9)
        if self.solver not in SOLVER_OPTIONS:
            raise ConfigError(
                f"solver '{self.solver}' is not supported; choose one of {', '.join(SOLVER_OPTIONS)}"
            )


class SolveStatus(enum.Enum):
    """Outcome of one MPC solve."""

    OPTIMAL = "optimal"
    NO_CONTACT = "no_contact"  # no foot in stance over the horizon: nothing to solve, zero force
    FAILED = "failed"  # the solver found no solution (infeasible, or out of iterations)


@dataclass
class MPCSolution:
    """Result of one MPC solve.

    Attributes:
        forces: (h, 4, 3) foot forces over the horizon, world frame, N (zero for swing feet).
        cost: optimal value of eq. 14, ||X - X_ref||_Q^2 + alpha ||F||^2 (nan on failure).
        status: the solve's outcome.
        build_ms: time to build the condensed QP, ms.
        solve_ms: time spent in the solver, ms.
        predicted_states: (h, 13) predicted x_1 .. x_h. The dense path computes them on first
            access (the controller and the candidates' costs never read them).
    """

    forces: np.ndarray
    cost: float
    status: SolveStatus
    build_ms: float
    solve_ms: float
    _predicted: np.ndarray | Callable[[], np.ndarray] = field(repr=False)

    @property
    def predicted_states(self) -> np.ndarray:
        if callable(self._predicted):
            self._predicted = self._predicted()
        return self._predicted

    @property
    def ok(self) -> bool:
        return self.status is not SolveStatus.FAILED

    @property
    def first_forces(self) -> np.ndarray:
        """(4, 3) forces to apply now, N, world frame."""
        return self.forces[0]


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


class ConvexMPC:
    """Builds and solves the condensed convex MPC of one lumped rigid body.

    Args:
        mass_kg: lumped mass, kg (read from the robot model).
        inertia_body: (3, 3) lumped rotational inertia about the COM, body frame, kg m^2.
        config: MPC settings.
        piqp_dense: with solver ``piqp``, solve through piqp's dense interface
            (:mod:`gait_env.core.mpc_dense`); False: through qpsolvers like every other
            solver (the bench's baseline).
    """

    def __init__(
        self, mass_kg: float, inertia_body: np.ndarray, config: MPCConfig, *, piqp_dense: bool = True
    ) -> None:
        self.mass_kg = float(mass_kg)
        self.inertia_body = np.asarray(inertia_body, dtype=float)
        self.config = config
        self.piqp_dense = piqp_dense and config.solver == "piqp"
        self.dense_solver: PiqpDense | None = None  # piqp's solvers, with their solve counts
        self.cost_solver: PiqpDense | None = None  # the same, where the cost is the result
        if self.piqp_dense:
            self._transform = friction_transform(config.mu)
            self.dense_solver = PiqpDense(config.mu, config.fz_max_n)
            self.cost_solver = PiqpDense(config.mu, config.fz_max_n, gap_abs=COST_GAP_ABS, relax_first=False)
            self._tables: dict[tuple[int, tuple[float, ...]], HorizonTables] = {}
        h = config.horizon_steps
        self._q_diag = np.tile(np.append(np.asarray(config.state_weights, dtype=float), 0.0), h)
        mu = config.mu
        # One foot's friction pyramid rows, C f <= 0 (eq. 15).
        self._pyramid = np.array([[1.0, 0.0, -mu], [-1.0, 0.0, -mu], [0.0, 1.0, -mu], [0.0, -1.0, -mu]])
        self._solver_options = SOLVER_OPTIONS[config.solver]
        self._inertia_inv = np.linalg.inv(self.inertia_body)
        self._allocate_constraints(NUM_LEGS * h)

    def stacked_weights(self, horizon: int, state_weights: tuple[float, ...] | None = None) -> np.ndarray:
        """(13 h,) diagonal of Q over a horizon (0 for the gravity state)."""
        if state_weights is None and horizon == self.config.horizon_steps:
            return self._q_diag
        weights = self.config.state_weights if state_weights is None else state_weights
        return np.tile(np.append(np.asarray(weights, dtype=float), 0.0), horizon)

    def _allocate_constraints(self, max_forces: int) -> None:
        """Precompute the pyramid and bounds of ``max_forces`` forces; block-diagonal, so
        the leading blocks serve any smaller problem."""
        mu, fz_max = self.config.mu, self.config.fz_max_n
        self._pyramid_all = np.kron(np.eye(max_forces), self._pyramid)
        self._lb_all = np.tile([-mu * fz_max, -mu * fz_max, 0.0], max_forces)
        self._ub_all = np.tile([mu * fz_max, mu * fz_max, fz_max], max_forces)

    def build(
        self,
        x0: np.ndarray,
        x_ref: np.ndarray,
        feet_world: np.ndarray,
        contact_plan: np.ndarray,
        state_weights: tuple[float, ...] | None = None,
    ) -> CondensedQP:
        """Condense the MPC over the horizon.

        Args:
            x0: (13,) measured state (x0[12] = -9.81).
            x_ref: (h, 13) reference for x_1 .. x_h; its yaw gives psi_k, its velocity moves the
                moment arms' origin on (:func:`linearization_positions`).
            feet_world: (h, 4, 3) or (4, 3) foot positions (stance points) over the horizon, m.
            contact_plan: (h, 4) bool, True where a foot is in stance at step k.
            state_weights: (12,) diagonal of Q for this problem; None: the config's.

        The products of A_k are written in closed form: A_k differs from the identity
        only in Theta += R_z^T omega dt, p += v dt and v_z += g dt, and no force
        changes Theta or p directly. So a force f_j applied at step s_j (feet n, with
        angular effect W_j = I_w^-1 [r_j]_x dt) moves x_{k+1}, for k >= s_j, by
            Theta: (C_k - C_{s_j}) W_j f,  p: (k - s_j) dt^2 / m f,
            omega: W_j f,                  v: dt / m f,
        with C_k = sum_{i <= k} R_z(psi_i)^T dt. ``rollout`` checks it step by step.
        """
        dt, mass = self.config.dt_s, self.mass_kg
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
        inertia_world_inv = rz @ self._inertia_inv @ np.swapaxes(rz, 1, 2)  # (h, 3, 3)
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

        q_diag = self.stacked_weights(h, state_weights)
        residual = free.reshape(-1) - x_ref.reshape(-1)
        bt_q = b_qp.T * q_diag
        hessian = bt_q @ b_qp
        hessian *= 2.0
        hessian[np.diag_indices_from(hessian)] += 2.0 * self.config.force_weight
        gradient = 2.0 * (bt_q @ residual)
        constant = float(residual @ (q_diag * residual))
        return CondensedQP(free, b_qp, active, x0, x_ref, hessian, gradient, constant)

    def constraints(self, num_forces: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """G, h of the friction pyramid (G f <= h) and the bounds lb, ub for ``num_forces`` forces.

        The x and y bounds +- mu f_max are implied by the pyramid; they keep every bound finite.
        """
        if num_forces > len(self._lb_all) // 3:
            self._allocate_constraints(num_forces)
        g = self._pyramid_all[: 4 * num_forces, : 3 * num_forces]
        return g, np.zeros(4 * num_forces), self._lb_all[: 3 * num_forces], self._ub_all[: 3 * num_forces]

    def solve_qp(self, qp: CondensedQP, build_ms: float = 0.0) -> MPCSolution:
        """Solve a built QP with the configured solver."""
        h = len(qp.x_ref)
        n = qp.num_forces
        if n == 0:
            zero = np.zeros(0)
            return MPCSolution(
                np.zeros((h, NUM_LEGS, 3)),
                qp.cost(zero),
                SolveStatus.NO_CONTACT,
                build_ms,
                0.0,
                qp.predict(zero),
            )
        if self.piqp_dense:
            return self._solve_qp_dense(qp, build_ms)
        g, h_vec, lb, ub = self.constraints(n)
        start = time.perf_counter()
        try:
            forces_flat = qpsolvers.solve_qp(
                qp.hessian,
                qp.gradient,
                g,
                h_vec,
                lb=lb,
                ub=ub,
                solver=self.config.solver,
                **self._solver_options,
            )
        except qpsolvers.SolverError:  # the solver's own failure
            forces_flat = None
        except qpsolvers.ProblemError as exc:
            # quadprog ("P is not positive definite") and clarabel re-raise their own refusal of
            # the problem chained to it; an unchained one is qpsolvers' argument check: a bug here.
            if exc.__cause__ is None:
                raise
            forces_flat = None
        solve_ms = 1e3 * (time.perf_counter() - start)
        if forces_flat is None or not np.all(np.isfinite(forces_flat)):
            return self._failed(h, build_ms, solve_ms)
        return MPCSolution(
            qp.unflatten(forces_flat),
            qp.cost(forces_flat),
            SolveStatus.OPTIMAL,
            build_ms,
            solve_ms,
            qp.predict(forces_flat),
        )

    def _failed(self, horizon: int, build_ms: float, solve_ms: float) -> MPCSolution:
        return MPCSolution(
            np.zeros((horizon, NUM_LEGS, 3)),
            float("nan"),
            SolveStatus.FAILED,
            build_ms,
            solve_ms,
            np.full((horizon, STATE_DIM), np.nan),
        )

    def _solve_qp_dense(self, qp: CondensedQP, build_ms: float) -> MPCSolution:
        """A built QP through piqp's dense solver, in friction coordinates (H_y = T^T H T)."""
        start = time.perf_counter()
        n = qp.num_forces
        t = self._transform
        h_t = (qp.hessian.reshape(3 * n, n, 3) @ t).reshape(3 * n, 3 * n)  # H T, T block-diagonal
        hessian = (t.T @ h_t.reshape(n, 3, 3 * n)).reshape(3 * n, 3 * n)
        y = self.dense_solver.solve(hessian, (qp.gradient.reshape(n, 3) @ t).reshape(-1))
        h = len(qp.x_ref)
        if y is None or not np.all(np.isfinite(y)):
            return self._failed(h, build_ms, 1e3 * (time.perf_counter() - start))
        forces_flat = (y.reshape(n, 3) @ t.T).reshape(-1)
        forces, cost, predicted = qp.unflatten(forces_flat), qp.cost(forces_flat), qp.predict(forces_flat)
        solve_ms = 1e3 * (time.perf_counter() - start)
        return MPCSolution(forces, cost, SolveStatus.OPTIMAL, build_ms, solve_ms, predicted)

    def horizon_tables(self, horizon: int, state_weights: tuple[float, ...] | None = None) -> HorizonTables:
        """The dense path's fixed part of the QP for a horizon and weight set (made once, kept)."""
        weights = tuple(self.config.state_weights if state_weights is None else state_weights)
        tables = self._tables.get((horizon, weights))
        if tables is None:
            cfg = self.config
            tables = HorizonTables(
                horizon, weights, cfg.dt_s, self.mass_kg, self._inertia_inv, cfg.force_weight, self._transform
            )
            self._tables[(horizon, weights)] = tables
        return tables

    def _solve_dense(
        self,
        x0: np.ndarray,
        x_ref: np.ndarray,
        feet_world: np.ndarray,
        contact_plan: np.ndarray,
        state_weights: tuple[float, ...] | None,
    ) -> MPCSolution:
        """Build in friction coordinates and solve with piqp's dense solver (mpc_dense)."""
        start = time.perf_counter()
        x_ref = np.asarray(x_ref, dtype=float)
        h = len(x_ref)
        problem = condense(
            self.horizon_tables(h, state_weights),
            np.asarray(x0, dtype=float),
            x_ref,
            np.asarray(feet_world, dtype=float),
            contact_plan,
        )
        return self.solve_problem(problem, 1e3 * (time.perf_counter() - start))

    def solve_problem(
        self, problem: DenseProblem, build_ms: float = 0.0, solver: PiqpDense | None = None
    ) -> MPCSolution:
        """Solve a QP built in friction coordinates (:mod:`gait_env.core.mpc_dense`).

        ``solver``: the piqp solvers to use (default :attr:`dense_solver`; the candidates
        score with :attr:`cost_solver`, whose tolerance is set for the cost).
        """
        solver = self.dense_solver if solver is None else solver
        if solver is None:
            raise ValueError("solve_problem needs the piqp dense path (solver piqp, piqp_dense=True)")
        start = time.perf_counter()
        h = len(problem.free)
        if problem.num_forces == 0:
            zero = np.zeros((h, NUM_LEGS, 3))
            return MPCSolution(zero, problem.constant, SolveStatus.NO_CONTACT, build_ms, 0.0, problem.free)
        y = solver.solve(problem.hessian, problem.gradient)
        if y is None or not np.all(np.isfinite(y)):
            return self._failed(h, build_ms, 1e3 * (time.perf_counter() - start))
        stance = problem.forces(y)
        forces = np.zeros((h, NUM_LEGS, 3))
        forces[problem.active] = stance
        cost = problem.cost(y)
        solve_ms = 1e3 * (time.perf_counter() - start)
        return MPCSolution(
            forces, cost, SolveStatus.OPTIMAL, build_ms, solve_ms, lambda: problem.predict(y, stance)
        )

    def solve(
        self,
        x0: np.ndarray,
        x_ref: np.ndarray,
        feet_world: np.ndarray,
        contact_plan: np.ndarray,
        state_weights: tuple[float, ...] | None = None,
    ) -> MPCSolution:
        """Build and solve; see :meth:`build` for the arguments."""
        if self.piqp_dense:
            return self._solve_dense(x0, x_ref, feet_world, contact_plan, state_weights)
        start = time.perf_counter()
        qp = self.build(x0, x_ref, feet_world, contact_plan, state_weights)
        build_ms = 1e3 * (time.perf_counter() - start)
        return self.solve_qp(qp, build_ms)
