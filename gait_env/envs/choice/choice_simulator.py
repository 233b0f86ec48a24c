"""The GaitChoice env's simulation between two decisions, at a fixed cadence of simulated time.

:class:`ChoiceSimulator` owns the :class:`~gait_env.control.closed_loop.ClosedLoop`, the command profile
and the decision pending, and stops the simulation at a decision (every ``decision_mpc_steps``
MPC steps from the start, the first at t = 0), a fall, or the profile's end. It accounts what
the GaitTransition env accounts (:class:`~gait_env.envs.env_interval.Interval`: tracking and
force costs, positive joint work, distance, MPC failures) and the motors' Joule losses besides
(:func:`gait_env.sim.motors.joule_power_w` of the applied torques, tick by tick, as
``gait-env cot`` sums them). It gives the snapshot, restore and rollout of all of that, as
:class:`~gait_env.envs.env_simulator.IntervalSimulator` does for the GaitTransition env.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from gait_env.control.closed_loop import LoopSnapshot
from gait_env.core.gait.gaits import Gait
from gait_env.envs.choice.choice_costs import GaitOption, evaluate_option, keep_option, switch_option
from gait_env.envs.choice.gait_choice_config import GaitChoiceConfig
from gait_env.envs.env_interval import Interval
from gait_env.envs.env_simulator import LoopSimulator
from gait_env.envs.episodes import CommandProfile
from gait_env.sim.motors import joule_power_w


@dataclass
class ChoiceInterval(Interval):
    """An :class:`Interval` with the motors' Joule losses over it, J."""

    joule_j: float = 0.0


@dataclass
class ChoicePoint:
    """A decision: which gait to run from now (``options[current]`` is keeping the running one).

    Attributes:
        current: index of the running gait in the config's ``gaits``.
        options: one per gait, in the config's order.
        eval_ms: wall time of the options' scoring so far, ms.
    """

    current: int
    options: list[GaitOption]
    eval_ms: float = 0.0

    def costs(self) -> np.ndarray:
        """(G,) each option's predicted cost (inf where not scored or failed)."""
        return np.array([o.cost if o.results is not None else math.inf for o in self.options])


@dataclass
class ChoiceSnapshot:
    """Everything needed to put the simulation back where it was."""

    loop: LoopSnapshot
    mpc_steps: int
    prev_pos_xy: np.ndarray
    pending: ChoicePoint | None
    profile: CommandProfile | None = None


@dataclass
class Applied:
    """What a decision did: the gait entered (or kept), the phase and its predicted cost."""

    gait_index: int
    switched: bool
    phase: float
    predicted_cost: float
    candidate_failures: int = 0


