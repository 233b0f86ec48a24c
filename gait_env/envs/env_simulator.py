"""The env's simulation between two stops: one decision interval of the closed loop.

:class:`IntervalSimulator` owns the :class:`~gait_env.control.closed_loop.ClosedLoop`, the command
profile being followed and the decision point pending, and knows when to stop: at a decision
point (the schedule asks for a new gait, at least ``min_dwell_s`` after the last switch, on an
MPC-step boundary), a fall, or the profile's end. It also gives the snapshot and restore of all
of that, and the oracle's rollout (one candidate tried in a copy, then put back exactly).
:class:`~gait_env.envs.gait_transition.GaitTransitionEnv` turns what it accounts into the
Gymnasium API (observation, reward, info).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from gait_env.control.candidate_eval import evaluate_candidates
from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.gait.gaits import Gait
from gait_env.core.planning.candidates import candidate_phases
from gait_env.envs.env_config import EnvConfig
from gait_env.envs.env_interval import Decision, EnvSnapshot, Interval
from gait_env.envs.episodes import CommandProfile


class LoopSimulator:
    """What the GaitTransition and GaitChoice simulators share: the closed loop and its episode
    (profile, pending decision, trunk position at the last MPC-step boundary), the profile's time
    left, the snapshot and restore of those, and the accounting at an MPC-step boundary up to the
    decision rule (which each subclass adds in its ``_boundary``; the per-tick loop ``_run`` is
    each subclass's own, so that it holds no extra calls).

    Args:
        config: the env's settings (``controller`` and ``render`` are read here).
        start_gait: the gait the loop starts in.
    """

    def __init__(self, config: Any, start_gait: Gait) -> None:
        self.config = config
        self.loop = ClosedLoop(start_gait, config.controller)
        self._mpc_every = config.controller.mpc_every_ticks
        self._leg_dt = config.controller.leg_dt_s
        self._frame_every_ticks = max(1, round(1.0 / (config.render.fps * self._leg_dt)))
        self.on_frame: Callable[[], None] | None = None
        self.profile: CommandProfile | None = None
        self.pending: Any = None
        self._prev_pos_xy = np.zeros(2)  # trunk position at the last MPC-step boundary, m (2,)
        self._in_rollout = False

    def time_left_s(self) -> float:
        """Simulated time left in the command profile, s."""
        return max(self.profile.duration_s - self.loop.robot.time, 0.0)

    def _snapshot_fields(self) -> dict[str, Any]:
        """The snapshot's shared fields (``loop``, ``prev_pos_xy``, ``pending``, ``profile``)."""
        return {
            "loop": self.loop.snapshot(),
            "prev_pos_xy": self._prev_pos_xy.copy(),
            "pending": copy.deepcopy(self.pending),
            "profile": self.profile,
        }

    def _restore_fields(self, snap: Any) -> None:
        """Put the shared fields back from ``snap`` (which stays usable for further restores)."""
        self.loop.restore(snap.loop)
        self._prev_pos_xy = snap.prev_pos_xy.copy()
        self.pending = copy.deepcopy(snap.pending)
        if snap.profile is not None:
            self.profile = snap.profile

    def _close_step(self, interval: Interval, first: bool) -> bool:
        """At an MPC-step boundary: account the step just done (not at the ``first``), check for
        a fall or the profile's end (True: the simulation stops here), else update the command."""
        loop = self.loop
        robot, controller = loop.robot, loop.controller
        reason = loop.fall_check()
        if not first:
            # The state now against the reference for now of the MPC step just done.
            tracking, force = loop.stage_cost(controller.measured_state(), loop.reference_next())
            interval.cost_tracking += tracking
            interval.cost_force += force
            interval.mpc_steps += 1
            pos_xy = robot.base_pos_world()[:2]
            interval.distance_m += float(np.hypot(*(pos_xy - self._prev_pos_xy)))
            self._prev_pos_xy = pos_xy
        if reason is not None:
            interval.fell, interval.fall_reason = True, reason
            return True
        now = robot.time
        if now >= self.profile.duration_s - 1e-9:
            interval.profile_end = True
            return True
        controller.set_command(self.profile.command_at(now))
        return False


class IntervalSimulator(LoopSimulator):
    """The closed loop of an env, run one decision interval at a time.

    Args:
        config: the env's settings (controller, schedule, transition, dwell, render fps).
        gaits: the schedule's gaits, in ``config.schedule.gaits`` order; the first starts.

    ``on_frame``, if set, is called every 1 / ``render.fps`` simulated s while simulating
    (never inside a rollout): the env's frame callback and viewer hang on it.
    """

    def __init__(self, config: EnvConfig, gaits: tuple[Gait, ...]) -> None:
        super().__init__(config, gaits[0])
        self._gaits_by_name = {g.name: g for g in gaits}
        self._first_gait = gaits[0]
        self.pending: Decision | None = None
        self._last_switch_s = 0.0

    def start(self, profile: CommandProfile, rng: np.random.Generator, joint_noise_rad: float) -> Interval:
        """Start an episode on ``profile`` and simulate up to its first stop; what that accounts.

        The start is the home pose with the legs perturbed by U(+-``joint_noise_rad``) (the base
        at rest), in the first gait at a phase drawn from ``rng``, after the noise.
        """
        self.profile = profile
        self.loop.reset_home(rng, joint_noise_rad, base_vel_noise_m_s=0.0)
        self.loop.restart(self._first_gait, float(rng.uniform()))
        self._last_switch_s = -math.inf
        self._prev_pos_xy = self.loop.robot.base_pos_world()[:2]
        self.pending = None
        interval = Interval()
        self._boundary(interval, first=True)
        if not interval.stopped:
            self._run(interval)
        return interval

    def switch(self, index: int) -> None:
        """Enter the pending decision's target gait at its candidate phase ``index``."""
        decision = self.pending
        self.loop.controller.switch_gait(decision.target, float(decision.phases[index]))
        self._last_switch_s = self.loop.robot.time
        self.pending = None

    def simulate(self, max_ticks: int | None = None) -> Interval:
        """Tick on up to the next stop (or ``max_ticks`` leg-control ticks); what that accounts."""
        interval = Interval()
        self._run(interval, max_ticks)
        return interval

    def rollout(self, index: int, window_s: float | None = None) -> tuple[Interval, float]:
        """Try candidate ``index`` of the pending decision in a copy, up to the next stop or
        ``window_s`` of simulated time; what it accounts and the profile's time left at its end, s.

        Everything is restored exactly afterwards; the rollout opens no decision point and
        calls no ``on_frame``.
        """
        snap = self.snapshot()
        self._in_rollout = True
        try:
            self.switch(index)
            max_ticks = None if window_s is None else max(1, round(window_s / self._leg_dt))
            interval = self.simulate(max_ticks)
            return interval, self.time_left_s()
        finally:
            self._in_rollout = False
            self.restore(snap)

    def evaluate(self, decision: Decision) -> None:
        """Predict the costs of ``decision``'s candidates into ``decision.results`` (once)."""
        if decision.results is not None:
            return
        start = time.perf_counter()
        decision.results = evaluate_candidates(
            self.loop.controller, decision.target, decision.phases, self.config.transition
        )
        decision.eval_ms = 1e3 * (time.perf_counter() - start)

    def snapshot(self) -> EnvSnapshot:
        """A copy of the whole simulation state (see :meth:`GaitTransitionEnv.snapshot`)."""
        return EnvSnapshot(last_switch_s=self._last_switch_s, **self._snapshot_fields())

    def restore(self, snap: EnvSnapshot) -> None:
        """Put the simulation back at ``snap`` (which stays usable for further restores)."""
        self._restore_fields(snap)
        self._last_switch_s = snap.last_switch_s

    # ---- the interval ------------------------------------------------------------------------
    def _run(self, interval: Interval, max_ticks: int | None = None) -> None:
        """Tick on, one MPC step at a time, until a stop or ``max_ticks``; the sums accumulate
        in ``interval``."""
        loop = self.loop
        controller = loop.controller
        on_frame = None if self._in_rollout else self.on_frame
        ticks = 0
        failures_before = controller.stats.mpc_failures
        while True:
            for _ in range(self._mpc_every):
                interval.energy_j += loop.tick()
                ticks += 1
                if on_frame is not None and loop.ticks % self._frame_every_ticks == 0:
                    on_frame()
            if controller.stats.mpc_ms:
                interval.mpc_ms.append(controller.stats.mpc_ms[-1])
            self._boundary(interval)
            if interval.stopped or (max_ticks is not None and ticks >= max_ticks):
                interval.mpc_failures += controller.stats.mpc_failures - failures_before
                return

    def _boundary(self, interval: Interval, first: bool = False) -> None:
        """At an MPC-step boundary: account the step just done, check for the end, update the
        command, and open a decision point if the schedule asks for a new gait."""
        if self._close_step(interval, first):
            return
        controller = self.loop.controller
        current = controller.scheduler.gait
        if self.loop.robot.time - self._last_switch_s < self.config.min_dwell_s:
            return
        speed = float(controller.reference.vel_body[0])
        desired = self.config.schedule.desired_gait(speed, current.name)
        if desired != current.name:
            interval.decision = True
            if not self._in_rollout:
                # The gallop enters in its mirror image turning left fast (the controller chooses).
                target = controller.gait_to_enter(self._gaits_by_name[desired])
                phases = np.asarray(candidate_phases(target, self.config.transition), dtype=float)
                self.pending = Decision(current, target, phases)
                if self.config.observe_costs:
                    self.evaluate(self.pending)
