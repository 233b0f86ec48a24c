r"""Gait transitions chosen by the least MPC cost (the paper's section III, eq. 16).

When the robot must change gait, every phase at which it could enter the target gait
is a candidate. Each candidate gives a contact plan (the scheduler's switch rules:
swings in progress finish, see :mod:`gait_env.core.gait.scheduler`), and the MPC scores it from
the measured state against the same body reference:

    gamma_next = argmin_{gamma in candidates} J(gamma)                        (16)

Two readings of J are offered (:class:`EvalMethod`):

``qp``
    the optimal value of the MPC QP (eq. 14) over the evaluation horizon: one target
    period (``full``) or half of it (``half``), in MPC steps rounded up.
``rollout``
    a closed-loop rollout of the MPC on its own lumped linear model: from the measured
    state, re-solve the MPC every step (over the evaluation horizon), apply the first
    forces to the linear model, and sum the stage costs
    ||x_{k+1} - x_ref,k+1||_Q^2 + alpha ||f_k||^2 over one target period.

Shared work (``qp``). The reference, the free response A_qp x0 and the constant of the
cost are the same for every candidate. The forced response of one force of step s
applied at a foot with moment arm r is affine in r (B_k = [0; 0; I_w^-1 [r]_x dt; I dt/m]),
so one condensed build with four "unit feet" per step (arms e_x, e_y, e_z and 0) gives,
for every step, a basis from which the exact B_qp column block of any (step, foot
position) is assembled by a (13 h, 3, 3) contraction. Each candidate then needs only its
own contact plan and foot positions (which do differ: a leg that lifts earlier lands at
its foothold earlier, and the footholds depend on the time to touchdown), the gather of
its columns, H = 2 (B^T Q B + alpha I), q = 2 B^T Q (A_qp x0 - X_ref), and one solve. This
is exact up to rounding (the tests compare it with a from-scratch build of each
candidate to 1e-9); nothing is approximated. On a dense path (daqp's, the default, or piqp's) the
same sharing is done in its friction coordinates (:class:`SharedCondensation`), and the
costs agree with clarabel's optimum of each from-scratch QP to 1e-9 relative. All K candidates
at once (:meth:`SharedCondensation.score`): their QPs are built in one batch
(:mod:`gait_env.core.mpc.mpc_dense_batch`) and solved one by one; their contact plans come from
:mod:`gait_env.core.gait.switch_batch` without copying the scheduler.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gait_env._moved import renamed
from gait_env.config_loader import check_range, from_dict, packaged_config, read_yaml
from gait_env.core.gait.gaits import Gait, get_gait
from gait_env.core.kernels import mpc_kernels
from gait_env.core.legs import NUM_LEGS
from gait_env.core.mpc import mpc_dense, mpc_dense_batch
from gait_env.core.mpc.convex_mpc import (
    STATE_DIM,
    CondensedQP,
    ConvexMPC,
    MPCSolution,
    SolveStatus,
    linearization_positions,
)
from gait_env.errors import ConfigError

# Guards the rounding of period / dt when the period is a whole number of MPC steps.
_STEP_ROUNDING = 1e-9


class CandidateMode(str, enum.Enum):
    """Which entry phases of the target gait are candidates."""

    GRID = "grid"  # grid_size equally spaced phases across one period
    OFFSETS = "offsets"  # as the paper's code: only the distinct phase offsets of the target gait


class EvalHorizon(str, enum.Enum):
    """Evaluation horizon: one target gait period, or half of it."""

    FULL = "full"
    HALF = "half"


class EvalMethod(str, enum.Enum):
    """How a candidate is scored (see the module docstring)."""

    QP = "qp"
    ROLLOUT = "rollout"


@dataclass(frozen=True)
class SwitchConfig:
    """How switch candidates are generated and scored.

    Attributes:
        candidates: ``grid`` (``grid_size`` phases) or ``offsets`` (the target's distinct offsets).
        grid_size: number of equally spaced entry phases across one target period (>= 2).
        horizon: evaluation horizon, ``full`` (one target period) or ``half``, in MPC steps rounded up.
        method: ``qp`` (optimal QP cost) or ``rollout`` (closed-loop rollout on the lumped model).
    """

    candidates: CandidateMode = CandidateMode.GRID
    grid_size: int = 10
    horizon: EvalHorizon = EvalHorizon.FULL
    method: EvalMethod = EvalMethod.QP

    def __post_init__(self) -> None:
        for name, kind in (("candidates", CandidateMode), ("horizon", EvalHorizon), ("method", EvalMethod)):
            value = getattr(self, name)
            if not isinstance(value, kind):
                try:
                    object.__setattr__(self, name, kind(value))
                except ValueError:
                    allowed = ", ".join(m.value for m in kind)
                    raise ConfigError(f"{name}: {value!r} is not one of {allowed}") from None
        if isinstance(self.grid_size, bool) or not isinstance(self.grid_size, (int, np.integer)):
            raise ConfigError(f"grid_size: expected an integer, got {self.grid_size!r}")
        check_range("grid_size", self.grid_size, 2, 1000)


def candidate_phases(target: Gait, config: SwitchConfig) -> np.ndarray:
    """(K,) entry phases of ``target`` in [0, 1), increasing."""
    if config.candidates is CandidateMode.OFFSETS:
        return np.array(target.distinct_offsets(), dtype=float) % 1.0
    return np.arange(config.grid_size, dtype=float) / config.grid_size


def horizon_steps(target: Gait, dt_s: float, horizon: EvalHorizon) -> int:
    """MPC steps of the evaluation horizon: one target period, or half of it, rounded up."""
    steps = target.period_s / dt_s
    if horizon is EvalHorizon.HALF:
        steps /= 2.0
    return max(1, math.ceil(steps - _STEP_ROUNDING))


@dataclass
class CandidateResult:
    """Score of one candidate entry phase.

    Attributes:
        phase: entry phase of the target gait, in [0, 1).
        total_cost: optimal MPC cost over the evaluation horizon (``qp``), or the summed
            stage costs of the rollout (``rollout``); nan if the evaluation failed.
        mean_cost: ``total_cost`` per MPC step.
        eval_ms: wall time of this candidate's evaluation, ms, including an equal share
            of the work shared by all candidates (so the sum is the whole evaluation).
        status: the solve's outcome (the worst over a rollout's solves).
    """

    phase: float
    total_cost: float
    mean_cost: float
    eval_ms: float
    status: SolveStatus

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (nan becomes None)."""
        finite = math.isfinite(self.total_cost)
        return {
            "phase": float(self.phase),
            "total_cost": float(self.total_cost) if finite else None,
            "mean_cost": float(self.mean_cost) if finite else None,
            "eval_ms": float(self.eval_ms),
            "status": self.status.value,
        }


