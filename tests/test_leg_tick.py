"""The compiled leg tick against its numpy reference, on recorded trot and bound states."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from gait_env.control.closed_loop import ClosedLoop
from gait_env.control.controller import LocomotionController
from gait_env.control.leg_tick import LegTick
from gait_env.control.leg_tick_twin import apply_twin, leg_torques_twin
from gait_env.core.controller_config import ControllerConfig, LegControlConfig
from gait_env.core.gait.gaits import get_gait
from gait_env.core.kernels import leg_kernels, whole_body_kernels
from gait_env.core.planning.reference import Command
from gait_env.sim.robot import MiniCheetah
from gait_env.studies.gait_run import RunSpec, run_gait

# Torques agree to float rounding (they are some 1e-15 apart): N m, and relative.
TOL = 1e-9


@dataclass
class TickState:
    """What a tick's torques depend on: the simulator's state and the controller's."""

    qpos: np.ndarray
    qvel: np.ndarray
    stance: np.ndarray
    controller: LocomotionController  # a copy, sharing the robot


def _record(
    gait: str, speed: float, late_touchdown: bool, seconds: float, every: int, switch_to: str | None
) -> tuple:
    """Run ``gait`` (switching to ``switch_to`` half-way, if given) and keep every ``every``-th
    tick's state (after mj_step1, before the torques)."""
    config = ControllerConfig(legs=LegControlConfig(late_touchdown=late_touchdown))
    loop = ClosedLoop(gait, config, seed=2, command=Command(vx=speed))
    robot, controller = loop.robot, loop.controller
    states: list[TickState] = []
    apply = controller._leg_tick.apply

    def recording(ctl: LocomotionController, stance: np.ndarray) -> None:
        if loop.ticks % every == 0:
            qpos, qvel = robot.get_state()
            kept = copy.deepcopy(ctl, memo={id(robot): robot})
            # The copy would carry this recorder as its apply (a function is not copied): it
            # gets the plain one, so that applying a recorded state records nothing.
            del kept._leg_tick.apply
            states.append(TickState(qpos, qvel, stance.copy(), kept))
        apply(ctl, stance)

    controller._leg_tick.apply = recording
    ticks = round(seconds / loop.leg_dt_s)
    for tick in range(ticks):
        if switch_to is not None and tick == ticks // 2:
            controller.switch_gait(get_gait(switch_to), 0.0)
        loop.tick()
    return robot, states


# gait, speed m/s, late touchdown, the gait switched to half-way (None: no switch).
CASES = {
    "trot": ("trot", 1.0, False, None),
    "trot_late_touchdown": ("trot", 1.0, True, None),
    "bound_whole_body": ("bound", 1.5, False, None),
    "bound_whole_body_late_touchdown": ("bound", 1.5, True, None),
    # The pronk: the map on, the swing feed-forward off and its own apex (configs/gaits.yaml).
    "pronk_whole_body": ("pronk", 0.5, False, None),
    # The gains are cached per gait: a switch must bring the new gait's (map on, here).
    "trot_to_bound": ("trot", 1.0, False, "bound"),
}


@pytest.fixture(scope="module", params=list(CASES))
def recorded(request):
    gait, speed, late, switch_to = CASES[request.param]
    # The late-touchdown runs a little longer: the bound's pitch compensation leaves its late
    # feet rarer (3 in the first 0.8 s, 6 in 1.2 s).
    seconds = 1.2 if late else 0.8
    robot, states = _record(gait, speed, late, seconds=seconds, every=3, switch_to=switch_to)
    return request.param, robot, states


def test_the_compiled_torques_are_the_reference_torques(recorded):
    name, robot, states = recorded
    swing = late = contact = 0
    for state in states:
        robot.set_state(state.qpos, state.qvel)  # kinematics, mass matrix and bias as mj_step1 made them
        controller = state.controller
        expected = leg_torques_twin(controller, state.stance)
        got = controller.leg_torques(state.stance)
        np.testing.assert_allclose(got, expected, rtol=TOL, atol=TOL)
        # apply() writes the same, clipped, into ctrl.
        controller._leg_tick.apply(controller, state.stance)
        lo, hi = robot.ctrl_range()
        np.testing.assert_allclose(robot.data.ctrl, np.clip(expected.reshape(-1), lo, hi), rtol=TOL, atol=TOL)
        swing += int((~state.stance).any())
        late += int(controller.late_feet().any())
        contact += int((state.stance & ~controller.late_feet()).any())
    # The recordings hold every branch of the law.
    assert swing > 20 and contact > 20
    if "late" in name:
        assert late > 3


