"""The dense paths (daqp's, the default, and piqp's): the same QP as ConvexMPC.build, forces
within the stated bound of clarabel's."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest
import qpsolvers
from conftest import INERTIA_BODY, MASS_KG, random_problem, standing_state

from gait_env.core.gait.gaits import default_library
from gait_env.core.mpc import mpc_dense
from gait_env.core.mpc.convex_mpc import ConvexMPC, MPCConfig, SolveStatus
from gait_env.core.mpc.daqp_dense import DaqpDense
from gait_env.core.mpc.mpc_dense import condense
from gait_env.core.mpc.piqp_dense import FORCE_BOUND_N, PiqpDense

CONFIG = MPCConfig()
PIQP_CONFIG = dataclasses.replace(CONFIG, solver="piqp")
# daqp ends on an exact optimum of its active set: its forces lie within clarabel's own error at
# 1e-12 (sqrt(1e-12 / alpha) = 1.6e-4 N along the flattest direction; measured 1.4e-5 N on 100
# of these problems).
DAQP_FORCE_BOUND_N = 1e-4
FORCE_BOUNDS_N = {"daqp": DAQP_FORCE_BOUND_N, "piqp": FORCE_BOUND_N}
CLARABEL_TIGHT = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}
needs_clarabel = pytest.mark.skipif(
    "clarabel" not in qpsolvers.available_solvers,
    reason="qpsolvers lacks clarabel (pip install -e .[solvers])",
)


@pytest.fixture()
def mpc() -> ConvexMPC:
    return ConvexMPC(MASS_KG, INERTIA_BODY, CONFIG)


@pytest.fixture()
def piqp_mpc() -> ConvexMPC:
    return ConvexMPC(MASS_KG, INERTIA_BODY, PIQP_CONFIG)


@pytest.fixture(params=["daqp", "piqp"])
def dense_mpc(request: pytest.FixtureRequest) -> ConvexMPC:
    """The MPC on each dense path (``.config.solver`` names it)."""
    return ConvexMPC(MASS_KG, INERTIA_BODY, dataclasses.replace(CONFIG, solver=request.param))


def test_the_default_is_daqps_dense_path(mpc: ConvexMPC) -> None:
    assert mpc.dense and isinstance(mpc.dense_solver, DaqpDense)
    assert mpc.cost_solver is mpc.dense_solver  # exact to rounding: no tighter solver for the cost


def _weights_of_every_gait() -> list[tuple[float, ...] | None]:
    tuned = [g.tuning.mpc_state_weights for g in default_library().values()]
    return [None, *sorted({w for w in tuned if w is not None})]


def _to_y(mpc: ConvexMPC, matrix: np.ndarray) -> np.ndarray:
    """(3n, 3n) T^T H T or (3n,) T^T q: the original QP in friction coordinates."""
    n = matrix.shape[0] // 3
    t_big = np.kron(np.eye(n), mpc_dense.friction_transform(mpc.config.mu))
    return t_big.T @ matrix @ t_big if matrix.ndim == 2 else t_big.T @ matrix


@pytest.mark.parametrize("horizon", [6, 10, 16])
def test_condensation_equals_the_build(mpc: ConvexMPC, rng: np.random.Generator, horizon: int) -> None:
    """H, q, the constant and the prediction equal ConvexMPC.build's, written in y, to rounding."""
    for weights in _weights_of_every_gait():
        for _ in range(5):
            p = random_problem(rng, horizon=horizon)
            qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan, weights)
            dense = condense(mpc.horizon_tables(horizon, weights), p.x0, p.x_ref, p.feet, p.plan)
            h_y = _to_y(mpc, qp.hessian)
            np.testing.assert_allclose(dense.hessian, h_y, rtol=0, atol=1e-12 * np.abs(h_y).max())
            q_y = _to_y(mpc, qp.gradient)
            np.testing.assert_allclose(dense.gradient, q_y, rtol=0, atol=1e-12 * np.abs(q_y).max())
            assert dense.constant == pytest.approx(qp.constant, rel=1e-12)
            y = rng.normal(0.0, 1.0, 3 * qp.num_forces)
            forces = dense.forces(y)
            np.testing.assert_allclose(dense.predict(y, forces), qp.predict(forces.reshape(-1)), atol=1e-9)
            assert dense.cost(y) == pytest.approx(qp.cost(forces.reshape(-1)), rel=1e-9)


