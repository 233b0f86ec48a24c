"""Scoring transition candidates from a running controller (seed section III, eq. 16).

The mathematics (the candidate phases, the evaluation horizon, the shared condensation of
every candidate's QP, the choice) is :mod:`gait_env.core.candidates`; this module reads the
controller's state, plans every candidate's contacts and footholds, and scores them
(``qp``: one QP solve each; ``rollout``: a closed-loop rollout on the lumped model).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import replace
from functools import lru_cache

import numpy as np

from gait_env.controller import LocomotionController
from gait_env.core.candidates import (
    CandidateResult,
    EvalHorizon,
    EvalMethod,
    SharedCondensation,
    TransitionConfig,
    horizon_steps,
    rollout_feet,
)
from gait_env.core.footstep import plan_footholds
from gait_env.core.gaits import Gait
from gait_env.core.legs import NUM_LEGS
from gait_env.core.mpc import ConvexMPC, MPCConfig, SolveStatus, stage_cost_terms
from gait_env.core.scheduler import GaitScheduler


@lru_cache(maxsize=16)
def _evaluation_mpc(mass_kg: float, inertia: tuple[float, ...], config: MPCConfig) -> ConvexMPC:
    """An MPC like the controller's with room for ``config.horizon_steps`` steps (cached)."""
    return ConvexMPC(mass_kg, np.array(inertia).reshape(3, 3), config)


def evaluation_mpc(controller: LocomotionController, steps: int) -> ConvexMPC:
    """The controller's MPC settings with a horizon of ``steps`` MPC steps."""
    mpc = controller.mpc
    config = replace(mpc.config, horizon_steps=steps)
    return _evaluation_mpc(mpc.mass_kg, tuple(np.asarray(mpc.inertia_body, float).ravel()), config)


def _failed(phase: float, eval_ms: float) -> CandidateResult:
    return CandidateResult(float(phase), math.nan, math.nan, eval_ms, SolveStatus.FAILED)


def coming_reference(controller: LocomotionController, steps: int) -> tuple[np.ndarray, np.ndarray, float]:
    """The reference the controller's next MPC step will track: (steps, 13) states, its (3,)
    world velocity now, m/s, and its yaw rate, rad/s.

    The controller's reference advanced by one MPC step under its command, on a copy (the
    controller is not changed). Meant to be called at an MPC step boundary, before the tick
    that solves, which is where transitions are decided.
    """
    dt = controller.config.mpc.dt_s
    reference = copy.deepcopy(controller.reference)
    reference.update(dt, controller.command, controller.robot.base_pos_world())
    return reference.trajectory(steps, dt), reference.vel_world(), reference.yaw_rate


