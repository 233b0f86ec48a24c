"""The condensed convex MPC: prediction, constraints, optimum, cost, statuses (no MuJoCo)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import qpsolvers
from conftest import FEET_UNDER_HIPS, INERTIA_BODY, MASS_KG, random_problem, standing_state

from gait_env.config_loader import from_dict
from gait_env.core.mpc.convex_mpc import STATE_DIM, ConvexMPC, MPCConfig, SolveStatus, rollout
from gait_env.core.mpc.daqp_dense import DaqpDense
from gait_env.core.mpc.piqp_dense import PiqpDense
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.errors import ConfigError

CONFIG = MPCConfig()


def needs_solvers(*names: str) -> pytest.MarkDecorator:
    missing = [n for n in names if n not in qpsolvers.available_solvers]
    return pytest.mark.skipif(
        bool(missing), reason=f"qpsolvers lacks {', '.join(missing)} (pip install -e .[solvers])"
    )


@pytest.fixture()
def mpc() -> ConvexMPC:
    return ConvexMPC(MASS_KG, INERTIA_BODY, CONFIG)


def test_condensed_prediction_equals_rollout(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    for _ in range(30):
        p = random_problem(rng)
        assert abs(p.x0[2]) > 1e-3  # yaw != 0 exercises the rotations
        qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan)
        forces = rng.normal(0.0, 20.0, 3 * qp.num_forces)
        full = qp.unflatten(forces)
        assert np.all(full[~p.plan] == 0.0)
        expected = rollout(p.x0, p.x_ref, p.feet, full, MASS_KG, INERTIA_BODY, CONFIG.dt_s)
        np.testing.assert_allclose(qp.predict(forces), expected, rtol=0.0, atol=1e-9)


def test_rollout_has_gravity_and_kinematics() -> None:
    """The reference rollout itself: no force means free fall; the angle integrates omega."""
    x0 = standing_state()
    x0[6:9] = [0.1, -0.2, 0.3]
    x_ref = np.tile(x0, (5, 1))
    states = rollout(x0, x_ref, FEET_UNDER_HIPS, np.zeros((5, 4, 3)), MASS_KG, INERTIA_BODY, 0.02)
    np.testing.assert_allclose(states[:, 11], -GRAVITY_M_S2 * 0.02 * np.arange(1, 6))
    np.testing.assert_allclose(states[-1, 0:3], 5 * 0.02 * x0[6:9])


def test_friction_pyramid_and_bounds_hold(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    mu, fz_max = CONFIG.mu, CONFIG.fz_max_n
    for _ in range(30):
        p = random_problem(rng)
        sol = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
        assert sol.status is SolveStatus.OPTIMAL
        f = sol.forces
        assert np.all(np.abs(f[..., 0]) <= mu * f[..., 2] + 1e-6)
        assert np.all(np.abs(f[..., 1]) <= mu * f[..., 2] + 1e-6)
        assert np.all(f[..., 2] >= -1e-6)
        assert np.all(f[..., 2] <= fz_max + 1e-6)


def test_swing_feet_get_zero_force(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    for _ in range(10):
        p = random_problem(rng)
        qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan)
        assert qp.num_forces == p.plan.sum()
        assert qp.hessian.shape == (3 * p.plan.sum(),) * 2
        sol = mpc.solve_qp(qp)
        assert np.all(sol.forces[~p.plan] == 0.0)
        assert np.any(sol.forces[p.plan] != 0.0)


def _standing_solution(mpc: ConvexMPC):
    x0 = standing_state()
    h = CONFIG.horizon_steps
    x_ref = np.tile(x0, (h, 1))
    feet = x0[3:6] + FEET_UNDER_HIPS
    sol = mpc.solve(x0, x_ref, feet, np.ones((h, 4), dtype=bool))
    assert sol.status is SolveStatus.OPTIMAL
    return sol


def test_standing_has_no_horizontal_force(mpc: ConvexMPC) -> None:
    sol = _standing_solution(mpc)
    weight = MASS_KG * GRAVITY_M_S2
    total = sol.forces.sum(axis=1)  # (h, 3)
    assert np.all(np.abs(total[:, :2]) < 1e-3 * weight)
    # Symmetric feet share the load: left equals right.
    np.testing.assert_allclose(sol.forces[:, [0, 2], 2], sol.forces[:, [1, 3], 2], atol=1e-2)
    # Step 0 carries the weight within a few percent (see the xfail below for 1 %).
    assert abs(total[0, 2] - weight) < 0.05 * weight


@pytest.mark.xfail(
    strict=True,
    reason="no terminal cost: the last steps' forces only reach v_h (weight 0.1), so the optimum lets the "
    "body fall at the end of the horizon (sum fz of the last step about 14 N) and pushes about 3 % more "
    "than m g at step 0 to hold the height in between",
)
def test_standing_carries_body_weight(mpc: ConvexMPC) -> None:
    sol = _standing_solution(mpc)
    weight = MASS_KG * GRAVITY_M_S2
    assert abs(sol.forces[0, :, 2].sum() - weight) < 0.01 * weight


# An independent reference: the interior-point solver clarabel at a tolerance tighter than the project's.
CLARABEL_TIGHT = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}


def _clarabel(hessian: np.ndarray, gradient: np.ndarray, g, h_vec, lb, ub) -> np.ndarray:
    forces = qpsolvers.solve_qp(
        hessian, gradient, g, h_vec, lb=lb, ub=ub, solver="clarabel", **CLARABEL_TIGHT
    )
    assert forces is not None
    return forces


@needs_solvers("clarabel")
@pytest.mark.parametrize("solver", ["daqp", "piqp"])
def test_optimum_agrees_with_clarabel(solver: str, rng: np.random.Generator) -> None:
    """daqp and piqp reach clarabel's optimum; the forces match to a few hundredths of a newton.

    The Hessian's smallest eigenvalue is only 2 alpha = 8e-5, so an objective within delta of
    the optimum leaves forces up to sqrt(delta / alpha) off along the flattest directions:
    piqp's dense path stops at a gap of 1e-8, which bounds them by 0.016 N
    (tests/test_mpc_dense.py holds it to that), while the objective agrees to 1e-7. The
    active-set solver daqp (the default), exact at its solution, agrees with clarabel to 1e-3 N
    through qpsolvers too: the gap is the interior-point tolerance, not the formulation.
    """
    mpc = ConvexMPC(MASS_KG, INERTIA_BODY, dataclasses.replace(CONFIG, solver=solver))
    for _ in range(20):
        p = random_problem(rng)
        qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan)
        constraints = mpc.constraints(qp.num_forces)
        reference = _clarabel(qp.hessian, qp.gradient, *constraints)
        ref_cost = qp.cost(reference)
        sol = mpc.solve_qp(qp)
        assert abs(sol.cost - ref_cost) <= 1e-6 * max(abs(ref_cost), 1.0)
        atol = 1e-3 if solver == "daqp" else 0.05  # daqp: exact; piqp: within its gap's bound
        np.testing.assert_allclose(sol.forces[p.plan].reshape(-1), reference, rtol=0.0, atol=atol)
        g, h_vec, lb, ub = constraints
        exact = qpsolvers.solve_qp(qp.hessian, qp.gradient, g, h_vec, lb=lb, ub=ub, solver="daqp")
        np.testing.assert_allclose(exact, reference, rtol=0.0, atol=1e-3)


def test_reported_cost_is_eq14_of_the_predicted_states(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    q = np.append(np.asarray(CONFIG.state_weights), 0.0)
    for _ in range(10):
        p = random_problem(rng)
        sol = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
        err = sol.predicted_states - p.x_ref
        expected = float(np.sum(err * err * q) + CONFIG.force_weight * np.sum(sol.forces**2))
        assert sol.cost == pytest.approx(expected, rel=1e-9, abs=1e-9)
        full = rollout(p.x0, p.x_ref, p.feet, sol.forces, MASS_KG, INERTIA_BODY, CONFIG.dt_s)
        np.testing.assert_allclose(sol.predicted_states, full, atol=1e-9)


@needs_solvers("clarabel")
def test_dropping_swing_variables_is_exact(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    """The pinned form (every foot a variable, swing feet bounded to zero) has the same optimum."""
    for _ in range(10):
        p = random_problem(rng)
        qp = mpc.build(p.x0, p.x_ref, p.feet, p.plan)
        h = len(p.plan)
        pinned = mpc.build(p.x0, p.x_ref, p.feet, np.ones((h, 4), dtype=bool))
        g, h_vec, lb, ub = mpc.constraints(4 * h)
        swing = np.repeat(~p.plan.reshape(-1), 3)
        lb, ub = lb.copy(), ub.copy()
        lb[swing] = 0.0
        ub[swing] = 0.0
        forces = _clarabel(pinned.hessian, pinned.gradient, g, h_vec, lb, ub)
        dropped = _clarabel(qp.hessian, qp.gradient, *mpc.constraints(qp.num_forces))
        assert pinned.cost(forces) == pytest.approx(qp.cost(dropped), rel=1e-7, abs=1e-9)
        np.testing.assert_allclose(forces.reshape(h, 4, 3), qp.unflatten(dropped), atol=1e-3)
        np.testing.assert_allclose(pinned.predict(forces), qp.predict(dropped), atol=1e-6)


def test_solution_depends_on_x0(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    p = random_problem(rng)
    first = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
    x0 = p.x0.copy()
    x0[11] -= 0.3  # falling faster: more push needed
    second = mpc.solve(x0, p.x_ref, p.feet, p.plan)
    assert np.abs(first.forces - second.forces).max() > 1.0
    assert second.forces[..., 2].sum() > first.forces[..., 2].sum()


def test_no_foot_in_stance_is_no_contact(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    p = random_problem(rng)
    sol = mpc.solve(p.x0, p.x_ref, p.feet, np.zeros_like(p.plan))
    assert sol.status is SolveStatus.NO_CONTACT
    assert sol.ok
    assert np.all(sol.forces == 0.0)
    free = rollout(p.x0, p.x_ref, p.feet, np.zeros_like(p.feet), MASS_KG, INERTIA_BODY, CONFIG.dt_s)
    np.testing.assert_allclose(sol.predicted_states, free, atol=1e-12)


@pytest.mark.parametrize("failure", ["none", "solver_error", "refused", "nan"])
def test_failing_solver_is_failed_status(
    rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch, failure: str
) -> None:
    """Through qpsolvers (daqp or piqp without its dense path, or any other solver)."""

    def broken(*args, **kwargs):
        if failure == "solver_error":
            raise qpsolvers.SolverError("solver crashed")
        if failure == "refused":  # as quadprog's wrapper says "P is not positive definite"
            try:
                raise ValueError("matrix G is not positive definite")
            except ValueError as exc:
                raise qpsolvers.ProblemError("matrix P is not positive definite") from exc
        if failure == "nan":
            return np.full(len(args[1]), np.nan)
        return None

    monkeypatch.setattr(qpsolvers, "solve_qp", broken)
    mpc = ConvexMPC(MASS_KG, INERTIA_BODY, CONFIG, dense=False)
    p = random_problem(rng)
    sol = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
    assert sol.status is SolveStatus.FAILED
    assert not sol.ok
    assert np.isnan(sol.cost)
    assert np.all(sol.forces == 0.0)


@pytest.mark.parametrize("failure", ["none", "nan"])
@pytest.mark.parametrize("entry", ["solve", "solve_qp"])
@pytest.mark.parametrize("kind", [DaqpDense, PiqpDense], ids=["daqp", "piqp"])
def test_failing_dense_solver_is_failed_status(
    rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch, failure: str, entry: str, kind: type
) -> None:
    """A dense path: no solution (the solver's status not solved) or a non-finite one."""
    solver = "daqp" if kind is DaqpDense else "piqp"
    mpc = ConvexMPC(MASS_KG, INERTIA_BODY, dataclasses.replace(CONFIG, solver=solver))
    assert mpc.dense and isinstance(mpc.dense_solver, kind)

    def broken(self, hessian, gradient, fz_caps=None):
        return None if failure == "none" else np.full(len(gradient), np.nan)

    monkeypatch.setattr(kind, "solve", broken)
    p = random_problem(rng)
    if entry == "solve":
        sol = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
    else:
        sol = mpc.solve_qp(mpc.build(p.x0, p.x_ref, p.feet, p.plan))
    assert sol.status is SolveStatus.FAILED and not sol.ok
    assert np.isnan(sol.cost) and np.all(sol.forces == 0.0)


@pytest.mark.parametrize(
    "error",
    [TypeError("a bug"), RuntimeError("not the solver's"), qpsolvers.ProblemError("inconsistent arguments")],
    ids=["TypeError", "RuntimeError", "unchained ProblemError"],
)
@pytest.mark.parametrize("path", ["daqp", "piqp", "qpsolvers"])
def test_anything_but_a_solver_failure_propagates(
    rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch, error: Exception, path: str
) -> None:
    def broken(*args, **kwargs):
        raise error

    dense_kinds = {"daqp": DaqpDense, "piqp": PiqpDense}
    if path in dense_kinds:
        monkeypatch.setattr(dense_kinds[path], "solve", broken)
    else:
        monkeypatch.setattr(qpsolvers, "solve_qp", broken)
    solver = path if path in dense_kinds else CONFIG.solver
    config = dataclasses.replace(CONFIG, solver=solver)
    mpc = ConvexMPC(MASS_KG, INERTIA_BODY, config, dense=path in dense_kinds)
    p = random_problem(rng)
    with pytest.raises(type(error)):
        mpc.solve(p.x0, p.x_ref, p.feet, p.plan)


def test_every_supported_solver_finds_the_optimum(rng: np.random.Generator) -> None:
    p = random_problem(rng)
    costs = {}
    for solver in ("piqp", "daqp", "proxqp", "clarabel"):
        if solver not in qpsolvers.available_solvers:
            continue
        mpc = ConvexMPC(MASS_KG, INERTIA_BODY, dataclasses.replace(CONFIG, solver=solver))
        sol = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
        assert sol.status is SolveStatus.OPTIMAL, solver
        costs[solver] = sol.cost
    for solver in ("daqp", "piqp"):
        through = ConvexMPC(MASS_KG, INERTIA_BODY, dataclasses.replace(CONFIG, solver=solver), dense=False)
        assert not through.dense
        costs[f"qpsolvers {solver}"] = through.solve(p.x0, p.x_ref, p.feet, p.plan).cost
    assert "piqp" in costs
    assert max(costs.values()) - min(costs.values()) <= 1e-5 * max(abs(c) for c in costs.values())


def test_horizon_shorter_than_config_is_accepted(mpc: ConvexMPC, rng: np.random.Generator) -> None:
    p = random_problem(rng, horizon=6)
    sol = mpc.solve(p.x0, p.x_ref, p.feet, p.plan)
    assert sol.forces.shape == (6, 4, 3)
    assert sol.predicted_states.shape == (6, STATE_DIM)


@pytest.mark.parametrize(
    ("values", "key"),
    [
        ({"mu": 0.0}, "mu"),
        ({"mu": -0.3}, "mu"),
        ({"solver": "gurobi"}, "gurobi"),
        ({"horizon_steps": 0}, "horizon_steps"),
        ({"state_weights": [1.0, 2.0]}, "state_weights"),
        ({"fz_max_n": -1.0}, "fz_max_n"),
    ],
)
def test_mpc_config_rejects_bad_values(values: dict, key: str) -> None:
    with pytest.raises(ConfigError, match=key):
        from_dict(MPCConfig, values, source="mpc.yaml")
    with pytest.raises(ConfigError, match=r"mpc\.yaml"):
        from_dict(MPCConfig, values, source="mpc.yaml")