def test_feet_given_once_for_the_horizon(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    p = random_problem(rng)
    qp = mpc.build(p.x0, p.x_ref, p.feet[0], p.plan)
    dense = condense(mpc.horizon_tables(10), p.x0, p.x_ref, p.feet[0], p.plan)
    np.testing.assert_allclose(dense.hessian, _to_y(mpc, qp.hessian), rtol=1e-12, atol=1e-12)


@needs_clarabel
@pytest.mark.parametrize("horizon", [10, 16])
def test_forces_within_the_stated_bound_of_clarabel(
    dense_mpc: ConvexMPC, rng: np.random.Generator, horizon: int
) -> None:
    """Each dense path's forces lie within its bound (2-norm) of clarabel's at 1e-12; the
    pyramid and the bounds hold to 1e-6 N; the cost agrees to 1e-7."""
    mpc = dense_mpc
    bound = FORCE_BOUNDS_N[mpc.config.solver]
    mu, fz_max = CONFIG.mu, CONFIG.fz_max_n
    for _ in range(25):
        p = random_problem(rng, horizon=horizon)
        sol = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
        assert sol.status is SolveStatus.OPTIMAL
        qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan)
        g, h_vec, lb, ub = mpc.constraints(qp.num_forces)
        reference = qpsolvers.solve_qp(
            qp.hessian, qp.gradient, g, h_vec, lb=lb, ub=ub, solver="clarabel", **CLARABEL_TIGHT
        )
        mine = sol.forces[p.plan].reshape(-1)
        assert np.linalg.norm(mine - reference) <= bound
        assert sol.cost == pytest.approx(qp.cost(reference), rel=1e-7, abs=1e-9)
        f = sol.forces
        assert np.all(np.abs(f[..., :2]) <= mu * f[..., 2:] + 1e-6)
        assert np.all((f[..., 2] >= -1e-6) & (f[..., 2] <= fz_max + 1e-6))
        np.testing.assert_allclose(sol.predicted_states, qp.predict(mine), atol=1e-9)


@needs_clarabel
@pytest.mark.parametrize("solver", ["daqp", "piqp"])
def test_a_binding_dropped_face_is_solved_again_with_its_rows(solver: str) -> None:
    """Braking hard (reference at rest, body at 1.5 m/s) presses f_x = -mu f_z, a face that is a
    row, not a bound: piqp's relaxed solve drops it and solves again with the rows; both
    dense paths give clarabel's optimum."""
    mpc = ConvexMPC(MASS_KG, INERTIA_BODY, dataclasses.replace(CONFIG, solver=solver))
    x0 = standing_state()
    x0[9] = 1.5
    h = CONFIG.horizon_steps
    x_ref = np.tile(standing_state(), (h, 1))
    feet = x0[3:6] + np.array(
        [[0.19, -0.11, -0.29], [0.19, 0.11, -0.29], [-0.19, -0.11, -0.29], [-0.19, 0.11, -0.29]]
    )
    feet[:, 2] = 0.0
    plan = np.ones((h, 4), dtype=bool)
    before = mpc.dense_solver.second_solves if solver == "piqp" else None
    sol = mpc.solve(x0, x_ref, feet, plan)
    if solver == "piqp":  # its relaxed solve missed the face (daqp has the rows from the start)
        assert mpc.dense_solver.second_solves == before + 1
    f = sol.forces
    assert np.isclose(f[..., 0], -CONFIG.mu * f[..., 2], atol=1e-4).any()  # the face binds
    assert np.all(np.abs(f[..., 0]) <= CONFIG.mu * f[..., 2] + 1e-6)
    qp = mpc.build(x0, x_ref, feet, plan)
    g, h_vec, lb, ub = mpc.constraints(qp.num_forces)
    reference = qpsolvers.solve_qp(
        qp.hessian, qp.gradient, g, h_vec, lb=lb, ub=ub, solver="clarabel", **CLARABEL_TIGHT
    )
    assert np.linalg.norm(f[plan].reshape(-1) - reference) <= FORCE_BOUNDS_N[solver]