@dataclass
class CandidateScores:
    """What :meth:`SharedCondensation.score` gives for K contact plans.

    Attributes:
        costs: (K,) optimal QP costs (eq. 14); nan where the solver failed.
        forces: (K, h, 4, 3) optimal forces, world frame, N (zero off stance and where failed).
        statuses: K solve outcomes (OPTIMAL, NO_CONTACT for a plan without stance, FAILED).
        solve_ms: (K,) wall time of each plan's solve, ms (the batched build not included).
    """

    costs: np.ndarray
    forces: np.ndarray
    statuses: list[SolveStatus]
    solve_ms: np.ndarray


class SharedCondensation:
    """The condensed QP of every contact plan over one horizon from one state (see module docstring).

    On a dense path (daqp's, the default, or piqp's) each candidate is scored by :meth:`solve`: the part of
    the QP set by the state, the reference and the yaw (:func:`mpc_dense.step_terms`) is made
    once, each plan adds its forces' blocks (:func:`mpc_dense.plan_problem`), and the MPC's
    ``cost_solver`` solves it (daqp: exact to rounding; piqp: at the gap set for the cost,
    :data:`piqp_dense.COST_GAP_ABS`). :meth:`condense`
    gives a plan's QP in the force variables, as :meth:`ConvexMPC.build` does, from the
    unit-feet basis (made on first use).

    Args:
        mpc: the MPC (its horizon must hold ``len(x_ref)`` steps).
        x0: (13,) measured state.
        x_ref: (h, 13) reference x_1 .. x_h.
    """

    def __init__(self, mpc: ConvexMPC, x0: np.ndarray, x_ref: np.ndarray) -> None:
        self.mpc = mpc
        self.x0 = np.asarray(x0, dtype=float)
        self.x_ref = np.asarray(x_ref, dtype=float)
        self._terms = None
        if mpc.dense:
            tables = mpc.horizon_tables(len(self.x_ref))
            self._terms = mpc_dense.step_terms(tables, self.x0, self.x_ref)
        self._basis_made = False

    def solve(self, feet_world: np.ndarray, contact_plan: np.ndarray) -> MPCSolution:
        """Score one contact plan (h, 4) with stance feet (h, 4, 3), world, m: the QP's optimum.

        Equals ``mpc.solve(x0, x_ref, feet_world, contact_plan)`` up to the solver's tolerance
        (the MPC's ``cost_solver``: daqp's exact optimum, or piqp at a tighter gap); a solver
        failure is status FAILED.
        """
        if self._terms is None:
            return self.mpc.solve_qp(self.condense(feet_world, contact_plan))
        start = time.perf_counter()
        problem = mpc_dense.plan_problem(self._terms, np.asarray(feet_world, dtype=float), contact_plan)
        build_ms = 1e3 * (time.perf_counter() - start)
        return self.mpc.solve_problem(problem, build_ms, self.mpc.cost_solver)

    def score(self, feet_world: np.ndarray, contact_plans: np.ndarray) -> CandidateScores:
        """Score K contact plans (K, h, 4) with stance feet (K, h, 4, 3), world, m, together.

        The same QPs and solver as :meth:`solve` per plan, built in one batch
        (:func:`mpc_dense_batch.plan_problems`) and solved one after the other (the solvers take
        one QP per call); only the cost and the forces are kept (no MPCSolution, no
        prediction). Without a dense path, :meth:`solve` per plan.
        """
        k, h = contact_plans.shape[:2]
        costs = np.full(k, np.nan)
        forces = np.zeros((k, h, NUM_LEGS, 3))
        statuses = [SolveStatus.FAILED] * k
        solve_ms = np.zeros(k)
        if self._terms is None:
            for i in range(k):
                start = time.perf_counter()
                solution = self.solve(feet_world[i], contact_plans[i])
                costs[i], forces[i], statuses[i] = solution.cost, solution.forces, solution.status
                solve_ms[i] = 1e3 * (time.perf_counter() - start)
            return CandidateScores(costs, forces, statuses, solve_ms)
        problems = mpc_dense_batch.plan_problems(self._terms, feet_world, contact_plans)
        solver = self.mpc.cost_solver
        solved = []  # (plan index, y) of the plans that solved; their forces are mapped back together
        for i, problem in enumerate(problems):
            start = time.perf_counter()
            if problem.num_forces == 0:
                costs[i], statuses[i] = problem.constant, SolveStatus.NO_CONTACT
            else:
                # A solver failure is None (or not finite): FAILED, as ConvexMPC.solve_problem.
                # The cost is finite exactly when y is (H is positive definite: an infinite or
                # nan entry of y makes y^T H y infinite or nan), so it is the one check.
                y = solver.solve(problem.hessian, problem.gradient)
                if y is not None:
                    cost = mpc_kernels.quadratic_cost(problem.hessian, problem.gradient, y) + problem.constant
                    if math.isfinite(cost):
                        costs[i], statuses[i] = cost, SolveStatus.OPTIMAL
                        solved.append((i, y))
            solve_ms[i] = 1e3 * (time.perf_counter() - start)
        if solved:
            which = np.zeros(k, dtype=bool)
            which[[i for i, _ in solved]] = True
            stance = np.concatenate([y for _, y in solved]).reshape(-1, 3) @ self._terms.tables.transform.T
            mask = np.zeros(contact_plans.shape, dtype=bool)
            mask[which] = np.asarray(contact_plans, dtype=bool)[which]
            forces[mask] = stance  # forces of the solved plans, plan by plan, step by step, leg by leg
        return CandidateScores(costs, forces, statuses, solve_ms)

    def _make_basis(self) -> None:
        mpc = self.mpc
        h = len(self.x_ref)
        # Moment arms are taken about the measured position moved on by the reference velocity.
        self.arm_origin = linearization_positions(self.x0, self.x_ref, mpc.config.dt_s)  # (h, 3)
        unit_feet = np.repeat(self.arm_origin[:, None, :], NUM_LEGS, axis=1)
        unit_feet[:, :3] += np.eye(3)[None]  # "legs" 0..2: arms e_x, e_y, e_z; "leg" 3: arm 0
        basis = mpc.build(self.x0, self.x_ref, unit_feet, np.ones((h, NUM_LEGS), dtype=bool))
        # Rows of B_qp^T per (step, unit foot, force axis): (h, 4, 3, 13 h).
        rows = basis.b_qp.T.reshape(h, NUM_LEGS, 3, h * STATE_DIM)
        self._bt_zero_arm = np.ascontiguousarray(rows[:, 3])  # (h, 3, 13h): the arm-free part
        # (h, 3 arm axes, 3 * 13h): the change per metre of arm along each axis.
        self._bt_per_arm = np.ascontiguousarray((rows[:, :3] - rows[:, 3:]).reshape(h, 3, 3 * h * STATE_DIM))
        self.free_response = basis.free_response
        self._residual = basis.free_response.reshape(-1) - self.x_ref.reshape(-1)
        self._q_diag = mpc._q_diag[: STATE_DIM * h]
        self._q_residual = self._q_diag * self._residual
        self.constant = basis.constant
        self._basis_made = True

    def condense(self, feet_world: np.ndarray, contact_plan: np.ndarray) -> CondensedQP:
        """The condensed QP of one contact plan (h, 4) with stance feet (h, 4, 3), world, m.

        Equals ``mpc.build(x0, x_ref, feet_world, contact_plan)`` up to rounding.
        """
        if not self._basis_made:
            self._make_basis()
        active = np.asarray(contact_plan, dtype=bool)
        h = len(self.x_ref)
        feet_world = np.broadcast_to(feet_world, (h, NUM_LEGS, 3))
        step_of = np.nonzero(active)[0]
        arms = feet_world[active] - self.arm_origin[step_of]  # (n, 3)
        n = len(step_of)
        bt = (arms[:, None, :] @ self._bt_per_arm[step_of]).reshape(n, 3, h * STATE_DIM)
        bt += self._bt_zero_arm[step_of]
        bt = bt.reshape(3 * n, h * STATE_DIM)  # B_qp^T
        bt_q = bt * self._q_diag
        hessian = bt_q @ bt.T
        hessian *= 2.0
        hessian[np.diag_indices_from(hessian)] += 2.0 * self.mpc.config.force_weight
        gradient = 2.0 * (bt @ self._q_residual)
        return CondensedQP(
            self.free_response, bt.T, active, self.x0, self.x_ref, hessian, gradient, self.constant
        )


