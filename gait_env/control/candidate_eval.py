"""Scoring switch candidates from a running controller (the paper's section III, eq. 16).

The mathematics (the candidate phases, the evaluation horizon, the shared condensation of
every candidate's QP, the choice) is :mod:`gait_env.core.planning.candidates`; this module reads the
controller's state, plans every candidate's contacts and footholds, and scores them
(``qp``: one QP solve each; ``rollout``: a closed-loop rollout on the lumped model).
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import replace
from functools import lru_cache

import numpy as np

from gait_env._moved import renamed
from gait_env.control.controller import LocomotionController
from gait_env.core.gait.gaits import Gait
from gait_env.core.gait.scheduler import GaitScheduler
from gait_env.core.gait.switch_batch import switched_plans
from gait_env.core.kernels.plan_kernels import footholds as compiled_footholds
from gait_env.core.legs import NUM_LEGS
from gait_env.core.mpc.convex_mpc import ConvexMPC, MPCConfig, SolveStatus, stage_cost_terms
from gait_env.core.planning.candidates import (
    CandidateResult,
    CandidateScores,
    EvalHorizon,
    EvalMethod,
    SharedCondensation,
    SwitchConfig,
    horizon_steps,
    rollout_feet,
)


@lru_cache(maxsize=16)
def _evaluation_mpc(mass_kg: float, inertia: tuple[float, ...], config: MPCConfig) -> ConvexMPC:
    """An MPC like the controller's with room for ``config.horizon_steps`` steps (cached)."""
    return ConvexMPC(mass_kg, np.array(inertia).reshape(3, 3), config)


# Per controller MPC: {steps: (its config, its mass, the evaluation MPC)}. An lru_cache would
# hash a new config and the inertia's tuple at every call; this identity check of the same
# objects is far cheaper and gives the same MPC (the body is fixed: nothing changes an MPC's
# inertia in place).
_EVALUATION: weakref.WeakKeyDictionary[ConvexMPC, dict[int, tuple]] = weakref.WeakKeyDictionary()


def evaluation_mpc(controller: LocomotionController, steps: int) -> ConvexMPC:
    """The controller's MPC settings with a horizon of ``steps`` MPC steps."""
    mpc = controller.mpc
    per_steps = _EVALUATION.setdefault(mpc, {})
    entry = per_steps.get(steps)
    if entry is None or entry[0] is not mpc.config or entry[1] != mpc.mass_kg:
        config = replace(mpc.config, horizon_steps=steps)
        inertia = tuple(np.asarray(mpc.inertia_body, float).ravel())
        entry = per_steps[steps] = (mpc.config, mpc.mass_kg, _evaluation_mpc(mpc.mass_kg, inertia, config))
    return entry[2]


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
    reference = controller.reference.copy()
    robot = controller.robot
    roll, pitch, _ = robot.base_rpy_floats()
    attitude = (roll, pitch)
    reference.update(dt, controller.command, robot.base_pos_world(), robot.base_lin_vel_world(), attitude)
    return reference.trajectory(steps, dt), reference.vel_world(), reference.yaw_rate


