r"""The convex MPC: builds the QP of :mod:`gait_env.core.mpc.condensed_qp` and solves it.

The QP, with the state, the dynamics, the cost and the constraints it is made of (the paper's eq. 5
to 15), is stated in :mod:`gait_env.core.mpc.condensed_qp`; its settings are
:class:`~gait_env.core.mpc.mpc_config.MPCConfig`. Here: :class:`ConvexMPC`, which solves it, and
the result of a solve (:class:`MPCSolution`, :class:`SolveStatus`).

The solver is named explicitly; every solve returns a status. The default, ``daqp``, and
``piqp`` take a fast path: the same QP written in friction coordinates and condensed from
tables kept per horizon (:mod:`gait_env.core.mpc.mpc_dense`), passed to the solver directly.
daqp's dual active-set method (:mod:`gait_env.core.mpc.daqp_dense`) ends on an exact optimum
(its forces within 1.4e-5 N of clarabel's at 1e-12) and is the faster; piqp's dense interior point
(:mod:`gait_env.core.mpc.piqp_dense`) is within its stated ``piqp_dense.FORCE_BOUND_N``. Every
other solver, and either of these with ``dense=False``, goes through qpsolvers from
:meth:`ConvexMPC.build`.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gait_env.core.kernels import mpc_kernels
from gait_env.core.legs import NUM_LEGS
from gait_env.core.mpc.condensed_qp import CondensedQP, FrictionPyramid, condense_qp
from gait_env.core.mpc.daqp_dense import DaqpDense
from gait_env.core.mpc.lumped_model import (
    STATE_DIM,
    linearization_positions,
    rollout,
    stage_cost_terms,
    step_matrices,
)
from gait_env.core.mpc.mpc_config import (
    CHEETAH_STATE_WEIGHTS,
    DEFAULT_STATE_WEIGHTS,
    SOLVER_OPTIONS,
    MPCConfig,
)
from gait_env.core.mpc.mpc_dense import DenseProblem, HorizonTables, condense, friction_transform
from gait_env.core.mpc.piqp_dense import COST_GAP_ABS, PiqpDense
from gait_env.core.mpc.torque_caps import first_step_caps

# Solvers with a dense path of their own (ConvexMPC's ``dense``): any other goes through qpsolvers.
DENSE_SOLVERS = ("daqp", "piqp")
DenseSolver = DaqpDense | PiqpDense

# The lumped model's definitions, the settings and the condensed QP are imported from here
# across the project.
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


class ConvexMPC:
    """Builds and solves the condensed convex MPC of one lumped rigid body.

    Args:
        mass_kg: lumped mass, kg (read from the robot model).
        inertia_body: (3, 3) lumped rotational inertia about the COM, body frame, kg m^2.
        config: MPC settings.
        dense: with solver ``daqp`` or ``piqp``, pose the QP in friction coordinates from
            tables kept per horizon (:mod:`gait_env.core.mpc.mpc_dense`) and call the solver
            directly (:mod:`gait_env.core.mpc.daqp_dense`, :mod:`gait_env.core.mpc.piqp_dense`);
            False: build with :meth:`build` and solve through qpsolvers like every other
            solver (the bench's baseline).
    """

    def __init__(
        self, mass_kg: float, inertia_body: np.ndarray, config: MPCConfig, *, dense: bool = True
    ) -> None:
        self.mass_kg = float(mass_kg)
        self.inertia_body = np.asarray(inertia_body, dtype=float)
        self.config = config
        self.dense = dense and config.solver in DENSE_SOLVERS
        self.dense_solver: DenseSolver | None = None  # the dense path's solver, with its solve counts
        self.cost_solver: DenseSolver | None = None  # the same, where the cost is the result
        if self.dense:
            self._transform = friction_transform(config.mu)
            if config.solver == "daqp":  # exact to rounding: one solver serves both
                self.dense_solver = self.cost_solver = DaqpDense(config.mu, config.fz_max_n)
            else:
                self.dense_solver = PiqpDense(config.mu, config.fz_max_n)
                self.cost_solver = PiqpDense(
                    config.mu, config.fz_max_n, gap_abs=COST_GAP_ABS, relax_first=False
                )
            self._tables: dict[tuple[int, tuple[float, ...]], HorizonTables] = {}
        h = config.horizon_steps
        self._q_diag = np.tile(np.append(np.asarray(config.state_weights, dtype=float), 0.0), h)
        self._pyramid = FrictionPyramid(config.mu, config.fz_max_n, NUM_LEGS * h)
        self._solver_options = SOLVER_OPTIONS[config.solver]
        self._inertia_inv = np.linalg.inv(self.inertia_body)

    def stacked_weights(self, horizon: int, state_weights: tuple[float, ...] | None = None) -> np.ndarray:
        """(13 h,) diagonal of Q over a horizon (0 for the gravity state)."""
        if state_weights is None and horizon == self.config.horizon_steps:
            return self._q_diag
        weights = self.config.state_weights if state_weights is None else state_weights
        return np.tile(np.append(np.asarray(weights, dtype=float), 0.0), horizon)

    def build(
        self,
        x0: np.ndarray,
        x_ref: np.ndarray,
        feet_world: np.ndarray,
        contact_plan: np.ndarray,
        state_weights: tuple[float, ...] | None = None,
    ) -> CondensedQP:
        """Condense the MPC over the horizon (:func:`~gait_env.core.mpc.condensed_qp.condense_qp`
        with this MPC's body and settings).

        Args:
            x0: (13,) measured state (x0[12] = -9.81).
            x_ref: (h, 13) reference for x_1 .. x_h.
            feet_world: (h, 4, 3) or (4, 3) foot positions (stance points) over the horizon, m.
            contact_plan: (h, 4) bool, True where a foot is in stance at step k.
            state_weights: (12,) diagonal of Q for this problem; None: the config's.
        """
        return condense_qp(
            x0,
            x_ref,
            feet_world,
            contact_plan,
            dt_s=self.config.dt_s,
            mass_kg=self.mass_kg,
            inertia_inv=self._inertia_inv,
            q_diag=self.stacked_weights(len(x_ref), state_weights),
            force_weight=self.config.force_weight,
        )

    def constraints(self, num_forces: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """G, h of the friction pyramid (G f <= h) and the bounds lb, ub for ``num_forces`` forces
        (:meth:`~gait_env.core.mpc.condensed_qp.FrictionPyramid.constraints`)."""
        return self._pyramid.constraints(num_forces)

    def solve_qp(
        self, qp: CondensedQP, build_ms: float = 0.0, fz_caps: np.ndarray | None = None
    ) -> MPCSolution:
        """Solve a built QP with the configured solver.

        ``fz_caps``: (n,) each stance force's own normal-force cap, N, at most ``fz_max_n``
        (None: ``fz_max_n`` for all; :func:`gait_env.core.mpc.torque_caps.first_step_caps`).
        """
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
        if self.dense:
            return self._solve_qp_dense(qp, build_ms, fz_caps)
        # Imported here, not at the top: qpsolvers (with scipy.sparse) costs 0.28 s at import,
        # and the default dense path never calls it (every process start pays an import).
        import qpsolvers

        g, h_vec, lb, ub = self.constraints(n)
        if fz_caps is not None:
            lb, ub = lb.copy(), ub.copy()  # the pyramid's cached bounds serve every solve of this size
            ub[2::3] = fz_caps
            ub[0::3] = ub[1::3] = self.config.mu * fz_caps
            lb[0::3] = lb[1::3] = -self.config.mu * fz_caps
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

    def _solve_qp_dense(self, qp: CondensedQP, build_ms: float, fz_caps: np.ndarray | None) -> MPCSolution:
        """A built QP through the dense path's solver, in friction coordinates (H_y = T^T H T)."""
        start = time.perf_counter()
        n = qp.num_forces
        t = self._transform
        h_t = (qp.hessian.reshape(3 * n, n, 3) @ t).reshape(3 * n, 3 * n)  # H T, T block-diagonal
        hessian = (t.T @ h_t.reshape(n, 3, 3 * n)).reshape(3 * n, 3 * n)
        y = self.dense_solver.solve(hessian, (qp.gradient.reshape(n, 3) @ t).reshape(-1), fz_caps)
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
        fz_caps: np.ndarray | None,
    ) -> MPCSolution:
        """Build in friction coordinates (mpc_dense) and solve with the dense path's solver."""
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
        return self.solve_problem(problem, 1e3 * (time.perf_counter() - start), fz_caps=fz_caps)

    def solve_problem(
        self,
        problem: DenseProblem,
        build_ms: float = 0.0,
        solver: DenseSolver | None = None,
        fz_caps: np.ndarray | None = None,
    ) -> MPCSolution:
        """Solve a QP built in friction coordinates (:mod:`gait_env.core.mpc.mpc_dense`).

        ``solver``: the dense solver to use (default :attr:`dense_solver`; the candidates
        score with :attr:`cost_solver`, whose tolerance is set for the cost). ``fz_caps``: as
        in :meth:`solve_qp`.
        """
        solver = self.dense_solver if solver is None else solver
        if solver is None:
            raise ValueError("solve_problem needs the dense path (solver daqp or piqp, dense=True)")
        start = time.perf_counter()
        h = len(problem.free)
        if problem.num_forces == 0:
            zero = np.zeros((h, NUM_LEGS, 3))
            return MPCSolution(zero, problem.constant, SolveStatus.NO_CONTACT, build_ms, 0.0, problem.free)
        y = solver.solve(problem.hessian, problem.gradient, fz_caps)
        if y is not None:
            # One compiled call: the forces (all steps and legs, and in stance), the cost, the check.
            forces, stance = np.zeros((h, NUM_LEGS, 3)), np.empty((problem.num_forces, 3))
            cost, finite = mpc_kernels.solution_kernel(
                y, problem.hessian, problem.gradient, problem.active, problem.tables.transform, forces, stance
            )
        if y is None or not finite:
            return self._failed(h, build_ms, 1e3 * (time.perf_counter() - start))
        cost += problem.constant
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
        first_step_fz_max: np.ndarray | None = None,
    ) -> MPCSolution:
        """Build and solve; see :meth:`build` for the arguments.

        ``first_step_fz_max``: (4,) normal-force caps of the first step's feet, N, below
        ``fz_max_n`` (:func:`gait_env.core.mpc.torque_caps.stance_force_caps`; None: ``fz_max_n``).
        The later steps keep ``fz_max_n``: only the first step's forces are applied.
        """
        caps = None
        if first_step_fz_max is not None:
            caps = first_step_caps(contact_plan, first_step_fz_max, self.config.fz_max_n)
        if self.dense:
            return self._solve_dense(x0, x_ref, feet_world, contact_plan, state_weights, caps)
        start = time.perf_counter()
        qp = self.build(x0, x_ref, feet_world, contact_plan, state_weights)
        build_ms = 1e3 * (time.perf_counter() - start)
        return self.solve_qp(qp, build_ms, caps)