def rollout_feet(plan: np.ndarray, feet: np.ndarray, period_s: float, vel_world: np.ndarray) -> np.ndarray:
    """(n, 4, 3) stance-foot positions over a long plan: touchdown m of a leg lands m - 1
    strides (one target period of reference motion each) beyond its first foothold.

    ``feet`` is :meth:`LocomotionController.plan_horizon`'s (one foothold per leg).
    """
    stance = plan.astype(np.int8)
    touchdowns = np.cumsum(np.diff(stance, axis=0, prepend=stance[:1]) > 0, axis=0)  # (n, 4)
    strides = np.maximum(touchdowns - 1, 0)
    return feet + strides[..., None] * (period_s * np.asarray(vel_world) * np.array([1.0, 1.0, 0.0]))


def count_failures(results: list[CandidateResult] | None) -> int:
    """How many candidates' evaluations failed (0 for None: not evaluated)."""
    return 0 if results is None else sum(r.status is SolveStatus.FAILED for r in results)


def _finite_costs(results: list[CandidateResult]) -> np.ndarray:
    return np.array(
        [
            r.total_cost if r.status is not SolveStatus.FAILED and math.isfinite(r.total_cost) else np.inf
            for r in results
        ]
    )


def argmin_candidate(results: list[CandidateResult]) -> int:
    """Index of the least total cost (eq. 16); failed candidates count as +inf.

    Ties go to the first. Raises ValueError for an empty list.
    """
    if not results:
        raise ValueError("no candidates")
    return int(np.argmin(_finite_costs(results)))


