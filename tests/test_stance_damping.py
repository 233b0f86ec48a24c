"""The stance legs' damping (``legs.stance_kd``, gaits.yaml's ``stance_kd``): its force against a
hand computation from MuJoCo's Jacobians, per gait as the torques show it, and the bound's
envelope corner it was made for."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import default_library, get_gait
from gait_env.core.planning.reference import Command

# Different along each trunk axis, so that a gain applied in the wrong frame shows.
KD = (20.0, 35.0, 50.0)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    """A unit quaternion (w, x, y, z) some 10 to 20 degrees off level about a random axis."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(0.17, 0.35)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


def _loop(gait: str, stance_kd: tuple[float, float, float]) -> ClosedLoop:
    """``gait`` with every gait's stance damping replaced by ``stance_kd``."""
    base = get_gait(gait)
    tuned = replace(base, tuning=replace(base.tuning, stance_kd=stance_kd))
    return ClosedLoop(tuned, ControllerConfig(), seed=0)


def _moving_state(robot, rng: np.random.Generator, feet_still: bool) -> tuple[np.ndarray, np.ndarray, list]:
    """(qpos, qvel, the feet's (3, nv) mj_jacSite Jacobians) of a tilted trunk moving and
    turning; with ``feet_still`` the joint rates keep every foot still in the world."""
    model, data = robot.model, robot.data
    robot.reset_home()
    qpos, qvel = robot.get_state()
    qpos[3:7] = _rotation(rng)
    qvel[:] = 0.0
    qvel[0:3] = rng.normal(0.0, 0.5, 3)  # world, m/s
    qvel[3:6] = rng.normal(0.0, 1.5, 3)  # trunk frame, rad/s
    robot.set_state(qpos, qvel)
    jacs = []
    for leg in range(4):
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jac, None, robot.foot_site_ids[leg])
        jacs.append(jac)
        if feet_still:
            dofs = slice(6 + 3 * leg, 9 + 3 * leg)
            qvel[dofs] = -np.linalg.solve(jac[:, dofs], jac[:, 0:6] @ qvel[0:6])
    robot.set_state(qpos, qvel)
    return qpos, qvel, jacs


def _hand_damping(robot, qpos: np.ndarray, qvel: np.ndarray, jacs: list, legs, kd=KD) -> np.ndarray:
    """(4, 3) f_d = R (Kd * R^T (omega x (foot - trunk) - v_foot)) on ``legs``, zero elsewhere,
    from MuJoCo's arrays: omega the trunk's angular velocity in the world."""
    rot = robot.data.xmat[robot.trunk_id].reshape(3, 3)
    omega = rot @ qvel[3:6]
    damping = np.zeros((4, 3))
    for leg in legs:
        arm = robot.data.site_xpos[robot.foot_site_ids[leg]] - qpos[0:3]
        damping[leg] = rot @ (np.asarray(kd) * (rot.T @ (np.cross(omega, arm) - jacs[leg] @ qvel)))
    return damping


@pytest.mark.parametrize("feet_still", [True, False])
def test_the_damping_force_is_kd_times_the_feet_velocity_against_a_planted_foot(feet_still: bool) -> None:
    """On a tilted, turning and moving trunk (a trot: the stance torques are J^T of the leg's
    force) the torques with the damping less those without are each stance leg's ``J^T f_d``, J
    from mj_jacSite; a swing leg and a late foot get none. With joint rates that keep the feet
    still ``v_foot = 0``; with the joints still the feet move with the trunk,
    ``v_foot = v + omega x (foot - trunk)``."""
    rng = np.random.default_rng(3)
    damped, plain = _loop("trot", KD), _loop("trot", (0.0, 0.0, 0.0))
    robot = damped.robot
    qpos, qvel, jacs = _moving_state(robot, rng, feet_still)
    stance = np.array([True, False, True, True])  # FL swings
    late = np.array([False, False, False, True])  # HL's stance has begun, it has not touched
    torques = {}
    for name, loop in (("damped", damped), ("plain", plain)):
        loop.robot.set_state(qpos, qvel)
        loop.controller.stance_forces = np.tile([0.0, 0.0, 20.0], (4, 1))
        loop.controller._late_feet[:] = late
        torques[name] = loop.controller.leg_torques(stance)
    expected = _hand_damping(robot, qpos, qvel, jacs, legs=(0, 2))
    for leg in range(4):
        if feet_still:
            np.testing.assert_allclose(jacs[leg] @ qvel, 0.0, atol=1e-12)
        dofs = slice(6 + 3 * leg, 9 + 3 * leg)
        got = torques["damped"][leg] - torques["plain"][leg]
        np.testing.assert_allclose(got, jacs[leg][:, dofs].T @ expected[leg], rtol=1e-9, atol=1e-9)
    assert np.linalg.norm(expected[[0, 2]], axis=1).min() > 1.0  # the stance legs' case is not a trivial zero


