"""The closed loop: one robot in MuJoCo and the locomotion controller that drives it.

:class:`ClosedLoop` is built from a controller config, a gait and a seed, and offers
what every runner needs (``gait-env run`` and ``transition``, the figures, the bench and
the env): the leg-control :meth:`~ClosedLoop.tick` (which returns the tick's positive
joint work, the one definition of energy), the MPC-step boundary with the fall check
(:meth:`~ClosedLoop.fall_check`), the MPC stage cost of the state now
(:meth:`~ClosedLoop.stage_cost`) and a snapshot of everything for an exact restore.

A fall: the body's up axis tilts more than 60 deg from vertical (:data:`FALL_UP_Z`), the
trunk drops below :data:`FALL_HEIGHT_M`, or any robot geom other than a foot touches the
ground.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from gait_env.control.controller import LocomotionController
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import Gait, get_gait
from gait_env.core.mpc.convex_mpc import STATE_DIM, stage_cost_terms
from gait_env.core.planning.reference import Command
from gait_env.sim.robot import MiniCheetah

# Seeded start: uniform perturbations of the home pose of at most these.
INIT_JOINT_NOISE_RAD = 0.02
INIT_BASE_VEL_NOISE_M_S = 0.05
# Fall detection.
FALL_UP_Z = 0.5  # z component of the body's up axis below this (tilt > 60 deg)
FALL_HEIGHT_M = 0.12


def perturb_home(
    robot: MiniCheetah,
    rng: np.random.Generator,
    joint_noise_rad: float = INIT_JOINT_NOISE_RAD,
    base_vel_noise_m_s: float = INIT_BASE_VEL_NOISE_M_S,
) -> None:
    """Perturb the robot's state: joint angles by U(+-joint_noise_rad), then (if the bound is
    not 0) the base's linear velocity by U(+-base_vel_noise_m_s), drawn from ``rng`` in that order."""
    qpos, qvel = robot.get_state()
    qpos[7:] += rng.uniform(-joint_noise_rad, joint_noise_rad, size=qpos.size - 7)
    if base_vel_noise_m_s:
        qvel[0:3] += rng.uniform(-base_vel_noise_m_s, base_vel_noise_m_s, size=3)
    robot.set_state(qpos, qvel)


def perturb_initial_state(robot: MiniCheetah, seed: int) -> None:
    """The seeded start of ``gait-env run`` and ``transition``: :func:`perturb_home` with
    ``default_rng(seed)`` and the default bounds; seed 0 leaves the state exact."""
    if seed == 0:
        return
    perturb_home(robot, np.random.default_rng(seed))


def fall_reason(robot: MiniCheetah) -> str | None:
    """Why the robot counts as fallen now (``"tilt"``, ``"height"``, ``"trunk contact"``), or
    None (needs fresh derived data: see :meth:`ClosedLoop.fall_check`)."""
    # The two scalars read in place (the same values as base_rot_world()[2, 2] and
    # base_pos_world()[2], without their copies: this runs at every MPC step).
    data = robot.data
    if data.xmat[robot.trunk_id, 8] < FALL_UP_Z:
        return "tilt"
    if data.qpos[2] < FALL_HEIGHT_M:
        return "height"
    if robot.trunk_touches_ground():
        return "trunk contact"
    return None


@dataclass
class LoopSnapshot:
    """Everything needed to put a :class:`ClosedLoop` back where it was."""

    data: mujoco.MjData
    controller: LocomotionController
    ticks: int


