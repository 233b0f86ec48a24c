"""One gait transition run in MuJoCo: trot at one speed, switch at a chosen candidate, go on.

:func:`run_switch` starts the robot at home in ``from_gait`` at ``speed_from``. At
the first MPC step at or after ``switch_time_s`` it commands ``speed_to``, scores every
candidate entry phase of ``to_gait`` (:func:`gait_env.control.candidate_eval.evaluate_candidates`),
switches at the chosen one (``best`` = the argmin of eq. 16, ``worst`` = the argmax, or
a candidate index) and runs to ``duration_s`` or a fall.

Logs (one row per MPC step, world frame; see :mod:`gait_env.studies.gait_run`): the body
state and its reference, planned and actual contacts, the MPC's stance forces, and the
MPC time of the step (build + solve, plus the candidate evaluation at the switch step).

The realized tracking cost of a run is the MPC's own stage cost on the measured state,
summed over the MPC steps in the second after the switch:

    sum_k ||x_k - x_ref,k||_Q^2 + alpha ||f_k||^2

with Q the MPC's state weights, x_ref,k the body reference at step k, and f_k the forces
the MPC commanded at step k. It is nan if the robot fell before the second was over.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from gait_env._moved import renamed
from gait_env.config_loader import check_range, check_seed
from gait_env.control.candidate_eval import evaluate_candidates, evaluation_mpc
from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import get_gait
from gait_env.core.planning.candidates import (
    CandidateResult,
    SwitchConfig,
    argmax_candidate,
    argmin_candidate,
    candidate_phases,
    horizon_steps,
)
from gait_env.core.planning.reference import Command
from gait_env.errors import ConfigError
from gait_env.studies.gait_run import (
    MAX_DURATION_S,
    MAX_SPEED_X_M_S,
    MAX_YAW_RATE_RAD_S,
    Recorder,
    RunLog,
)

REALIZED_WINDOW_S = 1.0
PHASE_CHOICES = ("best", "worst")


def switch_tick(switch_time_s: float, config: ControllerConfig) -> int:
    """The leg-control tick of the switch: the first MPC step at or after ``switch_time_s``."""
    every = config.mpc_every_ticks
    return math.ceil(round(switch_time_s / config.leg_dt_s, 6) / every) * every


def min_duration_s(switch_time_s: float, config: ControllerConfig) -> float:
    """The shortest run whose realized-cost window (the second after the switch) is complete, s."""
    return switch_tick(switch_time_s, config) * config.leg_dt_s + REALIZED_WINDOW_S


def parse_phase_choice(choice: str | int) -> str | int:
    """``"best"``, ``"worst"`` or a candidate index (int >= 0); anything else is a ConfigError."""
    if isinstance(choice, (int, np.integer)) and not isinstance(choice, bool):
        index = int(choice)
    elif isinstance(choice, str) and choice in PHASE_CHOICES:
        return choice
    else:
        try:
            index = int(str(choice))
        except ValueError:
            raise ConfigError(f"phase: {choice!r} is not best, worst or a candidate index") from None
    if index < 0:
        raise ConfigError(f"phase: candidate index {index} must be >= 0")
    return index


@dataclass(frozen=True)
class SwitchSpec:
    """One transition run.

    Attributes:
        from_gait, to_gait: gait names from the library.
        speed_from, speed_to: forward speed commands before and from the switch, m/s.
        switch_time_s: when the switch is decided, s (moved to the next MPC step).
        phase_choice: ``"best"``, ``"worst"`` or a candidate index.
        duration_s: simulated time, s (> switch_time_s).
        seed: 0 starts at the exact home pose; another seed perturbs it (as ``gait-env run``).
        yaw_rate: yaw-rate command before and after the switch, rad/s (counter-clockwise +).
    """

    from_gait: str
    to_gait: str
    speed_from: float
    speed_to: float
    switch_time_s: float
    phase_choice: str | int = "best"
    duration_s: float = 20.0
    seed: int = 0
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        from_gait, to_gait = get_gait(self.from_gait), get_gait(self.to_gait)
        del from_gait, to_gait
        object.__setattr__(self, "phase_choice", parse_phase_choice(self.phase_choice))
        for name in ("speed_from", "speed_to"):
            check_range(name, getattr(self, name), -MAX_SPEED_X_M_S, MAX_SPEED_X_M_S)
        check_range("yaw_rate", self.yaw_rate, -MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S)
        if not self.switch_time_s >= 0.0:
            raise ConfigError(f"switch time = {self.switch_time_s!r} must be >= 0 s")
        if not self.duration_s > self.switch_time_s:
            raise ConfigError(
                f"duration = {self.duration_s!r} s must be longer than the switch time "
                f"{self.switch_time_s!r} s"
            )
        check_range("duration_s", self.duration_s, 0.0, MAX_DURATION_S)
        check_seed("seed", self.seed)

    def check_index(self, config: SwitchConfig) -> None:
        """A candidate index must exist among the candidates of ``config``."""
        if isinstance(self.phase_choice, int):
            k = len(candidate_phases(get_gait(self.to_gait), config))
            if self.phase_choice >= k:
                raise ConfigError(
                    f"phase: candidate index {self.phase_choice} is out of range; "
                    f"{self.to_gait} has {k} candidates (0 to {k - 1})"
                )


@dataclass
class SwitchRunResult:
    """Outcome of :func:`run_switch`.

    Attributes:
        spec: what was run; config: the candidate settings.
        candidates: every candidate's score at the switch.
        chosen: index of the candidate switched to; chosen_phase: its entry phase.
        switch_time_s: time of the switch, s (an MPC step boundary).
        eval_ms: wall time of the whole candidate evaluation, ms.
        eval_horizon_steps: MPC steps of the evaluation horizon.
        log: per-MPC-step logs (:class:`gait_env.studies.gait_run.RunLog`).
        step_ms: (n,) MPC time of each logged step, ms, the candidate evaluation included.
        stage_cost: (n,) realized stage cost of each logged step.
        fell, fall_reason, fall_time_s: whether, why and when it fell (None if it did not).
        realized_cost: summed stage cost over the second after the switch (nan if it fell first).
        realized_steps: MPC steps in that window.
        sim_time_s, wall_time_s: simulated and wall time, s.
        mpc_failures, mpc_solves: counts of the controller's MPC.
    """

    spec: SwitchSpec
    config: SwitchConfig
    candidates: list[CandidateResult]
    chosen: int
    chosen_phase: float
    switch_time_s: float
    eval_ms: float
    eval_horizon_steps: int
    log: RunLog
    step_ms: np.ndarray
    stage_cost: np.ndarray
    fell: bool
    fall_reason: str | None
    fall_time_s: float | None
    realized_cost: float
    realized_steps: int
    sim_time_s: float
    wall_time_s: float
    mpc_failures: int
    mpc_solves: int

    def summary(self) -> dict[str, Any]:
        """JSON-ready record (nan and inf become None)."""
        s = self.spec
        realized = self.realized_cost if math.isfinite(self.realized_cost) else None
        return {
            "from": s.from_gait,
            "to": s.to_gait,
            "speed_from": s.speed_from,
            "speed_to": s.speed_to,
            "switch_time_s": self.switch_time_s,
            "duration_s": s.duration_s,
            "seed": int(s.seed),
            "phase_choice": s.phase_choice,
            "candidate_mode": self.config.candidates.value,
            "horizon": self.config.horizon.value,
            "method": self.config.method.value,
            "eval_horizon_steps": self.eval_horizon_steps,
            "candidates": [c.to_dict() for c in self.candidates],
            "chosen": self.chosen,
            "chosen_phase": self.chosen_phase,
            "eval_ms": self.eval_ms,
            "fell": self.fell,
            "fall_reason": self.fall_reason,
            "fall_time_s": self.fall_time_s,
            "realized_cost": realized,
            "realized_mean_cost": realized / self.realized_steps
            if realized is not None and self.realized_steps
            else None,
            "realized_window_s": REALIZED_WINDOW_S,
            "realized_steps": self.realized_steps,
            "simulated_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "mpc_step_ms_median": float(np.median(self.step_ms)) if len(self.step_ms) else None,
            "mpc_step_ms_max": float(np.max(self.step_ms)) if len(self.step_ms) else None,
            "mpc_failures": self.mpc_failures,
            "mpc_solves": self.mpc_solves,
        }


def choose(results: list[CandidateResult], choice: str | int) -> int:
    """Index of the candidate to switch to: ``best``, ``worst`` or the given index."""
    if choice == "best":
        return argmin_candidate(results)
    if choice == "worst":
        return argmax_candidate(results)
    if not 0 <= int(choice) < len(results):
        raise ConfigError(f"phase: candidate index {choice} is out of range (0 to {len(results) - 1})")
    return int(choice)


def run_switch(
    spec: SwitchSpec,
    config: SwitchConfig | None = None,
    controller_config: ControllerConfig | None = None,
) -> SwitchRunResult:
    """Run one transition in MuJoCo (see the module docstring)."""
    config = config or SwitchConfig()
    spec.check_index(config)
    ccfg = controller_config or ControllerConfig()
    target = get_gait(spec.to_gait)
    loop = ClosedLoop(spec.from_gait, ccfg, spec.seed, Command(vx=spec.speed_from, yaw_rate=spec.yaw_rate))
    robot, controller = loop.robot, loop.controller
    # Allocate the evaluation MPC now, as a real-time system would, not in the switch step; and
    # score the candidates once (results dropped; nothing in the controller changes) so that
    # numba's compiled kernels are loaded before the switch (their first call costs 30 ms).
    evaluation_mpc(controller, horizon_steps(target, ccfg.mpc.dt_s, config.horizon))
    evaluate_candidates(controller, target, candidate_phases(target, config), config)
    n_ticks = round(spec.duration_s / ccfg.leg_dt_s)
    switch_at = switch_tick(spec.switch_time_s, ccfg)
    recorder = Recorder()
    step_ms: list[float] = []
    costs: list[float] = []
    results: list[CandidateResult] = []
    chosen, eval_ms, reason, fall_time = -1, math.nan, None, None
    start = time.perf_counter()
    with threadpool_limits(1):
        for tick in range(n_ticks):
            mpc_tick = loop.at_mpc_step
            extra_ms = 0.0
            if mpc_tick:
                reason = loop.fall_check()
                if reason is not None:
                    fall_time = robot.time
                    break
            if tick == switch_at:
                controller.set_command(Command(vx=spec.speed_to, yaw_rate=spec.yaw_rate))
                t0 = time.perf_counter()
                target = controller.gait_to_enter(target)  # under the command just set
                results = evaluate_candidates(controller, target, candidate_phases(target, config), config)
                chosen = choose(results, spec.phase_choice)
                controller.switch_gait(target, results[chosen].phase)
                eval_ms = extra_ms = 1e3 * (time.perf_counter() - t0)
            if mpc_tick:
                recorder.add_state(loop)
                state = controller.measured_state()
            n_solves = controller.stats.mpc_solves
            loop.tick()
            if mpc_tick:
                recorder.add_reference(loop)
                solved = controller.stats.mpc_solves > n_solves
                step_ms.append((controller.stats.mpc_ms[-1] if solved else 0.0) + extra_ms)
                tracking, force = loop.stage_cost(state, loop.reference_now())
                costs.append(tracking + force)
        if reason is None:
            reason = loop.fall_check()
            if reason is not None:
                fall_time = robot.time
    wall_s = time.perf_counter() - start
    log = recorder.finish()
    ticks_done = loop.ticks
    switch_time_s = switch_at * ccfg.leg_dt_s
    cost_arr = np.array(costs)
    n = min(len(log.time_s), len(cost_arr))
    window = (log.time_s[:n] >= switch_time_s - 1e-9) & (
        log.time_s[:n] < switch_time_s + REALIZED_WINDOW_S - 1e-9
    )
    complete = fall_time is None or fall_time >= switch_time_s + REALIZED_WINDOW_S
    complete &= ticks_done * ccfg.leg_dt_s >= switch_time_s + REALIZED_WINDOW_S - 1e-9
    realized = float(np.sum(cost_arr[:n][window])) if complete and chosen >= 0 else math.nan
    return SwitchRunResult(
        spec=spec,
        config=config,
        candidates=results,
        chosen=chosen,
        chosen_phase=results[chosen].phase if chosen >= 0 else math.nan,
        switch_time_s=switch_time_s,
        eval_ms=eval_ms,
        eval_horizon_steps=horizon_steps(target, ccfg.mpc.dt_s, config.horizon),
        log=log,
        step_ms=np.array(step_ms),
        stage_cost=cost_arr,
        fell=reason is not None,
        fall_reason=reason,
        fall_time_s=fall_time,
        realized_cost=realized,
        realized_steps=int(window.sum()),
        sim_time_s=ticks_done * ccfg.leg_dt_s,
        wall_time_s=wall_s,
        mpc_failures=controller.stats.mpc_failures,
        mpc_solves=controller.stats.mpc_solves,
    )


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
