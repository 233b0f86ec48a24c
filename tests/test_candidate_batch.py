"""The batched candidate path equals the plain one: plans of real switched copies, per-plan QPs,
and the costs, forces and choice of a copied scheduler and one solve per candidate."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import INERTIA_BODY, MASS_KG, random_problem

from gait_env.control.candidate_eval import (
    candidate_scores,
    coming_reference,
    evaluate_candidates,
    evaluate_candidates_twin,
    plan_candidates,
    plan_switches,
    reference_scores,
)
from gait_env.control.controller import LocomotionController
from gait_env.core.gait.gaits import get_gait
from gait_env.core.gait.scheduler import GaitScheduler
from gait_env.core.gait.switch_batch import switched_plans
from gait_env.core.mpc import mpc_dense
from gait_env.core.mpc.convex_mpc import ConvexMPC, MPCConfig, SolveStatus
from gait_env.core.mpc.mpc_dense_batch import plan_problems
from gait_env.core.planning.candidates import (
    EvalHorizon,
    SharedCondensation,
    SwitchConfig,
    argmin_candidate,
    candidate_phases,
    horizon_steps,
)
from gait_env.core.planning.reference import Command
from gait_env.sim.robot import MiniCheetah

DT = 0.026
GAITS = ["trot", "bound", "gallop", "pace", "pronk", "walk"]


def _assert_switches_equal_copies(scheduler: GaitScheduler, target: str, horizon: int) -> None:
    gait = get_gait(target)
    phases = np.arange(10) / 10
    got = switched_plans(scheduler, gait, phases, horizon, DT)
    for i, phase in enumerate(phases):
        copy = scheduler.copy()
        copy.switch(gait, float(phase))
        np.testing.assert_array_equal(got.plans[i], copy.contact_plan(horizon, DT))
        np.testing.assert_array_equal(got.contacts[i], copy.contacts())
        np.testing.assert_array_equal(got.time_left_s[i], copy.time_left_in_mode_s())  # bit for bit


@pytest.mark.parametrize("max_stance_s", [np.inf, 0.15])
@pytest.mark.parametrize("source", GAITS)
@pytest.mark.parametrize("target", GAITS)
def test_switched_plans_equal_switched_copies(source: str, target: str, max_stance_s: float) -> None:
    """... with the switch's stance limit off and at 0.15 s (the controller's at 2 m/s)."""
    scheduler = GaitScheduler(get_gait(source), 0.13)
    scheduler.max_stance_s = max_stance_s
    for step in range(40):
        scheduler.advance(0.002 * (1 + step % 7))  # uneven steps: every mode and hold in turn
        if step % 3 == 0:
            _assert_switches_equal_copies(scheduler, target, 12)


def test_switched_plans_replace_a_pending_switch_as_switch_does() -> None:
    scheduler = GaitScheduler(get_gait("trot"), 0.4)
    scheduler.advance(0.05)
    scheduler.switch(get_gait("bound"), 0.3, delay_s=0.05)
    for _ in range(5):
        _assert_switches_equal_copies(scheduler, "gallop", 20)
        scheduler.advance(0.013)
    assert scheduler.pending_switch_s is None  # the delayed switch came into force meanwhile
    _assert_switches_equal_copies(scheduler, "trot", 20)


def test_batched_problems_equal_one_by_one() -> None:
    mpc = ConvexMPC(MASS_KG, INERTIA_BODY, MPCConfig())
    rng = np.random.default_rng(3)
    horizon = 10
    problems = [random_problem(rng, horizon) for _ in range(5)]
    x0, x_ref = problems[0].x0, problems[0].x_ref
    feet = np.array([p.feet for p in problems])
    plans = np.array([p.plan for p in problems])
    plans[2] = False  # a plan without stance: an empty QP
    terms = mpc_dense.step_terms(mpc.horizon_tables(horizon), x0, x_ref)
    batched = plan_problems(terms, feet, plans)
    for problem, foot, plan in zip(batched, feet, plans, strict=True):
        one = mpc_dense.plan_problem(terms, foot, plan)
        assert problem.hessian.shape == one.hessian.shape
        np.testing.assert_allclose(problem.hessian, one.hessian, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(problem.gradient, one.gradient, rtol=1e-12, atol=1e-14)
        np.testing.assert_array_equal(problem.step_of, one.step_of)
        np.testing.assert_allclose(problem.angular, one.angular, rtol=1e-12, atol=1e-14)
    assert batched[2].num_forces == 0


def _controller(gait: str, speed: float, mpc_steps: int) -> LocomotionController:
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, get_gait(gait))
    controller.set_command(Command(vx=speed))
    for _ in range(mpc_steps * controller.config.mpc_every_ticks):
        controller.tick()
    return controller


def _assert_scores_equal_reference(
    controller: LocomotionController, target: str, horizon: EvalHorizon
) -> None:
    gait = get_gait(target)
    config = SwitchConfig(horizon=horizon)
    phases = candidate_phases(gait, config)
    steps = horizon_steps(gait, DT, horizon)
    # The plans and feet: without copies, the same as from switched copies of the scheduler.
    _, vel, yaw_rate = coming_reference(controller, steps)
    copies = [controller.scheduler.copy() for _ in phases]
    for copy, phase in zip(copies, phases, strict=True):
        copy.switch(gait, float(phase))
    plans, feet = plan_switches(controller, gait, phases, steps, vel, yaw_rate)
    plans_ref, feet_ref = plan_candidates(controller, copies, steps, vel, yaw_rate)
    np.testing.assert_array_equal(plans, plans_ref)
    np.testing.assert_array_equal(feet, feet_ref)
    new = candidate_scores(controller, gait, phases, steps)
    old = reference_scores(controller, gait, phases, steps)
    assert new.statuses == old.statuses
    assert all(status is SolveStatus.OPTIMAL for status in new.statuses)
    np.testing.assert_allclose(new.costs, old.costs, rtol=1e-9, atol=0)
    scale = np.abs(old.forces).max()
    np.testing.assert_allclose(new.forces, old.forces, rtol=1e-9, atol=1e-9 * scale)
    assert int(np.argmin(new.costs)) == int(np.argmin(old.costs))
    # The same through the results the controller's callers get (eq. 16's choice included).
    results = evaluate_candidates(controller, gait, phases, config)
    reference = evaluate_candidates_twin(controller, gait, phases, config)
    np.testing.assert_allclose([r.total_cost for r in results], [r.total_cost for r in reference], rtol=1e-9)
    assert argmin_candidate(results) == argmin_candidate(reference)
    assert [r.status for r in results] == [r.status for r in reference]


@pytest.mark.parametrize(
    ("source", "target", "speed"), [("trot", "bound", 1.5), ("bound", "gallop", 2.0), ("gallop", "trot", 1.5)]
)
def test_candidate_scores_equal_the_reference_path(source: str, target: str, speed: float) -> None:
    """Costs, forces and the argmin of the batched path equal those of a copied scheduler per
    candidate and one solve each, to 1e-9 relative, at several phases of the source gait."""
    controller = _controller(source, speed, 12)
    for _ in range(4):  # four MPC step boundaries, each at another phase of the source gait
        assert controller.robot.base_pos_world()[2] > 0.15
        for horizon in EvalHorizon:
            _assert_scores_equal_reference(controller, target, horizon)
        for _ in range(3 * controller.config.mpc_every_ticks):
            controller.tick()


@pytest.mark.parametrize("dense", [True, False])
def test_score_equals_solve_per_plan(dense: bool) -> None:
    """SharedCondensation.score of K plans (one without stance) equals a solve per plan: on
    the default dense path (a batched build) SharedCondensation.solve's; on the qpsolvers path, where
    score calls that solve per plan, the plain ConvexMPC.solve of a separately made MPC (its own
    build, not the unit-feet basis)."""
    mpc = ConvexMPC(MASS_KG, INERTIA_BODY, MPCConfig(), dense=dense)
    rng = np.random.default_rng(5)
    problems = [random_problem(rng, 10) for _ in range(4)]
    x0, x_ref = problems[0].x0, problems[0].x_ref
    feet = np.array([p.feet for p in problems])
    plans = np.array([p.plan for p in problems])
    plans[1] = False
    shared = SharedCondensation(mpc, x0, x_ref)
    scores = shared.score(feet, plans)
    fresh = ConvexMPC(MASS_KG, INERTIA_BODY, MPCConfig(), dense=False)
    for i in range(len(plans)):
        one = shared.solve(feet[i], plans[i]) if dense else fresh.solve(x0, x_ref, feet[i], plans[i])
        assert scores.statuses[i] is one.status
        assert scores.costs[i] == pytest.approx(one.cost, rel=1e-9)
        scale = np.abs(one.forces).max()
        np.testing.assert_allclose(scores.forces[i], one.forces, rtol=1e-9, atol=1e-9 * scale)
    assert scores.statuses[1] is SolveStatus.NO_CONTACT
