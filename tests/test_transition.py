"""Gait transitions: candidates, plans, the shared-work QP, the choice (eq. 16), the speed schedule."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import qpsolvers

import gait_env.control.candidate_eval
import gait_env.core.mpc.mpc_dense_batch
from gait_env.cli import main
from gait_env.config_loader import from_dict, read_yaml
from gait_env.control.candidate_eval import (
    coming_reference,
    evaluate_candidates,
    evaluation_mpc,
    plan_candidates,
)
from gait_env.control.controller import LocomotionController
from gait_env.core.gait.gaits import get_gait
from gait_env.core.mpc.convex_mpc import SolveStatus
from gait_env.core.mpc.daqp_dense import DaqpDense
from gait_env.core.planning.candidates import (
    TRANSITIONS_FILE,
    CandidateMode,
    CandidateResult,
    EvalHorizon,
    EvalMethod,
    SharedCondensation,
    SpeedGaitSchedule,
    SwitchConfig,
    SwitchSettings,
    argmax_candidate,
    argmin_candidate,
    candidate_phases,
    count_failures,
    horizon_steps,
)
from gait_env.core.planning.reference import Command
from gait_env.errors import ConfigError
from gait_env.sim.robot import MiniCheetah

DT = 0.026


@pytest.fixture(scope="module")
def trotting() -> LocomotionController:
    """A controller trotting at 1 m/s for 1.04 s, stopped on an MPC step boundary."""
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, get_gait("trot"))
    controller.set_command(Command(vx=1.0))
    for _ in range(40 * controller.config.mpc_every_ticks):
        controller.tick()
    assert robot.base_pos_world()[2] > 0.2
    return controller


# --- candidates ------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [2, 10, 13])
def test_grid_candidates(k: int) -> None:
    phases = candidate_phases(get_gait("gallop"), SwitchConfig(grid_size=k))
    assert len(phases) == k
    np.testing.assert_allclose(np.diff(phases), 1.0 / k)
    assert phases[0] == 0.0 and phases[-1] < 1.0


def test_default_grid_is_one_candidate_per_mpc_step() -> None:
    gait = get_gait("trot")
    assert len(candidate_phases(gait, SwitchConfig())) == round(gait.period_s / DT) == 10


@pytest.mark.parametrize(
    ("gait", "offsets"), [("trot", [0.0, 0.5]), ("gallop", [0.0, 0.2, 0.7, 0.9]), ("pronk", [0.0])]
)
def test_offsets_candidates_are_the_distinct_offsets(gait: str, offsets: list[float]) -> None:
    phases = candidate_phases(get_gait(gait), SwitchConfig(candidates=CandidateMode.OFFSETS))
    np.testing.assert_allclose(phases, offsets)


def test_horizon_steps_full_and_half() -> None:
    trot = get_gait("trot")
    assert horizon_steps(trot, DT, EvalHorizon.FULL) == 10
    assert horizon_steps(trot, DT, EvalHorizon.HALF) == 5
    assert horizon_steps(trot.with_period(0.3), DT, EvalHorizon.FULL) == 12  # rounded up
    assert horizon_steps(trot.with_period(0.3), DT, EvalHorizon.HALF) == 6


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ConfigError, match="grid_size"):
        SwitchConfig(grid_size=1)
    with pytest.raises(ConfigError, match="horizon"):
        SwitchConfig(horizon="quarter")
    assert SwitchConfig(method="rollout").method is EvalMethod.ROLLOUT


def test_transitions_yaml_holds_the_defaults() -> None:
    assert from_dict(SwitchSettings, read_yaml(TRANSITIONS_FILE)) == SwitchSettings()


def test_transitions_yaml_unknown_key_names_it(tmp_path) -> None:
    path = tmp_path / "t.yaml"
    path.write_text("transition:\n  grid: 4\n")
    from gait_env.core.planning.candidates import load_switch_settings

    with pytest.raises(ConfigError, match="grid"):
        load_switch_settings(path)


# --- transition plans ------------------------------------------------------------------------------


@pytest.mark.parametrize("target", ["gallop", "bound", "pace", "pronk", "walk"])
@pytest.mark.parametrize("phase", [0.0, 0.3, 0.7])
def test_transition_plan_is_consistent(trotting: LocomotionController, target: str, phase: float) -> None:
    """Before a delayed switch the plan is the trot's; a leg swinging at the switch lands only at
    its own planned touchdown; two periods after the switch the plan is the target gait's own."""
    gait = get_gait(target)
    scheduler = trotting.scheduler.copy()
    delay = 0.05
    steps = 40
    before = scheduler.contact_plan(steps, DT)
    times = scheduler.time_s + (np.arange(steps) + 0.5) * DT
    scheduler.switch(gait, phase, delay)
    plan = scheduler.contact_plan(steps, DT)
    pre = times < scheduler.time_s + delay
    np.testing.assert_array_equal(plan[pre], before[pre])  # current gait until the switch
    switch_s = scheduler.time_s + delay
    # A leg swinging at the switch stays in the air until the trot's own touchdown.
    switch_state = trotting.scheduler.copy()
    switch_state.advance(delay)
    swinging = ~switch_state.contacts()
    touchdown_s = switch_state.time_s + switch_state.time_left_in_mode_s()
    for leg in np.flatnonzero(swinging):
        assert not plan[(times >= switch_s) & (times < touchdown_s[leg] - 1e-9), leg].any()
    # Long after the switch the plan is the target gait's own at the entry phase.
    late = times >= switch_s + 2 * gait.period_s
    expected = gait.contacts(phase + (times[late] - switch_s) / gait.period_s)
    np.testing.assert_array_equal(plan[late], expected)


