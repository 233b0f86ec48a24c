"""The numpy twin of the compiled leg-control tick: the same law, written plainly, to hold the
compiled one to.

:func:`leg_torques_twin` is the leg law of :mod:`gait_env.control.leg_tick` in numpy: MuJoCo's
foot Jacobians (``mj_jacSite``), numpy leg by leg and
:class:`gait_env.control.whole_body.WholeBodyStance` for the stance map.
``tests/test_leg_tick.py`` holds the compiled tick to it on recorded trot and bound states, and
``gait-env bench --sections leg_tick`` times the two on the same states (both through
:func:`apply_twin`). Nothing in the loop calls it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gait_env._moved import renamed
from gait_env.core.kernels.swing import swing_reference

if TYPE_CHECKING:
    from gait_env.control.leg_tick import LegPlan


def leg_torques_twin(controller: LegPlan, stance: np.ndarray) -> np.ndarray:
    """(4, 3) joint torques, N m, of the controller's state now (read after ``begin_step``):
    MPC forces for stance legs (with their damping), swing PD for the others, the whole-body map
    where the gait asks for it. Unclipped (the robot clips when it applies them)."""
    damping = stance_damping_forces(controller, stance)
    tau = _leg_law_twin(controller, stance, damping)
    if controller.gait_settings(controller.scheduler.gait).whole_body:
        # A late foot is not in contact: the map treats it as a swing leg.
        contact = stance & ~controller.late_feet()
        if contact.any():
            # The ground's forces the damped legs ask for: the MPC's less the damping's.
            forces = controller.stance_forces - damping
            tau = controller._whole_body.stance_torques(contact, forces, tau)
    return tau


def stance_damping_forces(controller: LegPlan, stance: np.ndarray) -> np.ndarray:
    """(4, 3) each stance foot's damping force, world frame, N (zero for swing and late feet):
    ``R (Kd * (R^T (omega x (foot - trunk) - v_foot)))``, ``Kd`` the gait's ``stance_kd`` along the
    trunk's axes, ``omega`` the trunk's angular velocity (world), ``v_foot`` the foot's (world)."""
    robot = controller.robot
    kd = np.asarray(controller.gait_settings(controller.scheduler.gait).stance_kd, dtype=float)
    damping = np.zeros((len(stance), 3))
    down = stance & ~controller.late_feet()
    if not down.any() or not kd.any():
        return damping
    feet_pos, feet_vel, _ = robot.leg_kinematics()
    rot = robot.base_rot_world()
    arm = feet_pos[down] - robot.data.qpos[0:3]
    error = np.cross(robot.base_ang_vel_world(), arm) - feet_vel[down]
    damping[down] = ((error @ rot) * kd) @ rot.T
    return damping


def apply_twin(controller: LegPlan, stance: np.ndarray) -> None:
    """The tick's torque step as it was: :func:`leg_torques_twin`, then the robot's
    ``apply_leg_torques`` (the clip into ``ctrl``). A drop-in for ``LegTick.apply``'s call."""
    controller.robot.apply_leg_torques(leg_torques_twin(controller, stance))


def _leg_law_twin(controller: LegPlan, stance: np.ndarray, damping: np.ndarray) -> np.ndarray:
    robot, cfg = controller.robot, controller.config.legs
    settings = controller.gait_settings(controller.scheduler.gait)
    feet_pos, feet_vel, jac_stacked = robot.leg_kinematics()
    # Foot force to command, world frame: minus the ground's force on a stance foot, plus its damping.
    force = damping - controller.stance_forces
    late = controller.late_feet()
    swing = np.flatnonzero(~stance)
    if swing.size == 0 and not late.any():
        return robot.leg_generalized_torques(force.reshape(-1) @ jac_stacked) + robot.leg_bias_torques()
    rot = robot.base_rot_world()
    force = force.copy()
    kp, kd = np.asarray(cfg.swing_kp), np.asarray(cfg.swing_kd)
    if late.any():
        # Reach straight down, below the ground, under the swing PD until the foot touches.
        target = feet_pos[late].copy()
        target[:, 2] = controller.ground_foot_z - settings.reach_down_m
        pos_err = (target - feet_pos[late]) @ rot
        vel_err = -feet_vel[late] @ rot
        force[late] = (pos_err * kp + vel_err * kd) @ rot.T
    if swing.size == 0:
        return robot.leg_generalized_torques(force.reshape(-1) @ jac_stacked) + robot.leg_bias_torques()
    start = controller._swing_start_s[swing]
    duration = controller._swing_end_s[swing] - start
    progress = (controller.scheduler.time_s - start) / np.maximum(duration, 1e-9)
    apex = settings.swing_apex_m
    pos_des, vel_des, acc_des = swing_reference(
        controller.liftoff_pos[swing], controller.footholds[swing], apex, progress, duration
    )
    # Cartesian PD, gains along the body axes.
    pos_err = (pos_des - feet_pos[swing]) @ rot
    vel_err = (vel_des - feet_vel[swing]) @ rot
    force[swing] = (pos_err * kp + vel_err * kd) @ rot.T
    tau = robot.leg_generalized_torques(force.reshape(-1) @ jac_stacked) + robot.leg_bias_torques()
    # Feed-forward of the swing legs: M_leg J^-1 a_des.
    if settings.swing_feedforward:
        qdd = np.linalg.solve(robot.leg_jacobians()[swing], acc_des[:, :, None])
        tau[swing] += (robot.leg_mass_matrices()[swing] @ qdd)[:, :, 0]
    return tau


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
