"""The whole-body stance map against known answers of the rigid-body dynamics."""

import mujoco
import numpy as np
import pytest

from gait_env.control.closed_loop import ClosedLoop
from gait_env.control.whole_body import WholeBodyStance
from gait_env.core.controller_config import ControllerConfig, LegControlConfig
from gait_env.core.planning.reference import Command
from gait_env.sim.robot import MiniCheetah


def _standing_robot(seed: int) -> MiniCheetah:
    robot = MiniCheetah()
    robot.reset_home()
    rng = np.random.default_rng(seed)
    qvel = np.zeros(robot.model.nv)
    qvel[0:3] = rng.normal(0.0, 0.5, 3)  # trunk linear velocity, world
    qvel[6:] = rng.normal(0.0, 1.0, 12)  # joint rates
    robot.set_state(robot.data.qpos.copy(), qvel)
    robot.begin_step()
    robot.leg_kinematics()
    return robot


def _forces(rng: np.random.Generator) -> np.ndarray:
    forces = np.zeros((4, 3))
    forces[:, 2] = rng.uniform(10.0, 40.0, 4)
    forces[:, 0:2] = rng.uniform(-0.3, 0.3, (4, 2)) * forces[:, 2:3]
    return forces


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_with_massless_legs_the_mpc_forces_are_already_right(seed):
    """Legs of no mass leave one rigid body, the trunk: the MPC model is then exact, so the map
    must keep the MPC's forces and acceleration (MuJoCo's mass matrix against Newton-Euler)."""
    robot = MiniCheetah()
    model = robot.model
    legs = [b for b in robot._robot_bodies if b != robot._trunk]
    model.body_mass[legs] = 1e-9
    model.body_inertia[legs] = 1e-12
    model.dof_armature[:] = 0.0
    robot = _reload(robot)
    # A tilted and turned trunk, so that world and trunk frames differ.
    qpos = robot.data.qpos.copy()
    quat = np.random.default_rng(seed + 10).normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    robot.set_state(qpos, np.zeros(model.nv))
    robot.begin_step()
    robot.leg_kinematics()
    trunk = robot._trunk
    wb = WholeBodyStance(robot, float(model.body_mass[trunk]), np.diag(model.body_inertia[trunk]), 1.0, 10.0)
    forces = _forces(np.random.default_rng(seed))
    solution = wb.solve(np.ones(4, dtype=bool), forces, np.zeros((4, 3)))
    np.testing.assert_allclose(solution.forces, forces, atol=1e-6)
    np.testing.assert_allclose(solution.trunk_accel, solution.target_accel, atol=1e-6)


def _reload(robot: MiniCheetah) -> MiniCheetah:
    robot.reset_home()
    robot.begin_step()
    robot.leg_kinematics()
    return robot


@pytest.mark.parametrize("stance", [(1, 1, 1, 1), (1, 0, 0, 1), (0, 1, 0, 0)])
def test_the_trunk_rows_of_the_dynamics_hold(stance):
    """With the real legs the forces change, and the six unactuated rows of
    M qdd + h = S^T tau + J^T f hold for the answer (qdd rebuilt leg by leg)."""
    robot = _standing_robot(3)
    stance = np.array(stance, dtype=bool)
    mass, inertia = robot.total_mass(), robot.lumped_inertia_body()
    wb = WholeBodyStance(robot, mass, inertia, 1.0, 10.0)
    rng = np.random.default_rng(4)
    forces = _forces(rng)
    tau = rng.normal(0.0, 2.0, (4, 3))
    solution = wb.solve(stance, forces, tau)
    assert not np.allclose(solution.forces, forces[stance], atol=1e-3)
    m_full = robot.full_mass_matrix().copy()
    bias = robot.data.qfrc_bias.copy()
    jac = robot.foot_jacobians_full()
    qdd = np.zeros(robot.model.nv)
    qdd[0:6] = solution.trunk_accel
    for k in range(4):
        dofs = slice(6 + 3 * k, 9 + 3 * k)
        if stance[k]:
            jacdot = np.zeros((3, robot.model.nv))
            body = robot.model.site_bodyid[robot._foot_sites[k]]
            mujoco.mj_jacDot(robot.model, robot.data, jacdot, None, robot.feet_pos_world()[k], body)
            # The foot does not accelerate.
            foot_accel_bias = jac[k][:, 0:6] @ qdd[0:6] + jacdot @ robot.data.qvel
            qdd[dofs] = np.linalg.solve(jac[k][:, dofs], -foot_accel_bias)
        else:
            leg_force = tau[k] - bias[dofs] - m_full[dofs, 0:6] @ qdd[0:6]
            qdd[dofs] = np.linalg.solve(m_full[dofs, dofs], leg_force)
    contact_force = sum(jac[k].T @ f for k, f in zip(np.flatnonzero(stance), solution.forces, strict=True))
    np.testing.assert_allclose((m_full @ qdd + bias)[0:6], contact_force[0:6], atol=1e-6)
    # The stance legs' torques close their own rows; the swing legs keep theirs.
    generalized = m_full @ qdd + bias - contact_force
    for k in range(4):
        expected = generalized[6 + 3 * k : 9 + 3 * k] if stance[k] else tau[k]
        np.testing.assert_allclose(solution.torques[k], expected, atol=1e-6)


def test_a_pronk_turning_on_the_spot_holds_with_it():
    """The pronk turning in place at 0.5 rad/s (the gait's default, whole-body stance on)."""
    loop = ClosedLoop("pronk", ControllerConfig(), seed=1, command=Command(0.0, 0.0, 0.5))
    for _ in range(round(3.0 / loop.config.leg_dt_s)):
        loop.tick()
    assert loop.fall_check() is None
    assert abs(np.degrees(loop.robot.base_rpy()[0])) < 10.0


def test_the_gaits_that_use_it_are_the_bound_the_gallop_and_the_pronk():
    """As the torques show it: at the home pose, every foot down pushing a known force, a
    gait's stance torques differ from those of the same gait with the map off (J^T f: the legs'
    own weight and the trunk's coupling move them) in the bound, the gallop and the pronk only;
    the controller's default is off."""
    from dataclasses import replace

    from gait_env.core.gait.gaits import default_library

    assert not LegControlConfig().whole_body
    forces = np.tile([2.0, -1.0, 22.0], (4, 1))
    uses_map = set()
    for name, gait in default_library().items():
        plain = replace(gait, tuning=replace(gait.tuning, whole_body=False))
        torques = []
        for g in (gait, plain):
            loop = ClosedLoop(g, ControllerConfig(), seed=0)
            loop.robot.reset_home()
            loop.controller.stance_forces = forces.copy()
            torques.append(loop.controller.leg_torques(np.ones(4, dtype=bool)))
        if np.abs(torques[0] - torques[1]).max() > 1e-3:
            uses_map.add(name)
    assert uses_map == {"bound", "gallop", "pronk"}