def test_the_whole_body_map_is_handed_the_ground_force_less_the_damping() -> None:
    """In the bound (whole-body map on) the stance legs' torques are the map's for the ground
    force ``f - f_d``, f_d by hand: the map's own numpy form fed that force gives the compiled
    tick's torques."""
    rng = np.random.default_rng(4)
    loop = _loop("bound", KD)
    robot, controller = loop.robot, loop.controller
    qpos, qvel, jacs = _moving_state(robot, rng, feet_still=True)
    stance = np.array([True, True, False, False])  # the front pair down, the hind legs swing
    forces = np.array([[5.0, -3.0, 60.0], [-4.0, 2.0, 55.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    controller.stance_forces = forces.copy()
    got = controller.leg_torques(stance)
    swing_rows = got.copy()  # the map keeps the swing legs' rows of the usual law
    robot.leg_kinematics()  # the Jacobians the numpy map reads
    expected = controller._whole_body.stance_torques(
        stance, forces - _hand_damping(robot, qpos, qvel, jacs, (0, 1)), swing_rows
    )
    np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-8)
    undamped = controller._whole_body.stance_torques(stance, forces, swing_rows)
    assert np.abs(got - undamped)[:2].max() > 0.1  # the damping changed the stance torques


def test_a_stance_foot_under_a_still_trunk_gets_no_damping() -> None:
    """Standing still (trunk and feet at rest) the damping adds nothing: the torques are those
    without it to the bit."""
    damped, plain = _loop("trot", KD), _loop("trot", (0.0, 0.0, 0.0))
    stance = np.ones(4, dtype=bool)
    got = []
    for loop in (damped, plain):
        loop.robot.reset_home()
        loop.controller.stance_forces = np.tile([0.0, 0.0, 20.0], (4, 1))
        got.append(loop.controller.leg_torques(stance))
    assert got[0].tobytes() == got[1].tobytes()


@pytest.mark.parametrize("name", sorted(set(default_library()) - {"stand"}))
def test_the_shipped_gaits_damp_the_axes_they_are_tuned_for(name: str) -> None:
    """Each shipped gait's damping as its torques show it: on a tilted, turning, moving trunk
    with the joints still (the feet move with the trunk), the torques less those without
    damping, mapped back to foot forces through J^T (mj_jacSite) and divided by the hand
    computation's foot velocity against the planted point, in the trunk frame, give the gain
    along each axis, the same on the four stance legs. The bound and the gallop damp the
    vertical only, the trot the horizontal only, the other gaits nothing (the whole-body map
    off here, so that the stance torques are J^T f; the map's damping is the test above)."""
    gait = get_gait(name)
    gait = replace(gait, tuning=replace(gait.tuning, whole_body=False))
    undamped = replace(gait, tuning=replace(gait.tuning, stance_kd=(0.0, 0.0, 0.0)))
    loops = [ClosedLoop(g, ControllerConfig(), seed=0) for g in (gait, undamped)]
    robot = loops[0].robot
    qpos, qvel, jacs = _moving_state(robot, np.random.default_rng(5), feet_still=False)
    stance = np.ones(4, dtype=bool)
    torques = []
    for loop in loops:
        loop.robot.set_state(qpos, qvel)
        loop.controller.stance_forces = np.tile([0.0, 0.0, 20.0], (4, 1))
        torques.append(loop.controller.leg_torques(stance))
    rot = robot.data.xmat[robot.trunk_id].reshape(3, 3)
    unit = _hand_damping(robot, qpos, qvel, jacs, legs=range(4), kd=(1.0, 1.0, 1.0))  # Kd = 1
    gains = np.empty((4, 3))
    for leg in range(4):
        dofs = slice(6 + 3 * leg, 9 + 3 * leg)
        force = np.linalg.solve(jacs[leg][:, dofs].T, torques[0][leg] - torques[1][leg])
        velocity_body = rot.T @ unit[leg]
        assert np.abs(velocity_body).min() > 0.05  # each axis moves: a zero gain is a zero gain
        gains[leg] = (rot.T @ force) / velocity_body
    np.testing.assert_allclose(gains, np.tile(gains[0], (4, 1)), rtol=1e-7, atol=1e-7)
    damped_axes = {"bound": (False, False, True), "gallop": (False, False, True), "trot": (True, True, False)}
    np.testing.assert_array_equal(gains[0] > 1e-6, damped_axes.get(name, (False, False, False)), err_msg=name)
    assert np.all(gains[0] > -1e-6)  # damping, never a push along the motion


def test_the_bound_turning_at_three_m_per_s_holds() -> None:
    """The envelope's corner (2.25 m/s^2 sideways): 6 s from start 1 at 3 m/s turning at
    0.75 rad/s hold, with the peak pitch the damping keeps under the envelope's 15 degrees."""
    loop = ClosedLoop("bound", seed=1, command=Command(vx=3.0, yaw_rate=0.75))
    pitch = []
    for tick in range(int(6.0 / loop.leg_dt_s)):
        loop.tick()
        if loop.at_mpc_step and loop.fall_check() is not None:
            break
        if tick * loop.leg_dt_s >= 1.0:
            pitch.append(loop.robot.base_rpy()[1])
    assert loop.fall_check() is None, loop.fall_check()
    assert np.degrees(np.max(np.abs(pitch))) < 15.0
