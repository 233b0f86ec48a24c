"""The predicted MPC cost of each gait choice at a decision of the GaitChoice env (eq. 16's value).

For a gait other than the one running: the least predicted cost over its K entry phases, each
scored as the GaitTransition env scores its candidates (:func:`gait_env.control.candidate_eval.
evaluate_candidates`: the optimal value of the MPC's QP over the evaluation horizon from the
measured state, with that switch's contact plan), and that phase (eq. 16's choice).

For the gait running (the action *keep*): the same QP, from the same state against the same
reference over the same horizon, with the contact plan of the running schedule unswitched
(:func:`keep_cost`). So every entry answers one question: what does the MPC predict the next
horizon costs if the robot does this now?
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from gait_env.control.candidate_eval import (
    coming_reference,
    evaluate_candidates,
    evaluation_mpc,
    plan_candidates,
)
from gait_env.control.controller import LocomotionController
from gait_env.core.gait.gaits import Gait
from gait_env.core.planning.candidates import (
    CandidateResult,
    SharedCondensation,
    SwitchConfig,
    candidate_phases,
    count_failures,
    horizon_steps,
)


@dataclass
class GaitOption:
    """One gait at a decision: what switching to it (or keeping it) is predicted to cost.

    Attributes:
        target: the gait table entered (a gait with a mirror image: the controller's choice);
            the running table for the current gait.
        phases: (K,) its candidate entry phases (empty for the current gait: no switch).
        results: the K candidates' scores (None until evaluated; empty for the current gait).
        best: index of the least predicted cost among ``phases`` (eq. 16; -1 if none, or all failed).
        cost: that least cost (the keep cost for the current gait); inf if not finite.
        keep: the running gait's option (no switch).
    """

    target: Gait
    phases: np.ndarray
    results: list[CandidateResult] | None = None
    best: int = -1
    cost: float = math.inf
    keep: bool = False

    @property
    def failures(self) -> int:
        """Candidates whose QP the solver failed on (0 if not evaluated)."""
        return count_failures(self.results)


def keep_cost(controller: LocomotionController, config: SwitchConfig) -> float:
    """Predicted MPC cost of keeping the running gait: the QP of eq. 14 over the evaluation
    horizon of the current gait with the unswitched schedule's contact plan (nan if it fails)."""
    gait = controller.scheduler.gait
    steps = horizon_steps(gait, controller.config.mpc.dt_s, config.horizon)
    mpc = evaluation_mpc(controller, steps)
    x_ref, ref_vel, ref_yaw_rate = coming_reference(controller, steps)
    shared = SharedCondensation(mpc, controller.measured_state(), x_ref)
    plans, feet = plan_candidates(controller, [controller.scheduler.copy()], steps, ref_vel, ref_yaw_rate)
    return float(shared.score(feet, plans).costs[0])


def switch_option(controller: LocomotionController, gait: Gait, config: SwitchConfig) -> GaitOption:
    """The option of switching to ``gait`` now, not yet evaluated (its table and K phases)."""
    target = controller.gait_to_enter(gait)
    return GaitOption(target, np.asarray(candidate_phases(target, config), dtype=float))


def keep_option(controller: LocomotionController) -> GaitOption:
    """The option of keeping the running gait, not yet evaluated."""
    return GaitOption(controller.scheduler.gait, np.zeros(0), keep=True)


def evaluate_option(controller: LocomotionController, option: GaitOption, config: SwitchConfig) -> float:
    """Score ``option`` (once): its candidates and its eq. 16 choice, or the keep cost; the
    wall time, ms (0 if it was scored already)."""
    if option.results is not None:
        return 0.0
    start = time.perf_counter()
    if option.keep:
        option.results = []
        cost = keep_cost(controller, config)
        option.cost = cost if math.isfinite(cost) else math.inf
        return 1e3 * (time.perf_counter() - start)
    option.results = evaluate_candidates(controller, option.target, option.phases, config)
    costs = np.array([r.total_cost for r in option.results], dtype=float)
    finite = np.isfinite(costs)
    if finite.any():
        option.best = int(np.argmin(np.where(finite, costs, np.inf)))
        option.cost = float(costs[option.best])
    return 1e3 * (time.perf_counter() - start)