def test_daqp_solve_depends_on_its_qp_only(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    """daqp starts each solve afresh: the same problem after others, or on a copy or a pickled
    MPC, gives the same bits."""
    p = random_problem(rng)
    first = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
    for _ in range(3):
        other = random_problem(rng)
        mpc.solve(other.x0, other.x_ref, other.feet, other.plan)
    np.testing.assert_array_equal(mpc.solve(p.x0, p.x_ref, p.feet, p.plan).forces, first.forces)
    copied = copy.deepcopy(mpc)
    np.testing.assert_array_equal(copied.solve(p.x0, p.x_ref, p.feet, p.plan).forces, first.forces)
    restored = pickle.loads(pickle.dumps(mpc))
    np.testing.assert_array_equal(restored.solve(p.x0, p.x_ref, p.feet, p.plan).forces, first.forces)


def test_one_solver_per_problem_size_and_no_history(piqp_mpc: ConvexMPC, rng: np.random.Generator) -> None:
    """piqp's solver objects are kept per number of stance forces, and a solve depends on its
    QP only: the same problem after others, or on a copy of the MPC, gives the same bits."""
    mpc = piqp_mpc
    p = random_problem(rng)
    first = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
    size = 3 * int(p.plan.sum())
    solver = mpc.dense_solver._relaxed[size][0]
    for _ in range(3):
        other = random_problem(rng)
        mpc.solve(other.x0, other.x_ref, other.feet, other.plan)
    again = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
    assert mpc.dense_solver._relaxed[size][0] is solver
    np.testing.assert_array_equal(again.forces, first.forces)
    copied = copy.deepcopy(mpc)
    np.testing.assert_array_equal(copied.solve(p.x0, p.x_ref, p.feet, p.plan).forces, first.forces)
    restored = pickle.loads(pickle.dumps(mpc))
    np.testing.assert_array_equal(restored.solve(p.x0, p.x_ref, p.feet, p.plan).forces, first.forces)


def test_solve_qp_of_a_built_qp_matches_solve(dense_mpc: ConvexMPC, rng: np.random.Generator) -> None:
    """A CondensedQP (the candidates' shared condensation) goes through the same dense solver."""
    mpc = dense_mpc
    for _ in range(5):
        p = random_problem(rng)
        a = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
        b = mpc.solve_qp(mpc.build(p.x0, p.x_ref, p.feet, p.plan))
        assert b.status is SolveStatus.OPTIMAL
        assert b.cost == pytest.approx(a.cost, rel=1e-7)
        assert np.linalg.norm((a.forces - b.forces).reshape(-1)) <= 2 * FORCE_BOUNDS_N[mpc.config.solver]


def test_the_qpsolvers_path_stays_available(rng: np.random.Generator) -> None:
    through = ConvexMPC(MASS_KG, INERTIA_BODY, CONFIG, dense=False)
    assert not through.dense
    other = ConvexMPC(MASS_KG, INERTIA_BODY, dataclasses.replace(CONFIG, solver="clarabel"))
    assert not other.dense  # only daqp and piqp have a dense path
    p = random_problem(rng)
    assert through.solve(p.x0, p.x_ref, p.feet, p.plan).status is SolveStatus.OPTIMAL


@pytest.mark.parametrize("kind", [DaqpDense, PiqpDense])
def test_a_dense_solver_alone_keeps_the_pyramid(kind: type) -> None:
    """One foot pushed sideways hard ends on the face f_y = mu f_z (a row in y), at the point of
    that face nearest the unconstrained optimum (a known answer: the projection of (0, 80, 50)
    onto the plane f_y = 0.4 f_z, whose normal is (0, 1, -0.4))."""
    solver = kind(mu=0.4, fz_max_n=100.0)
    t = mpc_dense.friction_transform(0.4)
    hessian_f = np.eye(3)
    target = np.array([0.0, 80.0, 50.0])  # the unconstrained optimum
    y = solver.solve(t.T @ hessian_f @ t, -t.T @ target)
    f = t @ y
    normal = np.array([0.0, 1.0, -0.4])
    expected = target - (target @ normal) / (normal @ normal) * normal
    np.testing.assert_allclose(f, expected, atol=1e-4)
    assert f[1] == pytest.approx(0.4 * f[2], abs=1e-6)
    if kind is PiqpDense:  # the relaxed solve left the face: solved again with the rows
        assert solver.second_solves == 1


def test_daqp_dense_caps_the_normal_force() -> None:
    """A foot pushed down harder than f_max stops at f_max (a bound in y), and a QP whose optimum
    is inside the pyramid is solved exactly (the known answer, to rounding)."""
    solver = DaqpDense(mu=0.4, fz_max_n=100.0)
    t = mpc_dense.friction_transform(0.4)
    h_y = t.T @ t
    f = t @ solver.solve(h_y, -t.T @ np.array([10.0, -5.0, 300.0]))
    np.testing.assert_allclose(f, [10.0, -5.0, 100.0], atol=1e-6)
    f = t @ solver.solve(h_y, -t.T @ np.array([10.0, -5.0, 60.0]))
    np.testing.assert_allclose(f, [10.0, -5.0, 60.0], rtol=0, atol=1e-9)


def test_horizon_tables_from_the_cache_are_a_fresh_build() -> None:
    """A second MPC's tables (the inertia-free part from the process cache) are the first build's
    bit for bit, arrays of their own (scratch buffers included), with this MPC's inertia."""
    transform = mpc_dense.friction_transform(CONFIG.mu)
    weights = tuple(CONFIG.state_weights)
    mpc_dense._fixed_tables.cache_clear()
    first = mpc_dense.HorizonTables(
        10, weights, CONFIG.dt_s, MASS_KG, np.linalg.inv(INERTIA_BODY), 1e-5, transform
    )
    other_inertia = np.linalg.inv(INERTIA_BODY * 1.1)
    second = mpc_dense.HorizonTables(10, weights, CONFIG.dt_s, MASS_KG, other_inertia, 1e-5, transform)
    assert mpc_dense._fixed_tables.cache_info().hits == 1
    fresh = mpc_dense.HorizonTables(10, weights, CONFIG.dt_s, MASS_KG, other_inertia, 1e-5, transform)
    mpc_dense._fixed_tables.cache_clear()
    rebuilt = mpc_dense.HorizonTables(10, weights, CONFIG.dt_s, MASS_KG, other_inertia, 1e-5, transform)
    for name, value in vars(rebuilt).items():
        if isinstance(value, np.ndarray) and name != "in_buffer":  # in_buffer: uninitialised scratch
            np.testing.assert_array_equal(getattr(second, name), value)
    cached = mpc_dense._fixed_tables(10, weights, CONFIG.dt_s, MASS_KG, 1e-5, transform.tobytes())
    for name, table in cached.items():
        assert not np.shares_memory(getattr(second, name), table)
        assert not np.shares_memory(getattr(second, name), getattr(fresh, name))
    assert not np.array_equal(first.inertia_basis, second.inertia_basis)
