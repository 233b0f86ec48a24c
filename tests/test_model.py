"""The Mini Cheetah MJCF and its MuJoCo wrapper: counts, mass, standing, Jacobians, contacts."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from gait_env.core.legs import LEG_FRONT_SIGN, LEG_NAMES, LEG_SIDE_SIGN, NUM_LEGS
from gait_env.sim.robot import FOOT_GEOM, MiniCheetah

GRAVITY = 9.81
# facts.md, kg: body 3.3, per leg ab/ad 0.54, thigh 0.634, shank 0.064, and 12 rotors of 0.055.
FACTS_BODY_KG, FACTS_LEG_KG, FACTS_ROTOR_KG = 3.3, (0.54, 0.634, 0.064), 0.055
TRUNK_INERTIA = np.diag([0.011253, 0.036203, 0.042673])


@pytest.fixture()
def robot() -> MiniCheetah:
    r = MiniCheetah()
    r.reset_home()
    return r


def stand(robot: MiniCheetah, seconds: float, kp: float = 40.0, kd: float = 1.0) -> None:
    """Hold the current joint angles with a joint PD through ctrl for ``seconds``."""
    q_des = robot.joint_pos()
    for _ in range(round(seconds / robot.model.opt.timestep)):
        robot.apply_leg_torques(kp * (q_des - robot.joint_pos()) - kd * robot.joint_vel())
        robot.step()


def test_golden_counts(robot: MiniCheetah) -> None:
    assert (robot.model.nq, robot.model.nv, robot.model.nu) == (19, 18, 12)
    assert robot.model.opt.timestep == 0.002


def test_total_mass_matches_facts(robot: MiniCheetah) -> None:
    """The robot's mass is MuJoCo's own sum over the trunk's subtree (model.body_subtreemass),
    and the MJCF's bodies hold facts.md's parts: the trunk the body and the four ab/ad rotors,
    each ab/ad and thigh link its own rotor (the hip's and the knee's), the shank none."""
    model = robot.model
    trunk = robot.trunk_id
    assert robot.total_mass() == pytest.approx(model.body_subtreemass[trunk], rel=1e-12)
    assert model.body_mass[trunk] == pytest.approx(FACTS_BODY_KG + 4 * FACTS_ROTOR_KG, abs=1e-9)
    for leg in LEG_NAMES:
        for link, facts_kg, rotors in zip(("abad", "thigh", "shank"), FACTS_LEG_KG, (1, 1, 0), strict=True):
            mass = model.body(f"{leg}_{link}").mass[0]
            assert mass == pytest.approx(facts_kg + rotors * FACTS_ROTOR_KG, abs=1e-9), f"{leg}_{link}"
    facts_total = FACTS_BODY_KG + 4 * sum(FACTS_LEG_KG) + 12 * FACTS_ROTOR_KG
    assert robot.total_mass() == pytest.approx(facts_total, abs=1e-9)


def test_home_keyframe_within_joint_ranges(robot: MiniCheetah) -> None:
    ranges = robot.model.jnt_range[1:].reshape(NUM_LEGS, 3, 2)
    q = robot.joint_pos()
    assert np.all(q > ranges[..., 0]) and np.all(q < ranges[..., 1])
    assert robot.base_pos_world()[2] == pytest.approx(robot.nominal_height())
    assert robot.nominal_height() == pytest.approx(0.29)


def test_home_feet_under_hips_touching_floor(robot: MiniCheetah) -> None:
    feet = robot.feet_pos_world()
    hips_world = robot.base_pos_world() + robot.hip_pos_body()
    np.testing.assert_allclose(feet[:, 0], hips_world[:, 0], atol=1e-6)
    radius = np.array([robot.model.geom(FOOT_GEOM.format(leg=leg)).size[0] for leg in LEG_NAMES])
    penetration = radius - feet[:, 2]
    assert np.all(penetration >= 0.0) and np.all(penetration < 2e-3)
    assert robot.feet_in_contact().all()
    assert not robot.trunk_touches_ground()


def test_stand_with_joint_pd(robot: MiniCheetah) -> None:
    stand(robot, 2.0)
    assert abs(robot.base_pos_world()[2] - robot.nominal_height()) < 0.02
    assert robot.feet_in_contact().all()
    assert not robot.trunk_touches_ground()
    assert np.all(np.abs(robot.base_rpy()[:2]) < 0.05)


def test_ground_reaction_supports_weight(robot: MiniCheetah) -> None:
    stand(robot, 1.0)
    force = np.zeros(6)
    normal = 0.0
    for i in range(robot.data.ncon):
        mujoco.mj_contactForce(robot.model, robot.data, i, force)
        normal += force[0]
    weight = robot.total_mass() * GRAVITY
    assert abs(normal - weight) < 0.03 * weight


def test_foot_jacobians_match_finite_differences(robot: MiniCheetah) -> None:
    rng = np.random.default_rng(0)
    qpos, qvel = robot.get_state()
    qpos[7:] += rng.uniform(-0.2, 0.2, 12)
    qpos[3:7] = [0.98, 0.1, -0.1, 0.15]
    qpos[3:7] /= np.linalg.norm(qpos[3:7])
    robot.set_state(qpos, qvel)
    jac = robot.foot_jacobians_world()
    assert jac.shape == (NUM_LEGS, 3, 3)
    eps = 1e-6
    model, data = robot.model, robot.data
    for leg in range(NUM_LEGS):
        for j in range(3):
            qp = qpos.copy()
            qp[7 + 3 * leg + j] += eps
            data.qpos[:] = qp
            mujoco.mj_kinematics(model, data)
            plus = robot.feet_pos_world()
            qp[7 + 3 * leg + j] -= 2 * eps
            data.qpos[:] = qp
            mujoco.mj_kinematics(model, data)
            minus = robot.feet_pos_world()
            fd = (plus - minus) / (2 * eps)
            np.testing.assert_allclose(jac[leg, :, j], fd[leg], atol=1e-6)
            other = np.arange(NUM_LEGS) != leg
            np.testing.assert_allclose(fd[other], 0.0, atol=1e-9)


def test_feet_velocity_matches_jacobian(robot: MiniCheetah) -> None:
    qpos, _ = robot.get_state()
    qvel = np.random.default_rng(1).normal(size=robot.model.nv)
    robot.set_state(qpos, qvel)
    p0 = robot.feet_pos_world()
    v = robot.feet_vel_world()
    dt = 1e-6
    mujoco.mj_integratePos(robot.model, robot.data.qpos, qvel, dt)
    mujoco.mj_kinematics(robot.model, robot.data)
    np.testing.assert_allclose(v, (robot.feet_pos_world() - p0) / dt, atol=1e-4)


def test_hip_positions(robot: MiniCheetah) -> None:
    expected = np.array(
        [[0.19 * f, 0.049 * s, 0.0] for f, s in zip(LEG_FRONT_SIGN, LEG_SIDE_SIGN, strict=True)]
    )
    np.testing.assert_allclose(robot.hip_pos_body(), expected, atol=1e-12)


def test_lumped_inertia(robot: MiniCheetah) -> None:
    inertia = robot.lumped_inertia_body()
    np.testing.assert_allclose(inertia, inertia.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(inertia) > 0.0)
    assert np.all(np.linalg.eigvalsh(inertia - TRUNK_INERTIA) > 0.0)


def test_base_velocity_frames(robot: MiniCheetah) -> None:
    qpos, qvel = robot.get_state()
    qpos[3:7] = [np.cos(0.3), 0.0, 0.0, np.sin(0.3)]  # yaw 0.6 rad
    qvel[:6] = [1.0, 0.0, 0.0, 0.2, 0.0, 0.5]
    robot.set_state(qpos, qvel)
    np.testing.assert_allclose(robot.base_rpy(), [0.0, 0.0, 0.6], atol=1e-12)
    rot = robot.base_rot_world()
    np.testing.assert_allclose(robot.base_lin_vel_body(), rot.T @ [1.0, 0.0, 0.0])
    np.testing.assert_allclose(robot.base_ang_vel_world(), rot @ [0.2, 0.0, 0.5])
    np.testing.assert_allclose(robot.base_ang_vel_body(), [0.2, 0.0, 0.5])


def test_torque_limits_and_clipping(robot: MiniCheetah) -> None:
    limits = robot.torque_limits()
    np.testing.assert_array_equal(limits, np.tile([18.0, 18.0, 28.0], (NUM_LEGS, 1)))
    robot.apply_leg_torques(np.full((NUM_LEGS, 3), -100.0))
    np.testing.assert_array_equal(robot.data.ctrl, -limits.ravel())


def test_fall_is_detected(robot: MiniCheetah) -> None:
    qpos, qvel = robot.get_state()
    qpos[2] = 0.04  # trunk box half-height is 0.05: lying on the floor
    robot.set_state(qpos, qvel)
    assert robot.trunk_touches_ground()