def plan_candidates(
    controller: LocomotionController,
    schedulers: list[GaitScheduler],
    steps: int,
    ref_vel_world: np.ndarray,
    ref_yaw_rate: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Contact plans (K, h, 4) and stance-foot positions (K, h, 4, 3) of K switched schedulers.

    The same plan as :meth:`LocomotionController.plan_horizon` for each scheduler (a foot in
    stance stays put until it lifts; later stances at its next foothold), with the robot
    read once and the footholds of all candidates planned in one call; the reference
    velocity and yaw rate are passed in (the tests check the equality).
    """
    robot, cfg = controller.robot, controller.config
    k = len(schedulers)
    plans = np.empty((k, steps, NUM_LEGS), dtype=bool)
    to_touchdown = np.empty((k, NUM_LEGS))
    stance_s = np.empty((k, NUM_LEGS))
    for i, scheduler in enumerate(schedulers):
        plans[i] = scheduler.contact_plan(steps, cfg.mpc.dt_s)
        left = scheduler.time_left_in_mode_s()
        to_touchdown[i] = np.where(scheduler.contacts(), left + scheduler.gait.swing_duration_s, left)
        stance_s[i] = scheduler.next_stance_duration_s()
    # Every candidate enters the same gait, so one set of footstep settings (the gait's) serves all.
    offsets = {scheduler.gait.tuning.footstep_lateral_offset_m for scheduler in schedulers}
    if len(offsets) > 1:
        raise ValueError("plan_candidates needs candidates that share their footstep settings")
    footstep = controller.footstep_config(schedulers[0].gait)
    footholds = plan_footholds(
        np.tile(controller.hip_pos_body, (k, 1)),
        robot.base_pos_world(),
        robot.base_rpy()[2],
        robot.base_lin_vel_world(),
        ref_vel_world,
        ref_yaw_rate,
        to_touchdown.reshape(-1),
        stance_s.reshape(-1),
        controller.ground_foot_z,
        footstep,
    ).reshape(k, 1, NUM_LEGS, 3)
    lifted_before = np.logical_or.accumulate(~plans, axis=1)
    feet = np.where(lifted_before[..., None], footholds, robot.feet_pos_world()[None, None])
    return plans, feet


def _switched(controller: LocomotionController, target: Gait, phase: float) -> GaitScheduler:
    scheduler = controller.scheduler.copy()
    scheduler.switch(target, float(phase))
    return scheduler


def _evaluate_qp(
    controller: LocomotionController, target: Gait, phases: np.ndarray, steps: int
) -> list[CandidateResult]:
    start = time.perf_counter()
    mpc = evaluation_mpc(controller, steps)
    x0 = controller.measured_state()
    x_ref, ref_vel, ref_yaw_rate = coming_reference(controller, steps)
    shared = SharedCondensation(mpc, x0, x_ref)
    schedulers = [_switched(controller, target, phase) for phase in phases]
    plans, feet = plan_candidates(controller, schedulers, steps, ref_vel, ref_yaw_rate)
    shared_ms = 1e3 * (time.perf_counter() - start)
    results = []
    for i, phase in enumerate(phases):
        t0 = time.perf_counter()
        # A solver failure comes back as status FAILED (SharedCondensation.solve); anything else raises.
        solution = shared.solve(feet[i], plans[i])
        cost = solution.cost if solution.ok else math.nan
        ms = 1e3 * (time.perf_counter() - t0)
        results.append(CandidateResult(float(phase), cost, cost / steps, ms, solution.status))
    share = shared_ms / max(len(results), 1)
    for result in results:
        result.eval_ms += share
    return results


def _evaluate_rollout(
    controller: LocomotionController, target: Gait, phases: np.ndarray, steps: int
) -> list[CandidateResult]:
    cfg = controller.config.mpc
    dt = cfg.dt_s
    length = horizon_steps(target, dt, EvalHorizon.FULL)  # the rollout spans one target period
    mpc = evaluation_mpc(controller, steps)
    q_diag = np.append(np.asarray(cfg.state_weights, dtype=float), 0.0)  # the gravity entry: 0
    x_start = controller.measured_state()
    x_ref_all, vel_world, yaw_rate = coming_reference(controller, length + steps)
    schedulers = [_switched(controller, target, phase) for phase in phases]
    plans, feet_all = plan_candidates(controller, schedulers, length + steps, vel_world, yaw_rate)
    results = []
    for i, phase in enumerate(phases):
        t0 = time.perf_counter()
        plan = plans[i]
        feet = rollout_feet(plan, feet_all[i], target.period_s, vel_world)
        x = x_start
        total = 0.0
        status = SolveStatus.OPTIMAL
        for k in range(length):
            window = slice(k, k + steps)
            solution = mpc.solve(x, x_ref_all[window], feet[window], plan[window])
            if not solution.ok:  # the solver failed (ConvexMPC.solve_qp); anything else raises
                status = SolveStatus.FAILED
                break
            if solution.status is SolveStatus.NO_CONTACT and status is SolveStatus.OPTIMAL:
                status = SolveStatus.NO_CONTACT
            x = solution.predicted_states[0]  # the MPC's own linear model is the plant
            tracking, force = stage_cost_terms(x, x_ref_all[k], solution.forces[0], q_diag, cfg.force_weight)
            total += tracking + force
        ms = 1e3 * (time.perf_counter() - t0)
        if status is SolveStatus.FAILED:
            results.append(_failed(phase, ms))
        else:
            results.append(CandidateResult(float(phase), total, total / length, ms, status))
    return results


def evaluate_candidates(
    controller: LocomotionController, target: Gait, phases: np.ndarray, config: TransitionConfig
) -> list[CandidateResult]:
    """Score each entry phase of ``target`` from the controller's measured state now.

    Every candidate uses the same reference (the controller's, as of its last MPC step)
    and its own contact plan: ``scheduler.copy()`` then ``switch(target, phase)``, over
    the evaluation horizon. The controller is not changed. A candidate whose QP the solver
    fails on gets status FAILED and cost nan (counted, see :func:`count_failures`); any
    other exception (a bug, a bad argument) propagates.

    Returns:
        One result per phase, in the order of ``phases``.
    """
    steps = horizon_steps(target, controller.config.mpc.dt_s, config.horizon)
    phases = np.atleast_1d(np.asarray(phases, dtype=float))
    if config.method is EvalMethod.ROLLOUT:
        return _evaluate_rollout(controller, target, phases, steps)
    return _evaluate_qp(controller, target, phases, steps)