def _plan_feet(
    controller: LocomotionController,
    footstep_gait: Gait,
    plans: np.ndarray,
    contacts: np.ndarray,
    time_left_s: np.ndarray,
    swing_s: np.ndarray,
    stance_s: np.ndarray,
    ref_vel_world: np.ndarray,
    ref_yaw_rate: float,
) -> np.ndarray:
    """(K, h, 4, 3) stance-foot positions, world, m, of K plans (K, h, 4): the footholds of all
    candidates in one call (:meth:`LocomotionController.plan_horizon`'s rule per plan).

    Per plan and leg (K, 4): contacts now, time left in mode, s, the swing time of the gait in
    force and the next stance's time, s; the footstep settings are ``footstep_gait``'s.
    """
    robot = controller.robot
    k = len(plans)
    to_touchdown = np.where(contacts, time_left_s + swing_s, time_left_s)
    # Copies by assignment (the same values as np.broadcast_to and np.tile, without their overhead).
    stance_all = np.empty((k, NUM_LEGS))
    stance_all[:] = stance_s
    hips = np.empty((k, NUM_LEGS, 3))
    hips[:] = controller.hip_pos_body
    # The controller's own compiled planner, for all K x 4 legs at once.
    footholds = np.empty((k * NUM_LEGS, 3))
    compiled_footholds(
        hips.reshape(-1, 3),
        robot.base_pos_world(),
        robot.base_rpy()[2],
        robot.base_lin_vel_world(),
        np.asarray(ref_vel_world, dtype=float),
        ref_yaw_rate,
        to_touchdown.reshape(-1),
        stance_all.reshape(-1),
        controller.ground_foot_z,
        controller.footstep_settings(footstep_gait),
        footholds,
    )
    footholds = footholds.reshape(k, 1, NUM_LEGS, 3)
    lifted_before = np.logical_or.accumulate(~plans, axis=1)
    return np.where(lifted_before[..., None], footholds, robot.feet_pos_world()[None, None])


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
    velocity and yaw rate are passed in (the tests check the equality). The path of
    :func:`reference_scores`; :func:`plan_switches` gives the same for switches without
    copying a scheduler.
    """
    # Every candidate enters the same gait, so one set of footstep settings (the gait's) serves all.
    footstep_configs = {controller.footstep_config(scheduler.gait) for scheduler in schedulers}
    if len(footstep_configs) > 1:
        raise ValueError("plan_candidates needs candidates that share their footstep settings")
    plans = np.array([scheduler.contact_plan(steps, controller.config.mpc.dt_s) for scheduler in schedulers])
    contacts = np.array([scheduler.contacts() for scheduler in schedulers])
    left = np.array([scheduler.time_left_in_mode_s() for scheduler in schedulers])
    swing_s = np.array([scheduler.gait.swing_duration_s for scheduler in schedulers])
    stance_s = np.array([scheduler.next_stance_duration_s() for scheduler in schedulers])
    feet = _plan_feet(
        controller, schedulers[0].gait, plans, contacts, left, swing_s, stance_s, ref_vel_world, ref_yaw_rate
    )
    return plans, feet


def plan_switches(
    controller: LocomotionController,
    target: Gait,
    phases: np.ndarray,
    steps: int,
    ref_vel_world: np.ndarray,
    ref_yaw_rate: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Contact plans (K, h, 4) and stance-foot positions (K, h, 4, 3) of the switches to
    ``target`` at the K ``phases``: :func:`plan_candidates` of ``scheduler.copy()`` then
    ``switch(target, phase)``, computed for all phases at once without copying the scheduler
    (:func:`switch_batch.switched_plans`; the plans are the same bit for bit)."""
    switched = switched_plans(controller.scheduler, target, phases, steps, controller.config.mpc.dt_s)
    # After an immediate switch the target is in force and gives the next stances.
    feet = _plan_feet(
        controller,
        target,
        switched.plans,
        switched.contacts,
        switched.time_left_s,
        target.swing_duration_s,
        target.stance_duration_s,
        ref_vel_world,
        ref_yaw_rate,
    )
    return switched.plans, feet


def _switched(controller: LocomotionController, target: Gait, phase: float) -> GaitScheduler:
    scheduler = controller.scheduler.copy()
    scheduler.switch(target, float(phase))
    return scheduler


def _qp_inputs(controller: LocomotionController, steps: int) -> tuple[SharedCondensation, np.ndarray, float]:
    """The shared condensation from the measured state, the reference velocity and yaw rate.

    Its QPs are the config's: the default state weights (``mpc.state_weights``) and the force cap
    ``fz_max_n`` alone, not the target gait's own weights and first-step caps
    (``controller.gait_settings(target)``), so eq. 16 may score a QP other than the one the MPC
    will solve in the target. Left so on purpose: scoring the target's QP changes the costs,
    hence argmin's picks and the env's observation, which GaitTransition-v1 freezes (its golden
    episodes); it belongs to a new env version.
    """
    mpc = evaluation_mpc(controller, steps)
    x_ref, ref_vel, ref_yaw_rate = coming_reference(controller, steps)
    return SharedCondensation(mpc, controller.measured_state(), x_ref), ref_vel, ref_yaw_rate


def candidate_scores(
    controller: LocomotionController, target: Gait, phases: np.ndarray, steps: int
) -> CandidateScores:
    """Costs and forces of the switches to ``target`` at ``phases`` over ``steps`` MPC steps
    (the ``qp`` method): the plans of all candidates at once (:func:`plan_switches`), their
    QPs built in one batch and solved one by one (:meth:`SharedCondensation.score`)."""
    shared, ref_vel, ref_yaw_rate = _qp_inputs(controller, steps)
    plans, feet = plan_switches(controller, target, phases, steps, ref_vel, ref_yaw_rate)
    return shared.score(feet, plans)