class ChoiceSimulator(LoopSimulator):
    """The closed loop of a GaitChoice env, run one decision interval at a time.

    Args:
        config: the env's settings.
        gaits: the gaits of ``config.gaits``, in that order.

    ``on_frame``, if set, is called every 1 / ``render.fps`` simulated s while simulating
    (never inside a rollout).
    """

    def __init__(self, config: GaitChoiceConfig, gaits: tuple[Gait, ...]) -> None:
        self.gaits = gaits
        self._index = {g.name: i for i, g in enumerate(gaits)}
        self._start_gait = gaits[self._index[config.start_gait]]
        super().__init__(config, self._start_gait)
        self._decision_steps = config.decision_mpc_steps
        self.pending: ChoicePoint | None = None
        self._mpc_steps = 0

    @property
    def current_index(self) -> int:
        """Index of the running gait (by name: a mirror image is its gait)."""
        return self._index[self.loop.controller.scheduler.gait.name]

    def start(
        self, profile: CommandProfile, rng: np.random.Generator, joint_noise_rad: float
    ) -> ChoiceInterval:
        """Start an episode on ``profile``: the home pose with the legs perturbed by
        U(+-``joint_noise_rad``), at rest, in the start gait at a phase drawn from ``rng``; up to
        the first decision (at t = 0)."""
        self.profile = profile
        self.loop.reset_home(rng, joint_noise_rad, base_vel_noise_m_s=0.0)
        self.loop.restart(self._start_gait, float(rng.uniform()))
        self._mpc_steps = 0
        self._prev_pos_xy = self.loop.robot.base_pos_world()[:2]
        self.pending = None
        interval = ChoiceInterval()
        self._boundary(interval, first=True)
        if not interval.stopped:
            self._run(interval)
        return interval

    def evaluate(self, gait_index: int | None = None) -> None:
        """Score the pending decision's options (all, or the one of ``gait_index``), once each."""
        point = self.pending
        if point is None:
            return
        indices = range(len(point.options)) if gait_index is None else [gait_index]
        for i in indices:
            point.eval_ms += evaluate_option(self.loop.controller, point.options[i], self.config.transition)

    def apply(self, gait_index: int, phase_index: int | None = None) -> Applied:
        """Run gait ``gait_index`` from now: keep it if it runs, else switch to it at candidate
        phase ``phase_index`` (None: eq. 16's, the least predicted cost; all failed: phase 0)."""
        point = self.pending
        option = point.options[gait_index]
        if gait_index == point.current:
            self.pending = None
            cost = option.cost if option.results is not None else math.inf
            return Applied(gait_index, False, float(self.loop.controller.scheduler.phase), cost)
        if phase_index is None:
            self.evaluate(gait_index)
            phase_index = max(option.best, 0)
        predicted = math.inf
        if option.results is not None:
            cost = option.results[phase_index].total_cost
            predicted = float(cost) if np.isfinite(cost) else math.inf
        phase = float(option.phases[phase_index])
        self.loop.controller.switch_gait(option.target, phase)
        self.pending = None
        return Applied(gait_index, True, phase, predicted, option.failures)

    def simulate(self, max_ticks: int | None = None) -> ChoiceInterval:
        """Tick on up to the next stop (or ``max_ticks`` leg-control ticks); what that accounts."""
        interval = ChoiceInterval()
        self._run(interval, max_ticks)
        return interval

    def rollout(
        self, gait_index: int, phase_index: int | None, window_s: float | None
    ) -> tuple[ChoiceInterval, float]:
        """Apply (``gait_index``, ``phase_index``) at the pending decision in a copy and run that
        gait, opening no decision, for ``window_s`` of simulated time (None: to a fall or the
        profile's end); what it accounts and the profile's time left at its end, s. Everything
        is restored exactly afterwards (the options scored on the way are kept)."""
        point = self.pending  # scored in place by apply, from the decision's own state
        snap = self.snapshot()
        self._in_rollout = True
        try:
            self.apply(gait_index, phase_index)
            max_ticks = None if window_s is None else max(1, round(window_s / self._leg_dt))
            interval = self.simulate(max_ticks)
            return interval, self.time_left_s()
        finally:
            self._in_rollout = False
            self.restore(snap)
            self.pending = point

    def snapshot(self) -> ChoiceSnapshot:
        """A copy of the whole simulation state (MuJoCo data, controller, counters, decision)."""
        return ChoiceSnapshot(mpc_steps=self._mpc_steps, **self._snapshot_fields())

    def restore(self, snap: ChoiceSnapshot) -> None:
        """Put the simulation back at ``snap`` (which stays usable for further restores)."""
        self._restore_fields(snap)
        self._mpc_steps = snap.mpc_steps

    # ---- the interval ------------------------------------------------------------------------
    def _run(self, interval: ChoiceInterval, max_ticks: int | None = None) -> None:
        loop = self.loop
        controller = loop.controller
        actuator_force = loop.robot.data.actuator_force
        on_frame = None if self._in_rollout else self.on_frame
        ticks = 0
        failures_before = controller.stats.mpc_failures
        while True:
            for _ in range(self._mpc_every):
                interval.energy_j += loop.tick()
                interval.joule_j += joule_power_w(actuator_force) * self._leg_dt
                ticks += 1
                if on_frame is not None and loop.ticks % self._frame_every_ticks == 0:
                    on_frame()
            if controller.stats.mpc_ms:
                interval.mpc_ms.append(controller.stats.mpc_ms[-1])
            self._mpc_steps += 1
            self._boundary(interval)
            if interval.stopped or (max_ticks is not None and ticks >= max_ticks):
                interval.mpc_failures += controller.stats.mpc_failures - failures_before
                return

    def _boundary(self, interval: ChoiceInterval, first: bool = False) -> None:
        """At an MPC-step boundary: account the step just done, check for the end, update the
        command, and open a decision every ``decision_mpc_steps`` steps (not in a rollout)."""
        if self._close_step(interval, first):
            return
        controller = self.loop.controller
        if self._in_rollout or self._mpc_steps % self._decision_steps != 0:
            return
        interval.decision = True
        current = self.current_index
        options = [
            keep_option(controller)
            if i == current
            else switch_option(controller, gait, self.config.transition)
            for i, gait in enumerate(self.gaits)
        ]
        self.pending = ChoicePoint(current, options)
        if self.config.observe_costs:
            start = time.perf_counter()
            self.evaluate()
            self.pending.eval_ms = 1e3 * (time.perf_counter() - start)