def argmax_candidate(results: list[CandidateResult]) -> int:
    """Index of the greatest finite total cost (the worst candidate that solved); 0 if none solved."""
    if not results:
        raise ValueError("no candidates")
    costs = _finite_costs(results)
    costs = np.where(np.isfinite(costs), costs, -np.inf)
    return int(np.argmax(costs))


@dataclass(frozen=True)
class SpeedGaitSchedule:
    """The commanded speed picks the desired gait (the paper's section III).

    Attributes:
        gaits: gait names from slow to fast.
        upper_speeds_m_s: gait i is desired up to ``upper_speeds_m_s[i]`` (|forward speed|,
            m/s, increasing); the last gait above the last threshold.
        hysteresis_m_s: a current gait is left only once the speed is past its own
            range by more than this, m/s (so a speed at a threshold does not flip gaits).
    """

    # Not as the paper's code (trot to 2 m/s, gallop to 3, bound above): in MuJoCo this robot's
    # bound holds 1 to 2.5 m/s and its gallop 1.5 to 3 m/s, and gallop to bound falls at
    # 2.5 m/s and above, while trot/bound at 1.4-1.8 m/s and bound/gallop at 2.1-2.5 m/s
    # hold both ways (20 s runs, two seeds each).
    gaits: tuple[str, ...] = ("trot", "bound", "gallop")
    upper_speeds_m_s: tuple[float, ...] = (1.6, 2.3)
    hysteresis_m_s: float = 0.1

    def __post_init__(self) -> None:
        if len(self.gaits) < 1:
            raise ConfigError("gaits: needs at least one gait")
        for name in self.gaits:
            get_gait(name)
        if len(self.upper_speeds_m_s) != len(self.gaits) - 1:
            raise ConfigError(
                f"upper_speeds_m_s needs {len(self.gaits) - 1} values (one fewer than gaits), "
                f"got {len(self.upper_speeds_m_s)}"
            )
        for i, speed in enumerate(self.upper_speeds_m_s):
            check_range(f"upper_speeds_m_s[{i}]", speed, 0.0, 100.0)
        if any(b <= a for a, b in zip(self.upper_speeds_m_s[:-1], self.upper_speeds_m_s[1:], strict=True)):
            raise ConfigError(f"upper_speeds_m_s must increase, got {list(self.upper_speeds_m_s)}")
        check_range("hysteresis_m_s", self.hysteresis_m_s, 0.0, 10.0)

    def _index(self, speed: float) -> int:
        return int(np.searchsorted(np.asarray(self.upper_speeds_m_s), speed, side="left"))

    def desired_gait(self, speed_m_s: float, current: str | None = None) -> str:
        """The gait for forward speed ``speed_m_s`` (its magnitude counts), given the current gait."""
        speed = abs(float(speed_m_s))
        if current in self.gaits:
            i = self.gaits.index(current)
            low = self.upper_speeds_m_s[i - 1] if i > 0 else -math.inf
            high = self.upper_speeds_m_s[i] if i < len(self.upper_speeds_m_s) else math.inf
            if low - self.hysteresis_m_s <= speed <= high + self.hysteresis_m_s:
                return current
        return self.gaits[self._index(speed)]


@dataclass(frozen=True)
class SwitchSettings:
    """The contents of ``configs/transitions.yaml``: candidate settings and the speed schedule."""

    transition: SwitchConfig = field(default_factory=SwitchConfig)
    schedule: SpeedGaitSchedule = field(default_factory=SpeedGaitSchedule)


TRANSITIONS_FILE = packaged_config("transitions.yaml")


def load_switch_settings(path: str | Path | None = None) -> SwitchSettings:
    """Defaults overridden by a YAML file (default: the packaged ``configs/transitions.yaml``)."""
    path = TRANSITIONS_FILE if path is None else Path(path)
    return from_dict(SwitchSettings, read_yaml(path), source=str(path))


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