def test_the_feet_jacobians_and_their_rates_are_mujocos():
    """The kernel's Jacobians (axis x arm) and Jdot qdot (the chain's velocities) against
    mj_jacSite and mj_jacDot, on random poses and velocities."""
    robot = MiniCheetah()
    robot.reset_home()
    model, data = robot.model, robot.data
    rng = np.random.default_rng(5)
    tick = LegTick(robot)
    ids = tick._ids
    jac, feet_vel, jdot = np.zeros((4, 3, model.nv)), np.zeros((4, 3)), np.zeros((3, model.nv))
    for _ in range(20):
        qpos, qvel = robot.get_state()
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
        qpos[7:] += rng.normal(0.0, 0.4, 12)
        qvel[:] = rng.normal(0.0, 2.0, model.nv)
        robot.set_state(qpos, qvel)
        leg_kernels.foot_kinematics(
            data.qpos, data.qvel, data.site_xpos, data.xmat, data.xanchor, data.xaxis,
            ids[0], ids[1:5], ids[5:17], jac, feet_vel,
        )  # fmt: skip
        robot.leg_kinematics()
        np.testing.assert_allclose(jac, robot.foot_jacobians_full(), atol=1e-14)
        np.testing.assert_allclose(feet_vel, robot.feet_vel_world(), atol=1e-13)
        for leg in range(4):
            bias = np.zeros(3)
            whole_body_kernels._foot_accel_bias(
                leg, data.qpos, data.qvel, data.site_xpos, data.xmat, data.xanchor, data.xaxis,
                ids[0], ids[1:5], ids[5:17], feet_vel[leg], bias,
            )  # fmt: skip
            site = robot.foot_site_ids[leg]
            mujoco.mj_jacDot(model, data, jdot, None, data.site_xpos[site], model.site_bodyid[site])
            np.testing.assert_allclose(bias, jdot @ data.qvel, rtol=1e-12, atol=1e-12)


def test_the_kernels_mass_matrix_is_mj_fullMs_and_a_copy_has_its_own_workspace():
    """The packed kernel copies MjData.M to the dense mass matrix as mj_fullM does, bit for
    bit; a deep copy of the tick (the controller's snapshot) keeps its views in its own
    workspace, not the original's."""
    loop = ClosedLoop("bound", seed=3, command=Command(vx=1.5))
    for _ in range(40):
        loop.tick()
    robot, controller = loop.robot, loop.controller
    tick = controller._leg_tick
    robot.begin_step()
    tick.torques(controller, controller.scheduler.contacts_view())
    expected = np.zeros((robot.model.nv, robot.model.nv))
    mujoco.mj_fullM(robot.model, robot.data, expected)
    assert tick._mass.tobytes() == expected.tobytes()
    twin = copy.deepcopy(tick)
    for name in ("_gains", "jac", "feet_vel", "tau", "_mass"):
        assert np.shares_memory(getattr(twin, name), twin._work), name
        assert not np.shares_memory(getattr(twin, name), tick._work), name
        assert getattr(twin, name).tobytes() == getattr(tick, name).tobytes(), name


# Keys of the summary that are wall-clock times, not the run's.
_TIMING_KEYS = {"mpc_solve_ms", "mpc_build_ms", "mpc_qp_ms", "real_time_factor", "wall_time_s"}


@pytest.mark.parametrize(("gait", "speed"), [("trot", 1.0), ("bound", 1.5)])
def test_a_closed_loop_run_is_the_reference_run(gait, speed, monkeypatch):
    """2 s of the trot and of the bound: the same trajectory and summary with either tick."""
    spec = RunSpec(gait, Command(vx=speed), duration_s=2.0, seed=1)
    compiled = run_gait(spec, log_every_ticks=5)
    monkeypatch.setattr(LegTick, "apply", staticmethod(apply_twin))
    reference = run_gait(spec, log_every_ticks=5)
    assert not compiled.fell
    for key, value in reference.log.arrays().items():
        np.testing.assert_allclose(compiled.log.arrays()[key], value, rtol=1e-8, atol=1e-8, err_msg=key)
    got, expected = compiled.summary(), reference.summary()
    for key in expected.keys() - _TIMING_KEYS:
        if isinstance(expected[key], float):
            assert got[key] == pytest.approx(expected[key], rel=1e-8, abs=1e-8), key
        else:
            assert got[key] == expected[key], key


@pytest.mark.parametrize("joints", [3, 12, 20, 100])
def test_the_compiled_joint_power_is_numpys_to_the_bit(joints) -> None:
    """robot.positive_joint_power_w's numpy form before it was compiled:
    ``float(np.maximum(actuator_force * qvel[6:], 0.0).sum())``, == on random states."""
    rng = np.random.default_rng(joints)
    for _ in range(200):
        force = rng.normal(scale=10.0, size=joints) * 10.0 ** rng.uniform(-3, 3, size=joints)
        qvel = rng.normal(scale=5.0, size=6 + joints)
        expected = float(np.maximum(force * qvel[6:], 0.0).sum())
        assert leg_kernels.positive_power_w(force, qvel) == expected
    force[0] = np.nan
    assert np.isnan(leg_kernels.positive_power_w(force, qvel))
