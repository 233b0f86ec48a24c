"""The locomotion controller: scheduler, footstep planner, convex MPC and leg control.

Composed like Cheetah-Software's ConvexMPCLocomotion. Each leg-control tick
(``leg_dt_s``, 500 Hz by default):

1. every ``mpc_every_ticks`` ticks: advance the body reference, take the contact plan
   from the scheduler, plan the footholds, and solve the MPC from the measured state (where
   the gait asks for it, ``stance_torque_margin``, with the first step's normal forces capped
   by what each leg's joints can push in its pose: :mod:`gait_env.core.mpc.torque_caps`);
2. stance legs apply the MPC force of step 0 through the foot Jacobian,
   tau = -J^T f + bias (f is the ground's force on the foot, world frame);
3. swing legs follow a Bezier from lift-off to the foothold under Cartesian PD,
   gains in the body frame, plus the leg's gravity and Coriolis torques (bias);
4. where the gait asks for it (``whole_body``), the stance torques of step 2 are replaced by
   those of :mod:`gait_env.control.whole_body`, which account for the legs' own dynamics.

Steps 2 to 4 run compiled, all legs in one call (:mod:`gait_env.control.leg_tick`); their plain numpy
form is :mod:`gait_env.control.leg_tick_twin`.

The simulator's state serves as the state estimate. A failed QP is counted and
the controller holds a safe command: the previous plan's next forces if there is
one, else the body weight shared among the stance feet.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from gait_env.control.leg_tick import LegTick
from gait_env.control.whole_body import WholeBodyStance
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import Gait
from gait_env.core.gait.scheduler import GaitScheduler
from gait_env.core.kernels.plan_kernels import footholds, stance_feet, touchdown_times
from gait_env.core.legs import NUM_LEGS
from gait_env.core.mpc.convex_mpc import STATE_DIM, ConvexMPC, MPCSolution, SolveStatus
from gait_env.core.mpc.torque_caps import stance_force_caps
from gait_env.core.planning.footstep import FootstepConfig, centrifugal_setting
from gait_env.core.planning.reference import BodyReference, Command
from gait_env.core.settings import GaitSettings, resolve, table_for_turn
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.sim.robot import MiniCheetah


@dataclass
class ControllerStats:
    """Counters of one run: MPC timing (ms per solve, build + solve) and failures."""

    mpc_ms: list[float] = field(default_factory=list)
    mpc_build_ms: list[float] = field(default_factory=list)
    mpc_solve_ms: list[float] = field(default_factory=list)
    mpc_failures: int = 0
    mpc_solves: int = 0


class LocomotionController:
    """Drives a :class:`MiniCheetah` in a gait at a commanded velocity.

    Every gait's settings come from :func:`gait_env.core.settings.resolve` (the gait's own
    where it sets one, else the config's), read through :meth:`gait_settings`.

    Args:
        robot: the simulated robot (its state is the state estimate).
        gait: the gait to start in (its mirror image where ``command`` turns left fast enough:
            :meth:`gait_to_enter`).
        config: settings.
        command: the first velocity command (standing still if None).
    """

    def __init__(
        self,
        robot: MiniCheetah,
        gait: Gait,
        config: ControllerConfig | None = None,
        command: Command | None = None,
    ) -> None:
        self.robot = robot
        self.config = config or ControllerConfig()
        cfg = self.config
        self.mass_kg = robot.total_mass()
        self.hip_pos_body = robot.hip_pos_body()
        self.command = Command() if command is None else command
        gait = self.gait_to_enter(gait)
        self.scheduler = GaitScheduler(gait, 0.0, cfg.min_swing_fraction)
        # Each gait table's resolved settings (by value), and the last one asked for (by identity:
        # the gait in force is the same object from one MPC step to the next).
        self._settings: dict[Gait, GaitSettings] = {}
        self._settings_last: tuple[Gait, GaitSettings] | None = None
        # The tick's settings, read once (the config is frozen; its properties compute).
        self._mpc_every_ticks = cfg.mpc_every_ticks
        self._sim_substeps = cfg.sim_substeps
        self._leg_dt_s = cfg.leg_dt_s
        self._late_touchdown = False  # the gait in force's, set at reset and every MPC step
        self._whole_body: WholeBodyStance | None = None
        self._leg_tick = LegTick(robot)
        self._footstep_arrays: dict[FootstepConfig, np.ndarray] = {}
        # Called with (x0, x_ref, feet, plan) of every MPC step before it is solved (the bench
        # records the problems with it; a gait's first-step caps, first_step_caps(), are not
        # passed: the recorded trot has none); None: nothing.
        self.problem_hook: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], None] | None = None
        self.reset(gait)

    # --- lifecycle ---------------------------------------------------------------
    def reset(self, gait: Gait, phase: float = 0.0) -> None:
        """Start from the robot's current state (call after resetting the robot)."""
        robot, cfg = self.robot, self.config
        self.nominal_height_m = robot.nominal_height()
        # Height of a foot-sphere centre on the floor, read at the (standing) start.
        self.ground_foot_z = float(np.mean(robot.feet_pos_world()[:, 2]))
        # The lumped inertia is the whole robot's, at the current (standing) pose, from the MJCF.
        self.inertia_body = robot.lumped_inertia_body()
        self.mpc = ConvexMPC(self.mass_kg, self.inertia_body, cfg.mpc)
        self._whole_body = WholeBodyStance(
            robot, self.mass_kg, self.inertia_body, cfg.legs.whole_body_accel_weight, cfg.mpc.mu
        )
        self._leg_tick.invalidate()
        self.scheduler.reset(gait, phase)
        self.reference = BodyReference(self.nominal_height_m, cfg.reference)
        rpy = robot.base_rpy()
        self.reference.reset(
            robot.base_pos_world(), rpy[2], robot.base_lin_vel_body()[:2], robot.base_ang_vel_world()[2]
        )
        self.stats = ControllerStats()
        self.last_solution: MPCSolution | None = None
        self.stance_forces = np.zeros((NUM_LEGS, 3))
        self.footholds = robot.feet_pos_world().copy()
        self.liftoff_pos = robot.feet_pos_world().copy()
        self._stance = self.scheduler.contacts()
        self._late_feet = np.zeros(NUM_LEGS, dtype=bool)
        self._set_late_touchdown(self.gait_settings(gait).late_touchdown)
        self._solution_age = 0
        self._tick = 0
        self._update_swing_timing()

    def gait_to_enter(self, gait: Gait) -> Gait:
        """The table to start or enter ``gait`` in under the command now: its mirror image where
        the command turns left faster than the gait's ``mirror_turning_left_rad_s``, else itself
        (:func:`gait_env.core.settings.table_for_turn`). Score and switch to what this returns:
        the table is kept until the gait is left."""
        return table_for_turn(gait, self.command.yaw_rate)

    def gait_settings(self, gait: Gait) -> GaitSettings:
        """The effective settings of the gait table ``gait`` under this controller's config
        (:func:`gait_env.core.settings.resolve`, resolved once per table)."""
        last = self._settings_last
        if last is not None and last[0] is gait:
            return last[1]
        settings = self._settings.get(gait)
        if settings is None:
            settings = self._settings[gait] = resolve(gait, self.config)
        self._settings_last = (gait, settings)
        return settings

    def switch_gait(self, target: Gait, entry_phase: float, delay_s: float = 0.0) -> None:
        """Switch to ``target`` entering it at ``entry_phase`` (see :meth:`GaitScheduler.switch`;
        ``target`` as :meth:`gait_to_enter` gives it, for a gait with a mirror image)."""
        self.scheduler.switch(target, entry_phase, delay_s)
        self._update_swing_timing()

    def set_command(self, command: Command) -> None:
        """Set the velocity command (the reference ramps to it)."""
        self.command = command

    # --- state -------------------------------------------------------------------
    def measured_state(self) -> np.ndarray:
        """(13,) MPC state from the simulator: rpy (yaw unwrapped), position, world angular and
        linear velocity, and -g."""
        robot = self.robot
        x = np.empty(STATE_DIM)
        roll, pitch, yaw = robot.base_rpy_floats()
        x[0], x[1], x[2] = roll, pitch, self.reference.unwrap_yaw(yaw)
        qvel = robot.data.qvel
        x[3:6] = robot.data.qpos[0:3]
        x[6:9] = robot.base_ang_vel_world()
        x[9:12] = qvel[0:3]
        x[12] = -GRAVITY_M_S2
        return x

    # --- the loop ----------------------------------------------------------------
    def tick(self) -> None:
        """One leg-control tick: maybe an MPC step, leg torques, and the simulation steps."""
        robot = self.robot
        robot.begin_step()
        # The scheduler's own array, not a copy: it replaces it at a mode change and never
        # writes into it, so the same object means no change (4 bools otherwise: comparing
        # their bytes costs a tenth of a numpy reduction).
        stance = self.scheduler.contacts_view()
        if stance is not self._stance:
            if stance.tobytes() != self._stance.tobytes():
                changed = stance != self._stance
                lifted = changed & ~stance
                self.liftoff_pos[lifted] = robot.feet_pos_world()[lifted]
                if self._late_touchdown:
                    # _swing_start_s is still the start of the mode that just ended: a swing
                    # begun before the clock in force (a switch) is not waited for.
                    swung_in_gait = self._swing_start_s >= self.scheduler.clock_now.start_s
                    self._late_feet |= changed & stance & swung_in_gait
                    self._late_feet &= stance
                self._update_swing_timing()
            self._stance = stance
        if self._late_touchdown and self._late_feet.any():
            self._update_touchdowns()
        if self._tick % self._mpc_every_ticks == 0:
            self.mpc_step()
            self._update_swing_timing()
        # The torques, clipped, straight into ctrl (what apply_leg_torques(leg_torques()) does).
        self._leg_tick.apply(self, stance)
        robot.end_step()
        if self._sim_substeps > 1:
            robot.step(self._sim_substeps - 1)
        self.scheduler.advance(self._leg_dt_s)
        self._tick += 1

    def _update_touchdowns(self) -> None:
        """End the wait of each foot that touched down or has waited its window out."""
        sched = self.scheduler
        window = self.gait_settings(sched.gait).late_touchdown_window
        stance_s = np.maximum(self._swing_end_s - self._swing_start_s, 1e-9)
        waited = sched.time_s - self._swing_start_s >= window * stance_s
        self._late_feet &= ~(self.robot.feet_in_contact() | waited)

    def late_feet(self) -> np.ndarray:
        """(4,) bool, read-only view: feet in a planned stance that have not touched the ground
        yet (all False while the gait in force does not wait for them, see
        :meth:`_set_late_touchdown`; nothing is allocated per tick)."""
        return self._late_feet

    def _set_late_touchdown(self, on: bool) -> None:
        """Wait for late feet if the gait in force's ``late_touchdown`` says so; a gait that
        does not wait ends every wait, in place (the leg tick holds the array)."""
        if not on and self._late_touchdown:
            self._late_feet[:] = False
        self._late_touchdown = on

    def plan_horizon(
        self, scheduler: GaitScheduler, horizon: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contact plan (h, 4), stance-foot positions (h, 4, 3) and footholds (4, 3).

        A foot in stance now stays where it is until it lifts; every later stance is at the
        planned foothold of the scheduler's next touchdown.
        """
        plan = scheduler.contact_plan(horizon, self.config.mpc.dt_s)
        footholds = self.plan_footholds(scheduler)
        feet = np.empty((horizon, NUM_LEGS, 3))
        # The feet now as a view where it can be (stance_feet copies what it reads).
        stance_feet(plan, footholds, self.robot.data.site_xpos[self.robot.foot_site_rows], feet)
        return plan, feet, footholds

    def plan_footholds(self, scheduler: GaitScheduler) -> np.ndarray:
        """(4, 3) next touchdown point of each foot, world frame (compiled:
        :func:`gait_env.core.kernels.plan_kernels.footholds`, the arithmetic of
        :func:`gait_env.core.planning.footstep.plan_footholds`)."""
        robot, ref, data = self.robot, self.reference, self.robot.data
        now, last = scheduler.clock_now, scheduler.next_clock
        gait = now.gait
        # Time to touchdown: the mode's time left, plus the gait's swing for a foot in stance;
        # the stance after it, the next touchdown's gait's (scheduler.next_stance_duration_s).
        to_touchdown, next_stance = np.empty(NUM_LEGS), np.empty(NUM_LEGS)
        touchdown_times(
            scheduler.time_left_in_mode_s(),
            scheduler.contacts_view(),
            now._duty,
            gait.period_s,
            last._duty,
            last.gait.period_s,
            to_touchdown,
            next_stance,
        )
        out = np.empty((NUM_LEGS, 3))
        footholds(
            self.hip_pos_body,
            data.qpos[0:3],
            robot.base_yaw(),
            data.qvel[0:3],
            ref.vel_world(),
            ref.yaw_rate,
            to_touchdown,
            next_stance,
            self.ground_foot_z,
            self.footstep_settings(gait),
            out,
        )
        return out

    def footstep_settings(self, gait: Gait) -> np.ndarray:
        """(4,) the footstep settings of ``gait`` as :func:`gait_env.core.kernels.plan_kernels.footholds`
        takes them (one array per distinct footstep config)."""
        cfg = self.footstep_config(gait)
        settings = self._footstep_arrays.get(cfg)
        if settings is None:
            settings = np.array(
                [cfg.raibert_gain, cfg.max_offset_m, cfg.lateral_offset_m, centrifugal_setting(cfg)]
            )
            self._footstep_arrays[cfg] = settings
        return settings

    def footstep_config(self, gait: Gait) -> FootstepConfig:
        """The footstep planner's settings with ``gait``'s overrides (:meth:`gait_settings`)."""
        return self.gait_settings(gait).footstep

    def mpc_step(self) -> MPCSolution:
        """Advance the reference by one MPC step and solve the MPC from the measured state."""
        cfg = self.config.mpc
        robot = self.robot
        # Views, not base_pos_world()'s and base_lin_vel_world()'s copies: update reads two floats of each.
        data = robot.data
        settings = self.gait_settings(self.scheduler.gait)
        self._set_late_touchdown(settings.late_touchdown)
        # Each gait (and mirror image, whose offsets differ: its own trim_key) integrates its own trims.
        self.reference.set_trim_gains(
            settings.trim_key,
            settings.lateral_integral_gain_per_s,
            settings.roll_integral_gain_per_s,
            settings.pitch_integral_gain_per_s,
        )
        roll, pitch, _ = robot.base_rpy_floats()
        self.reference.update(cfg.dt_s, self.command, data.qpos[0:3], data.qvel[0:3], (roll, pitch))
        x0 = self.measured_state()
        # How long a switch may keep a foot down: it falls behind its hip at this speed.
        speed = float(np.hypot(x0[9], x0[10]))
        self.scheduler.max_stance_s = settings.switch_stance_travel_m / max(speed, 1e-6)
        x_ref = self.reference.trajectory(cfg.horizon_steps, cfg.dt_s)
        plan, feet, self.footholds = self.plan_horizon(self.scheduler, cfg.horizon_steps)
        # A foot late to touch down cannot push in this step: plan it without force. While the
        # gait does not wait for late feet none is waited for (late_feet() stays all False).
        if self._late_touchdown:
            plan[0] &= ~self.late_feet()
        if self.problem_hook is not None:
            self.problem_hook(x0, x_ref, feet, plan)
        caps = self.first_step_caps(settings.stance_torque_margin)
        solution = self.mpc.solve(x0, x_ref, feet, plan, settings.mpc_state_weights, first_step_fz_max=caps)
        self._record(solution)
        return solution

    def first_step_caps(self, margin: float | None) -> np.ndarray | None:
        """(4,) the feet's normal-force caps for the MPC's first step in the pose now, N
        (:func:`gait_env.core.mpc.torque_caps.stance_force_caps`), or None where ``margin`` is."""
        if margin is None:
            return None
        cfg = self.config.mpc
        jacobians = self.robot.foot_jacobians_world()
        return stance_force_caps(jacobians, self.robot.torque_limits(), cfg.mu, margin, cfg.fz_max_n)

    def _update_swing_timing(self) -> None:
        """Cache each swing's start and end times (they change only at mode changes and
        switches), so that a tick needs no scheduler query for them."""
        sched = self.scheduler
        self._swing_start_s = sched.time_s - sched.time_in_mode_s()
        self._swing_end_s = sched.time_s + sched.time_left_in_mode_s()

    def _record(self, solution: MPCSolution) -> None:
        stats = self.stats
        stats.mpc_solves += 1
        stats.mpc_build_ms.append(solution.build_ms)
        stats.mpc_solve_ms.append(solution.solve_ms)
        stats.mpc_ms.append(solution.build_ms + solution.solve_ms)
        if solution.status is SolveStatus.FAILED:
            stats.mpc_failures += 1
            self.stance_forces = self._safe_forces()
            self._solution_age += 1
        else:
            self.last_solution = solution
            self._solution_age = 0
            self.stance_forces = solution.first_forces.copy()

    def _safe_forces(self) -> np.ndarray:
        """(4, 3) forces to hold after a failed solve."""
        previous = self.last_solution
        step = self._solution_age + 1
        if previous is not None and step < len(previous.forces):
            return previous.forces[step].copy()
        forces = np.zeros((NUM_LEGS, 3))
        stance = self.scheduler.contacts()
        if stance.any():
            forces[stance, 2] = self.mass_kg * GRAVITY_M_S2 / stance.sum()
        return forces

    def leg_torques(self, stance: np.ndarray) -> np.ndarray:
        """(4, 3) joint torques, N m, unclipped, of the state after ``begin_step``: MPC forces
        for stance legs, swing PD for the others, and the whole-body map where the gait asks
        for it (a late foot is not in contact: the map treats it as a swing leg). Compiled
        (:mod:`gait_env.control.leg_tick`); the numpy form is :mod:`gait_env.control.leg_tick_twin`."""
        return self._leg_tick.torques(self, stance).copy()