@pytest.mark.parametrize("target", ["gallop", "bound", "pronk", "pace"])
@pytest.mark.parametrize("phase", [0.0, 0.25, 0.5, 0.75])
def test_every_swing_completes(trotting: LocomotionController, target: str, phase: float) -> None:
    """A leg in swing at an immediate switch does not touch down before the trot's planned touchdown."""
    scheduler = trotting.scheduler.copy()
    swinging = ~scheduler.contacts()
    touchdown_s = scheduler.time_s + scheduler.time_left_in_mode_s()
    scheduler.switch(get_gait(target), phase)
    t = scheduler.time_s + np.arange(1, 200) * 0.001
    plan = scheduler.contacts_at(t)
    for leg in np.flatnonzero(swinging):
        assert not plan[t < touchdown_s[leg] - 1e-9, leg].any()


# --- the shared-work QP ----------------------------------------------------------------------------


def _candidate(controller: LocomotionController, target: str, phase: float, steps: int):
    scheduler = controller.scheduler.copy()
    scheduler.switch(get_gait(target), phase)
    return scheduler


@pytest.mark.parametrize("target", ["gallop", "bound"])
def test_shared_condensation_equals_a_fresh_build(trotting: LocomotionController, target: str) -> None:
    steps = 10
    mpc = evaluation_mpc(trotting, steps)
    x0 = trotting.measured_state()
    x_ref, vel, yaw_rate = coming_reference(trotting, steps)
    shared = SharedCondensation(mpc, x0, x_ref)
    phases = candidate_phases(get_gait(target), SwitchConfig())
    schedulers = [_candidate(trotting, target, p, steps) for p in phases]
    plans, feet = plan_candidates(trotting, schedulers, steps, vel, yaw_rate)
    for plan, foot in zip(plans, feet, strict=True):
        a, b = shared.condense(foot, plan), mpc.build(x0, x_ref, foot, plan)
        np.testing.assert_allclose(a.b_qp, b.b_qp, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.hessian, b.hessian, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(a.gradient, b.gradient, rtol=1e-10, atol=1e-12)
        ca, cb = mpc.solve_qp(a).cost, mpc.solve_qp(b).cost
        assert ca == pytest.approx(cb, rel=1e-9, abs=1e-9)


def test_plan_candidates_equals_the_controllers_plan(trotting: LocomotionController) -> None:
    steps = 10
    ref = trotting.reference
    schedulers = [_candidate(trotting, "gallop", p, steps) for p in (0.0, 0.4, 0.8)]
    plans, feet = plan_candidates(trotting, schedulers, steps, ref.vel_world(), ref.yaw_rate)
    for scheduler, plan, foot in zip(schedulers, plans, feet, strict=True):
        plan_c, feet_c, _ = trotting.plan_horizon(scheduler, steps)
        np.testing.assert_array_equal(plan, plan_c)
        np.testing.assert_allclose(foot, feet_c, atol=1e-12)


def test_evaluate_costs_equal_from_scratch_costs(trotting: LocomotionController) -> None:
    target = get_gait("gallop")
    config = SwitchConfig()
    results = evaluate_candidates(trotting, target, candidate_phases(target, config), config)
    steps = horizon_steps(target, DT, EvalHorizon.FULL)
    mpc = evaluation_mpc(trotting, steps)
    x_ref, vel, yaw_rate = coming_reference(trotting, steps)
    for result in results:
        scheduler = _candidate(trotting, "gallop", result.phase, steps)
        (plan,), (feet,) = plan_candidates(trotting, [scheduler], steps, vel, yaw_rate)
        fresh = mpc.solve(trotting.measured_state(), x_ref, feet, plan)
        assert result.status is SolveStatus.OPTIMAL
        assert result.total_cost == pytest.approx(fresh.cost, rel=1e-9, abs=1e-9)
        assert result.mean_cost == pytest.approx(result.total_cost / steps)
        assert result.eval_ms > 0


@pytest.mark.skipif("clarabel" not in qpsolvers.available_solvers, reason="qpsolvers lacks clarabel")
@pytest.mark.parametrize("target", ["gallop", "bound"])
def test_candidate_costs_equal_clarabels_optimum_of_each_fresh_qp(
    trotting: LocomotionController, target: str
) -> None:
    """The candidates' costs (daqp's dense path, shared condensation) equal the optimum of each
    candidate's QP built from scratch and solved by clarabel at 1e-13, to 1e-9 relative."""
    gait = get_gait(target)
    config = SwitchConfig()
    results = evaluate_candidates(trotting, gait, candidate_phases(gait, config), config)
    steps = horizon_steps(gait, DT, EvalHorizon.FULL)
    mpc = evaluation_mpc(trotting, steps)
    x0 = trotting.measured_state()
    x_ref, vel, yaw_rate = coming_reference(trotting, steps)
    tight = {"tol_gap_abs": 1e-13, "tol_gap_rel": 1e-13, "tol_feas": 1e-13}
    for result in results:
        (plan,), (feet,) = plan_candidates(
            trotting, [_candidate(trotting, target, result.phase, steps)], steps, vel, yaw_rate
        )
        qp = mpc.build(x0, x_ref, feet, plan)
        g, h_vec, lb, ub = mpc.constraints(qp.num_forces)
        forces = qpsolvers.solve_qp(
            qp.hessian, qp.gradient, g, h_vec, lb=lb, ub=ub, solver="clarabel", **tight
        )
        assert result.total_cost == pytest.approx(qp.cost(forces), rel=1e-9)


def test_evaluation_does_not_change_the_controller(trotting: LocomotionController) -> None:
    before = (
        trotting.scheduler.contact_plan(20, DT),
        trotting.reference.pos_xy.copy(),
        trotting.scheduler.gait,
    )
    target = get_gait("bound")
    evaluate_candidates(trotting, target, candidate_phases(target, SwitchConfig()), SwitchConfig())
    np.testing.assert_array_equal(trotting.scheduler.contact_plan(20, DT), before[0])
    np.testing.assert_array_equal(trotting.reference.pos_xy, before[1])
    assert trotting.scheduler.gait is before[2]


def test_half_horizon_evaluates(trotting: LocomotionController) -> None:
    target = get_gait("gallop")
    config = SwitchConfig(horizon=EvalHorizon.HALF)
    results = evaluate_candidates(trotting, target, candidate_phases(target, config), config)
    assert all(math.isfinite(r.total_cost) for r in results)
    full = evaluate_candidates(trotting, target, candidate_phases(target, config), SwitchConfig())
    assert all(h.total_cost < f.total_cost for h, f in zip(results, full, strict=True))


def test_rollout_method_returns_finite_costs(trotting: LocomotionController) -> None:
    target = get_gait("gallop")
    config = SwitchConfig(method=EvalMethod.ROLLOUT, candidates=CandidateMode.OFFSETS)
    results = evaluate_candidates(trotting, target, candidate_phases(target, config), config)
    assert len(results) == 4
    for r in results:
        assert r.status is not SolveStatus.FAILED
        assert math.isfinite(r.total_cost) and r.total_cost > 0
        assert r.mean_cost == pytest.approx(r.total_cost / 10)


@pytest.mark.parametrize("method", list(EvalMethod))
def test_a_solver_failure_is_a_counted_failed_candidate(
    trotting: LocomotionController, monkeypatch: pytest.MonkeyPatch, method: EvalMethod
) -> None:
    # daqp, the default solver, reports no solution (the qpsolvers path: tests/test_mpc.py).
    monkeypatch.setattr(DaqpDense, "solve", lambda *a, **k: None)
    config = SwitchConfig(method=method, candidates=CandidateMode.OFFSETS)
    target = get_gait("gallop")
    results = evaluate_candidates(trotting, target, candidate_phases(target, config), config)
    assert [r.status for r in results] == [SolveStatus.FAILED] * len(results)
    assert all(math.isnan(r.total_cost) for r in results)
    assert count_failures(results) == len(results) and count_failures(None) == 0


class _Bug(TypeError):
    pass


def _raise_bug(*args, **kwargs):
    raise _Bug("a programming error")


@pytest.mark.parametrize(
    ("method", "where"),
    [
        (EvalMethod.QP, "condense"),
        (EvalMethod.QP, "plan_switches"),
        (EvalMethod.QP, "solver"),
        (EvalMethod.ROLLOUT, "rollout_feet"),
        (EvalMethod.ROLLOUT, "solver"),
    ],
)
def test_a_programming_error_in_candidate_evaluation_raises(
    trotting: LocomotionController, monkeypatch: pytest.MonkeyPatch, method: EvalMethod, where: str
) -> None:
    """Only a solver's own failure is a FAILED candidate; a bug must not become "cost inf"."""
    if where == "condense":  # the candidates' batched condensation on the default dense path
        monkeypatch.setattr(gait_env.core.mpc.mpc_dense_batch, "plan_problems", _raise_bug)
    elif where == "solver":  # the default solver's dense path
        monkeypatch.setattr(DaqpDense, "solve", _raise_bug)
    else:
        monkeypatch.setattr(gait_env.control.candidate_eval, where, _raise_bug)
    config = SwitchConfig(method=method)
    target = get_gait("gallop")
    with pytest.raises(_Bug):
        evaluate_candidates(trotting, target, candidate_phases(target, config), config)


def test_a_bad_target_raises_rather_than_failing_every_candidate(trotting: LocomotionController) -> None:
    class Broken:
        period_s = 0.26

    with pytest.raises((AttributeError, TypeError)):
        evaluate_candidates(trotting, Broken(), np.array([0.0, 0.5]), SwitchConfig())  # type: ignore[arg-type]


# --- the choice ------------------------------------------------------------------------------------


def _results(costs: list[float]) -> list[CandidateResult]:
    return [
        CandidateResult(
            i / len(costs), c, c / 10, 0.1, SolveStatus.FAILED if math.isnan(c) else SolveStatus.OPTIMAL
        )
        for i, c in enumerate(costs)
    ]


def test_argmin_picks_the_lowest_cost() -> None:
    assert argmin_candidate(_results([3.0, 1.0, 2.0])) == 1
    assert argmin_candidate(_results([math.nan, 5.0, 4.0, math.nan])) == 2
    assert argmax_candidate(_results([math.nan, 5.0, 4.0, math.nan])) == 1
    rng = np.random.default_rng(0)
    for _ in range(20):
        costs = list(rng.uniform(0, 100, 10))
        assert argmin_candidate(_results(costs)) == int(np.argmin(costs))
    with pytest.raises(ValueError):
        argmin_candidate([])


def test_known_answer_keeping_the_stance_feet_down_is_picked(trotting: LocomotionController) -> None:
    """Trot to pronk from mid-stance: entering the pronk at phase 0 keeps the two stance feet
    down (and the swinging pair lands into it); entering at 0.5 (the pronk's swing) lifts
    them at once while the other pair is still in the air: a flight, plainly worse."""
    sched = trotting.scheduler
    stance = sched.contacts()
    assert stance.sum() == 2 and sched.time_left_in_mode_s()[stance].min() > 0.04
    target = get_gait("pronk")
    steps = horizon_steps(target, DT, EvalHorizon.FULL)
    keep, fly = (_candidate(trotting, "pronk", p, steps) for p in (0.0, 0.5))
    plan_keep, plan_fly = keep.contact_plan(steps, DT), fly.contact_plan(steps, DT)
    assert plan_keep[0, stance].all()  # stance feet stay down
    assert not plan_fly[:3].any()  # all four feet in the air
    results = evaluate_candidates(trotting, target, np.array([0.5, 0.0]), SwitchConfig())
    assert argmin_candidate(results) == 1
    assert results[0].total_cost > 2.0 * results[1].total_cost


# --- the speed schedule ----------------------------------------------------------------------------


def test_speed_schedule_thresholds_and_hysteresis() -> None:
    # The seed code's schedule: trot to 2 m/s, gallop to 3 m/s, bound above.
    schedule = SpeedGaitSchedule(gaits=("trot", "gallop", "bound"), upper_speeds_m_s=(2.0, 3.0))
    assert [schedule.desired_gait(v) for v in (0.5, 2.0, 2.01, 3.0, 3.5)] == [
        "trot",
        "trot",
        "gallop",
        "gallop",
        "bound",
    ]
    assert schedule.desired_gait(2.05, current="trot") == "trot"  # within the hysteresis
    assert schedule.desired_gait(2.2, current="trot") == "gallop"
    assert schedule.desired_gait(1.95, current="gallop") == "gallop"
    assert schedule.desired_gait(1.8, current="gallop") == "trot"
    assert schedule.desired_gait(-2.5) == "gallop"  # speed magnitude
    custom = SpeedGaitSchedule(gaits=("walk", "trot"), upper_speeds_m_s=(0.8,), hysteresis_m_s=0.0)
    assert custom.desired_gait(0.9, current="walk") == "trot"


def test_speed_schedule_rejects_bad_config() -> None:
    with pytest.raises(ConfigError, match="upper_speeds_m_s"):
        SpeedGaitSchedule(upper_speeds_m_s=(2.0,))
    with pytest.raises(ConfigError, match="increase"):
        SpeedGaitSchedule(upper_speeds_m_s=(3.0, 2.0))
    with pytest.raises(ConfigError, match="unknown gait"):
        SpeedGaitSchedule(gaits=("trot", "canter", "bound"))


# --- the command -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--from", "canter"], "unknown gait"),
        (["--phase", "10"], "out of range"),
        (["--phase", "-1"], ">= 0"),
        (["--phase", "bestest"], "best, worst"),
        (["--at", "-1"], ">= 0"),
        (["--duration", "1.0"], "at least 1 s past"),
    ],
)
def test_transition_command_rejects_bad_input(tmp_path, capsys, extra: list[str], message: str) -> None:
    out = tmp_path / "out"
    args = [
        "transition",
        "--from",
        "trot",
        "--to",
        "gallop",
        "--speed-from",
        "1",
        "--speed-to",
        "1",
        "--at",
        "0.5",
    ]
    assert main([*args, *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gait-env: error:") and message in err[0]
    assert not out.exists()


def test_default_duration_covers_the_second_after_the_switch(tmp_path) -> None:
    """--at 1 falls between MPC steps: the switch is at 1.014 s, so the run must reach 2.014 s."""
    out = tmp_path / "t"
    args = ["transition", "--from", "trot", "--to", "pace", "--speed-from", "0.5", "--speed-to", "0.5"]
    assert main([*args, "--at", "1", "--no-plot", "--out", str(out)]) == 0
    data = json.loads((out / "transition.json").read_text())
    assert data["switch_time_s"] == pytest.approx(39 * DT)
    assert data["duration_s"] == pytest.approx(39 * DT + 1.0)
    assert data["fell"] is False and data["realized_cost"] is not None
    assert data["realized_steps"] == math.ceil(1.0 / DT)


def test_a_duration_short_of_the_switch_window_is_refused_up_front(tmp_path, capsys) -> None:
    out = tmp_path / "t"
    args = ["transition", "--from", "trot", "--to", "pace", "--speed-from", "0.5", "--speed-to", "0.5"]
    assert main([*args, "--at", "1", "--duration", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at least 2.014 s" in err[0], err
    assert not out.exists()


def test_transition_command_writes_json_and_plots(tmp_path) -> None:
    out = tmp_path / "t"
    args = ["transition", "--from", "trot", "--to", "pace", "--speed-from", "0.5", "--speed-to", "0.5"]
    assert main([*args, "--at", "1.04", "--duration", "2.1", "--out", str(out)]) == 0
    data = json.loads((out / "transition.json").read_text())
    assert len(data["candidates"]) == 10
    for c in data["candidates"]:
        assert set(c) >= {"phase", "total_cost", "mean_cost", "eval_ms"}
    costs = [c["total_cost"] for c in data["candidates"]]
    assert data["chosen"] == int(np.argmin(costs))
    assert data["fell"] is False
    assert data["realized_cost"] is not None and data["realized_cost"] > 0
    assert data["realized_steps"] == pytest.approx(1.0 / DT, abs=1)
    assert (out / "contacts.png").stat().st_size > 0 and (out / "forces.png").stat().st_size > 0
