"""The locomotion controller in MuJoCo: failed solves are counted and survived."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from gait_env.control.controller import LocomotionController
from gait_env.core.gait.gaits import get_gait
from gait_env.core.mpc.daqp_dense import DaqpDense
from gait_env.core.planning.reference import Command
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.sim.robot import MiniCheetah


def _run(controller: LocomotionController, seconds: float) -> None:
    with threadpool_limits(1):
        for _ in range(round(seconds / controller.config.leg_dt_s)):
            controller.tick()


@pytest.fixture()
def failing_solver(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Make every third QP solve fail (daqp, the default solver, returns no solution)."""
    calls = {"n": 0, "failed": 0}
    solve = DaqpDense.solve

    def sometimes_failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] % 3 == 0:
            calls["failed"] += 1
            return None
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(DaqpDense, "solve", sometimes_failing)
    return calls


def test_failed_solves_are_counted_and_the_trot_holds(failing_solver: dict[str, int]) -> None:
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, get_gait("trot"))
    controller.set_command(Command(0.5))
    _run(controller, 2.0)
    assert failing_solver["failed"] > 10
    assert controller.stats.mpc_failures == failing_solver["failed"]
    assert controller.stats.mpc_solves == failing_solver["n"]
    assert abs(robot.base_pos_world()[2] - controller.nominal_height_m) < 0.03
    assert np.degrees(np.abs(robot.base_rpy()[:2])).max() < 20.0


def test_with_no_plan_at_all_the_safe_command_carries_the_weight(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(DaqpDense, "solve", lambda *a, **k: None)
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, get_gait("stand"))
    _run(controller, 0.5)
    assert controller.stats.mpc_failures == controller.stats.mpc_solves > 0
    # No solution ever: the body weight shared among the stance feet.
    np.testing.assert_allclose(controller.stance_forces[:, 2].sum(), controller.mass_kg * GRAVITY_M_S2)
    np.testing.assert_allclose(controller.stance_forces[:, :2], 0.0)
    assert abs(robot.base_pos_world()[2] - controller.nominal_height_m) < 0.02


def test_the_mpc_starts_from_the_measured_state() -> None:
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, get_gait("trot"))
    controller.set_command(Command(1.0))
    seen: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    solve = controller.mpc.solve

    def recording_solve(x0, x_ref, *args, **kwargs):
        seen.append((x0.copy(), x_ref[0].copy(), controller.measured_state()))
        return solve(x0, x_ref, *args, **kwargs)

    controller.mpc.solve = recording_solve
    _run(controller, 0.5)
    assert len(seen) > 10
    for x0, _, measured in seen:
        np.testing.assert_array_equal(x0, measured)
    # ... and not from the reference, which runs ahead of the robot while it speeds up.
    gaps = [np.abs(x0[9] - ref[9]) for x0, ref, _ in seen]
    assert max(gaps) > 0.05


def test_late_touchdown_gives_a_late_foot_no_force_and_reaches_down() -> None:
    """With the rule on, a foot whose stance has begun in the air gets no MPC force and is
    pushed down; with it off (the default) nothing changes."""
    from dataclasses import replace

    from gait_env.core.controller_config import ControllerConfig, LegControlConfig

    config = ControllerConfig(legs=replace(LegControlConfig(), late_touchdown=True))
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, get_gait("trot"), config)
    controller.set_command(Command(0.5))
    _run(controller, 0.5)
    stance = controller.scheduler.contacts()
    leg = int(np.flatnonzero(stance)[0])
    controller._late_feet[leg] = True  # as if this foot had not touched down yet
    controller.mpc_step()
    assert np.all(controller.stance_forces[leg] == 0.0)
    assert controller.late_feet()[leg]
    robot.begin_step()
    tau_late = controller.leg_torques(stance)
    controller._late_feet[leg] = False
    tau_down = controller.leg_torques(stance)
    assert not np.allclose(tau_late[leg], tau_down[leg])
    robot.end_step()
    default = LocomotionController(robot, get_gait("trot"))
    default.set_command(Command(0.5))
    _run(default, 0.5)  # off by default: no foot is ever waited for, whatever the contacts
    assert not default.late_feet().any()


def test_a_gaits_footstep_overrides_reach_its_planner() -> None:
    """The gallop's tuning (stance points under the ab/ad joints, the full centrifugal term)
    changes its footstep settings and no other gait's; the compiled planner's array agrees."""
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, get_gait("trot"))
    gallop, trot = get_gait("gallop"), get_gait("trot")
    assert gallop.tuning.footstep_overrides() == {"lateral_offset_m": 0.0, "centrifugal_gain": 1.0}
    config = controller.footstep_config(gallop)
    assert (config.lateral_offset_m, config.centrifugal_gain) == (0.0, 1.0)
    assert (
        controller.footstep_config(trot).centrifugal_gain
        == controller.config.footstep.centrifugal_gain
        == 0.5
    )
    np.testing.assert_array_equal(controller.footstep_settings(gallop)[2:], [0.0, 1.0])
    np.testing.assert_array_equal(controller.footstep_settings(trot)[2:], [0.03, 0.5])