class ClosedLoop:
    """A :class:`MiniCheetah` at its home pose and a :class:`LocomotionController` driving it.

    Args:
        gait: the gait to start in (a :class:`Gait` or a library name); the gallop starts in
            its mirror image if ``command`` turns left fast (the controller chooses:
            :meth:`LocomotionController.gait_to_enter`).
        config: controller settings (defaults if None).
        seed: 0 starts at the exact home pose; another seed perturbs it
            (:func:`perturb_initial_state`).
        command: the first velocity command (standing still if None).
    """

    def __init__(
        self,
        gait: Gait | str,
        config: ControllerConfig | None = None,
        seed: int = 0,
        command: Command | None = None,
    ) -> None:
        self.config = config or ControllerConfig()
        self.robot = MiniCheetah(self.config.sim_dt_s)
        self.robot.reset_home()
        perturb_initial_state(self.robot, seed)
        self.controller = LocomotionController(self.robot, _gait(gait), self.config, command)
        self.ticks = 0
        self._state_weights = np.asarray(self.config.mpc.state_weights, dtype=float)

    def reset_home(
        self,
        rng: np.random.Generator | None = None,
        joint_noise_rad: float = INIT_JOINT_NOISE_RAD,
        base_vel_noise_m_s: float = INIT_BASE_VEL_NOISE_M_S,
    ) -> None:
        """Put the robot back at the home pose, perturbed from ``rng`` by :func:`perturb_home`
        if given (then call :meth:`restart`)."""
        self.robot.reset_home()
        if rng is not None:
            perturb_home(self.robot, rng, joint_noise_rad, base_vel_noise_m_s)

    def restart(self, gait: Gait | str, phase: float = 0.0) -> None:
        """Start the controller afresh from the robot's state, in ``gait`` at ``phase``; the
        tick count back at 0."""
        self.controller.reset(_gait(gait), phase)
        self.ticks = 0

    # --- timing ------------------------------------------------------------------------------
    @property
    def leg_dt_s(self) -> float:
        """Leg-control period, s."""
        return self.config.leg_dt_s

    @property
    def mpc_every_ticks(self) -> int:
        """Leg-control ticks per MPC step."""
        return self.config.mpc_every_ticks

    @property
    def at_mpc_step(self) -> bool:
        """Whether the next tick solves the MPC (an MPC-step boundary)."""
        return self.ticks % self.config.mpc_every_ticks == 0

    # --- the loop ----------------------------------------------------------------------------
    def tick(self) -> float:
        """One leg-control tick; returns its positive joint work, J: the torques applied
        times the joint velocities they produced, max(tau qdot, 0) summed, times the tick."""
        self.controller.tick()
        self.ticks += 1
        return self.robot.positive_joint_power_w() * self.config.leg_dt_s

    def fall_check(self) -> str | None:
        """Refresh the derived data and say why the robot has fallen, or None.

        The controller's split steps leave kinematics and contacts one step behind qpos;
        after this they describe the state now (call it at an MPC-step boundary). The
        position and velocity stages only (:meth:`MiniCheetah.refresh_kinematics`: the check
        and the state reads need no more, and mj_forward's acceleration stage would be paid at
        every boundary for nothing); the run steps on the same, bit for bit.
        """
        self.robot.refresh_kinematics()
        return fall_reason(self.robot)

    # --- the MPC's stage cost ----------------------------------------------------------------
    def reference_now(self) -> np.ndarray:
        """(13,) the body reference as of the last MPC step, untrimmed (roll = pitch = 0, height
        nominal; the gravity entry 0)."""
        ref = self.controller.reference
        state = np.zeros(STATE_DIM)
        state[2], state[3:5], state[5] = ref.yaw, ref.pos_xy, self.controller.nominal_height_m
        state[8], state[9:12] = ref.yaw_rate, ref.vel_world()
        return state

    def reference_next(self) -> np.ndarray:
        """(13,) the reference one MPC step on from the last MPC step (the first state of its
        plan, without the lateral and attitude trims: the command's reference, which costs are
        measured against)."""
        return self.controller.reference.trajectory(1, self.config.mpc.dt_s, trimmed=False)[0]

    def stage_cost(self, state: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
        """(||x - x_ref||_Q^2, alpha ||f||^2) of ``state`` against ``reference`` with the forces
        the MPC commands now, Q and alpha the MPC's
        (:func:`gait_env.core.mpc.convex_mpc.stage_cost_terms`)."""
        return stage_cost_terms(
            state,
            reference,
            self.controller.stance_forces,
            self._state_weights,
            self.config.mpc.force_weight,
        )

    # --- snapshot ----------------------------------------------------------------------------
    def snapshot(self) -> LoopSnapshot:
        """A copy of the whole loop: MuJoCo data (all of it, so that a restored run continues
        bit for bit), the controller (scheduler, reference, MPC, stats) and the tick count."""
        controller = copy.deepcopy(self.controller, memo={id(self.robot): self.robot})
        return LoopSnapshot(self.robot.snapshot(), controller, self.ticks)

    def restore(self, snap: LoopSnapshot) -> None:
        """Put the loop back at ``snap`` (which stays usable for further restores)."""
        self.robot.restore(snap.data)
        self.controller = copy.deepcopy(snap.controller, memo={id(self.robot): self.robot})
        self.ticks = snap.ticks


def _gait(gait: Gait | str) -> Gait:
    return get_gait(gait) if isinstance(gait, str) else gait
