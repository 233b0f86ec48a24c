"""The compiled dense build (mpc_kernels) against its numpy twins (gait_env.core.twins), to rounding.

Independent checks: the numpy twins (``*_twin``) are the first implementation, written with
numpy's array algebra (the affine table, einsum, gathers); the kernels are scalar loops written
from the formulas. test_mpc_dense.py holds both to ConvexMPC.build.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import INERTIA_BODY, MASS_KG, random_problem

from gait_env.core import twins
from gait_env.core.gait.gaits import default_library
from gait_env.core.kernels import mpc_kernels
from gait_env.core.mpc import mpc_dense
from gait_env.core.mpc.convex_mpc import ConvexMPC, MPCConfig
from gait_env.core.mpc.mpc_dense_batch import plan_problems
from gait_env.core.mpc.piqp_dense import RELAXED_SLACK_N

CONFIG = MPCConfig()
TERM_FIELDS = ("free", "origins", "inertia_inv", "theta_gain", "weighted_ang", "grad_ang", "grad_lin_y")


@pytest.fixture()
def mpc() -> ConvexMPC:
    return ConvexMPC(MASS_KG, INERTIA_BODY, CONFIG)


def _close(got: np.ndarray, want: np.ndarray, rel: float = 1e-13) -> None:
    """Equal to rounding: every entry within rel of the array's largest entry."""
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=0, atol=rel * max(np.abs(want).max(), 1e-300))


def _weights() -> list[tuple[float, ...] | None]:
    tuned = {g.tuning.mpc_state_weights for g in default_library().values()} - {None}
    return [None, *sorted(tuned)]


@pytest.mark.parametrize("horizon", [1, 6, 10, 16])
def test_step_terms_kernel_equals_numpy(mpc: ConvexMPC, rng: np.random.Generator, horizon: int) -> None:
    for weights in _weights():
        tables = mpc.horizon_tables(horizon, weights)
        for _ in range(4):
            p = random_problem(rng, horizon=horizon)
            got = mpc_dense.step_terms(tables, p.x0, p.x_ref)
            want = twins.step_terms_twin(tables, p.x0, p.x_ref)
            for name in TERM_FIELDS:
                _close(getattr(got, name), getattr(want, name))
            assert got.constant == pytest.approx(want.constant, rel=1e-13)


@pytest.mark.parametrize("horizon", [6, 10, 16])
def test_plan_kernel_equals_numpy(mpc: ConvexMPC, rng: np.random.Generator, horizon: int) -> None:
    """H, q, S and the forces' order; feet per step or once for the horizon; H exactly symmetric."""
    tables = mpc.horizon_tables(horizon)
    for i in range(10):
        p = random_problem(rng, horizon=horizon)
        feet = p.feet[0] if i % 3 == 0 else p.feet
        terms = twins.step_terms_twin(tables, p.x0, p.x_ref)
        got = mpc_dense.plan_problem(terms, feet, p.plan)
        want = twins.plan_problem_twin(terms, feet, p.plan)
        np.testing.assert_array_equal(got.step_of, want.step_of)
        _close(got.hessian, want.hessian)
        _close(got.gradient, want.gradient)
        _close(got.angular, want.angular)
        np.testing.assert_array_equal(got.hessian, got.hessian.T)


def test_batch_kernel_equals_numpy_per_plan(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    horizon = 10
    problems = [random_problem(rng, horizon) for _ in range(6)]
    feet = np.array([p.feet for p in problems])
    plans = np.array([p.plan for p in problems])
    plans[3] = False  # an empty QP among them
    terms = mpc_dense.step_terms(mpc.horizon_tables(horizon), problems[0].x0, problems[0].x_ref)
    batched = plan_problems(terms, feet, plans)
    for problem, foot, plan in zip(batched, feet, plans, strict=True):
        want = twins.plan_problem_twin(terms, foot, plan)
        np.testing.assert_array_equal(problem.step_of, want.step_of)
        if want.num_forces:
            _close(problem.hessian, want.hessian)
            _close(problem.gradient, want.gradient)
            _close(problem.angular, want.angular)
    assert batched[3].num_forces == 0 and batched[3].hessian.shape == (0, 0)


@pytest.mark.parametrize("horizon", [6, 16])
def test_prediction_and_solution_kernels_equal_numpy(
    mpc: ConvexMPC, rng: np.random.Generator, horizon: int
) -> None:
    tables = mpc.horizon_tables(horizon)
    for _ in range(5):
        p = random_problem(rng, horizon=horizon)
        problem = twins.condense_twin(tables, p.x0, p.x_ref, p.feet, p.plan)
        y = rng.normal(0.0, 0.05, 3 * problem.num_forces)
        stance = problem.forces(y)
        _close(problem.predict(y, stance), twins.predict_twin(problem, y, stance))
        forces, got_stance = np.zeros((horizon, 4, 3)), np.empty((problem.num_forces, 3))
        cost, finite = mpc_kernels.solution_kernel(
            y, problem.hessian, problem.gradient, problem.active, tables.transform, forces, got_stance
        )
        assert finite
        np.testing.assert_allclose(got_stance, stance, rtol=1e-14, atol=1e-12)
        want_forces = np.zeros((horizon, 4, 3))
        want_forces[p.plan] = stance
        np.testing.assert_allclose(forces, want_forces, rtol=1e-14, atol=1e-12)
        want_cost = 0.5 * y @ (problem.hessian @ y) + problem.gradient @ y
        assert cost == pytest.approx(want_cost, rel=1e-12)
        y[1] = np.nan
        assert not mpc_kernels.solution_kernel(
            y, problem.hessian, problem.gradient, problem.active, tables.transform, forces, got_stance
        )[1]


def test_relaxed_inside_equals_the_numpy_check(rng: np.random.Generator) -> None:
    slack = RELAXED_SLACK_N / mpc_dense.FORCE_SCALE_N
    for _ in range(200):
        y = np.abs(rng.normal(0.0, 0.05, 3 * int(rng.integers(1, 20))))
        per_foot = y.reshape(-1, 3)
        per_foot[:, 1:] = np.minimum(per_foot[:, 1:], per_foot[:, :1] * rng.uniform(0.5, 1.001))
        want = bool((per_foot[:, 1:] - per_foot[:, :1]).max() <= slack)
        assert mpc_kernels.relaxed_inside(y, slack) is want
    y[-1] = np.nan
    assert not mpc_kernels.relaxed_inside(y, slack)