def reference_scores(
    controller: LocomotionController, target: Gait, phases: np.ndarray, steps: int
) -> CandidateScores:
    """:func:`candidate_scores` the plain way, kept as its reference (tests, bench): a copied
    scheduler switched per candidate, :func:`plan_candidates`, and one
    :meth:`SharedCondensation.solve` per candidate."""
    shared, ref_vel, ref_yaw_rate = _qp_inputs(controller, steps)
    schedulers = [_switched(controller, target, phase) for phase in phases]
    plans, feet = plan_candidates(controller, schedulers, steps, ref_vel, ref_yaw_rate)
    k = len(phases)
    costs, forces, statuses, solve_ms = np.full(k, np.nan), np.zeros((k, steps, NUM_LEGS, 3)), [], np.zeros(k)
    for i in range(k):
        start = time.perf_counter()
        # A solver failure comes back as status FAILED (SharedCondensation.solve); anything else raises.
        solution = shared.solve(feet[i], plans[i])
        if solution.ok:
            costs[i], forces[i] = solution.cost, solution.forces
        statuses.append(solution.status)
        solve_ms[i] = 1e3 * (time.perf_counter() - start)
    return CandidateScores(costs, forces, statuses, solve_ms)


def _evaluate_qp(
    controller: LocomotionController, target: Gait, phases: np.ndarray, steps: int, scores_of=candidate_scores
) -> list[CandidateResult]:
    start = time.perf_counter()
    scores = scores_of(controller, target, phases, steps)
    total_ms = 1e3 * (time.perf_counter() - start)
    # Each candidate: its own solve and an equal share of the rest (so the sum is the whole).
    share = (total_ms - float(scores.solve_ms.sum())) / max(len(phases), 1)
    rows = zip(phases, scores.costs, scores.solve_ms, scores.statuses, strict=True)
    return [
        CandidateResult(float(phase), float(cost), float(cost) / steps, float(ms) + share, status)
        for phase, cost, ms, status in rows
    ]


def _evaluate_rollout(
    controller: LocomotionController, target: Gait, phases: np.ndarray, steps: int
) -> list[CandidateResult]:
    cfg = controller.config.mpc
    dt = cfg.dt_s
    length = horizon_steps(target, dt, EvalHorizon.FULL)  # the rollout spans one target period
    # The config's state weights and force cap, not the target's own (its gait_settings): as for
    # the qp method (_qp_inputs), scoring the target's QP would change the costs, argmin's picks
    # and the env's observation, which GaitTransition-v1 freezes; that is a new env version's.
    mpc = evaluation_mpc(controller, steps)
    q_diag = np.append(np.asarray(cfg.state_weights, dtype=float), 0.0)  # the gravity entry: 0
    x_start = controller.measured_state()
    x_ref_all, vel_world, yaw_rate = coming_reference(controller, length + steps)
    plans, feet_all = plan_switches(controller, target, phases, length + steps, vel_world, yaw_rate)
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
    controller: LocomotionController, target: Gait, phases: np.ndarray, config: SwitchConfig
) -> list[CandidateResult]:
    """Score each entry phase of ``target`` from the controller's measured state now.

    Every candidate uses the same reference (the controller's, as of its last MPC step)
    and its own contact plan: that of ``scheduler.copy()`` then ``switch(target, phase)``,
    over the evaluation horizon (computed for all phases at once, :func:`plan_switches`).
    The controller is not changed. A candidate whose QP the solver fails on gets status
    FAILED and cost nan (counted, see :func:`count_failures`); any other exception (a bug, a
    bad argument) propagates.

    Returns:
        One result per phase, in the order of ``phases``.
    """
    steps = horizon_steps(target, controller.config.mpc.dt_s, config.horizon)
    phases = np.atleast_1d(np.asarray(phases, dtype=float))
    if config.method is EvalMethod.ROLLOUT:
        return _evaluate_rollout(controller, target, phases, steps)
    return _evaluate_qp(controller, target, phases, steps)


def evaluate_candidates_twin(
    controller: LocomotionController, target: Gait, phases: np.ndarray, config: SwitchConfig
) -> list[CandidateResult]:
    """:func:`evaluate_candidates` (method ``qp``) through :func:`reference_scores`: the plain
    path, per candidate, that the fast one must equal (the bench times both)."""
    if config.method is not EvalMethod.QP:
        raise ValueError("the reference path is the qp method's")
    steps = horizon_steps(target, controller.config.mpc.dt_s, config.horizon)
    phases = np.atleast_1d(np.asarray(phases, dtype=float))
    return _evaluate_qp(controller, target, phases, steps, scores_of=reference_scores)


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
