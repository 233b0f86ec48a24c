"""Phase-based gait scheduler (the paper's II-A), with switches between gaits.

The scheduler runs a gait clock and answers, for every leg, whether it is in
stance now, how long it has been in its current mode (stance or swing), how long
that mode has left, and the contact plan over an MPC horizon.

A switch to a target gait enters it at a chosen phase. It never makes a foot
teleport or skip a swing half done:

- a leg in swing at the switch finishes its own swing first (it is held in swing
  until its planned touchdown), then follows the target gait (which may keep it in
  the air until the target's own touchdown);
- a leg in stance that the target gait puts in swing lifts off, unless the swing
  left is shorter than ``min_swing_fraction`` of the target's swing time: then it
  stays down for that swing and follows the target gait from its next stance, but
  only if its whole stance, the one it is in and the target's after it, stays within
  ``max_stance_s``: a foot on the ground falls behind its hip at the body's speed, and
  the leg reaches only so far (the controller sets it from the speed). Else it lifts
  off for the short swing.

A switch may be immediate or scheduled at a later time; the contact plan follows
the current gait until the switch and the target gait after it.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np

from gait_env.core.gait.gaits import Gait
from gait_env.core.legs import NUM_LEGS

_NEVER = -np.inf
# advance() skips the stance evaluation until this long before the next possible mode change,
# s: far wider than the rounding of the phase arithmetic (1e-12 s after hours of clock), far
# narrower than a tick.
_QUIET_MARGIN_S = 1e-6


@functools.cache
def _clock_kernels() -> ModuleType:
    """:mod:`gait_env.core.kernels.gait_clock`, imported at the first compiled query (as
    :func:`_plan_kernels`)."""
    from gait_env.core.kernels import gait_clock

    return gait_clock


@functools.cache
def _plan_kernels() -> ModuleType:
    """:mod:`gait_env.core.kernels.plan_kernels`, imported at the first compiled query (the
    scheduler stays importable without numba's start-up) and kept: a ``from ... import`` inside
    each query would cost more than the query."""
    from gait_env.core.kernels import plan_kernels

    return plan_kernels


@dataclass
class _Clock:
    """One gait running from ``start_s`` with phase ``phase_at_start``, plus per-leg holds."""

    gait: Gait
    start_s: float
    phase_at_start: float
    swing_hold_until_s: np.ndarray = field(default_factory=lambda: np.full(NUM_LEGS, _NEVER))
    stance_hold_until_s: np.ndarray = field(default_factory=lambda: np.full(NUM_LEGS, _NEVER))

    def __post_init__(self) -> None:
        self._offsets = self.gait.offsets_array
        self._duty = self.gait.duty_array

    def kernel_args(self) -> tuple[float, float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The clock as :mod:`gait_env.core.kernels.plan_kernels`' clock kernels take it: its phase at
        ``start_s``, ``start_s`` (s), the gait's period (s), offsets and duty (4,), and the swing
        and stance holds (4,), s."""
        return (
            self.phase_at_start,
            self.start_s,
            self.gait.period_s,
            self._offsets,
            self._duty,
            self.swing_hold_until_s,
            self.stance_hold_until_s,
        )

    def quiet_until_s(self, time_s: float) -> float:
        """A time before which :meth:`contacts_now` keeps its value at ``time_s``, s.

        The earliest of every leg's next crossing of its duty factor or of the cycle's end
        and of every hold still to end, less :data:`_QUIET_MARGIN_S`: the per-tick path may
        skip its evaluation until then. Conservative: a crossing that rounding puts at
        ``time_s`` itself makes the answer ``time_s``, so nothing is skipped.
        """
        return _clock_kernels().clock_quiet_until_s(*self.kernel_args(), float(time_s)) - _QUIET_MARGIN_S

    def contacts_now(self, time_s: float) -> np.ndarray:
        """(4,) bool planned stance at one time (compiled): the per-tick path of :meth:`contacts`."""
        stance = np.empty(NUM_LEGS, dtype=bool)
        _clock_kernels().clock_contacts(*self.kernel_args(), float(time_s), stance)
        return stance

    def phase(self, time_s: float | np.ndarray) -> np.ndarray:
        """The phase at time(s) ``time_s``: :func:`gait_env.core.kernels.gait_clock.clock_phase`'s
        arithmetic in numpy, for arrays of times."""
        return np.mod(self.phase_at_start + (np.asarray(time_s) - self.start_s) / self.gait.period_s, 1.0)

    def contacts(self, time_s: float | np.ndarray) -> np.ndarray:
        """(..., 4) bool planned stance at absolute time(s) ``time_s``:
        :func:`gait_env.core.kernels.gait_clock.clock_contacts`' arithmetic in numpy, for arrays of
        times."""
        time_s = np.asarray(time_s, dtype=float)
        # Gait.contacts, with the offsets and duties as arrays once.
        stance = np.mod(self.phase(time_s)[..., None] - self._offsets, 1.0) < self._duty
        t = time_s[..., None]
        stance = np.where(t < self.swing_hold_until_s, False, stance)
        return np.where(t < self.stance_hold_until_s, True, stance)

    def next_change_s(self, leg: int, time_s: float) -> float:
        """Absolute time at which ``leg`` next changes mode after ``time_s``, holds included
        (:func:`gait_env.core.kernels.gait_clock.clock_leg_next_change_s`)."""
        return float(
            _clock_kernels().clock_leg_next_change_s(
                self.phase_at_start,
                self.start_s,
                self.gait.period_s,
                float(self._offsets[leg]),
                float(self._duty[leg]),
                float(self.swing_hold_until_s[leg]),
                float(self.stance_hold_until_s[leg]),
                float(time_s),
            )
        )


class GaitScheduler:
    """Gait clock with switches. Time is the scheduler's own, in s, from 0 at reset.

    Args:
        gait: the gait to start in.
        phase: its starting phase in [0, 1).
        min_swing_fraction: at a switch, a swing shorter than this fraction of the
            target gait's swing time is skipped (the leg stays in stance) if the stance
            stays within ``max_stance_s``.

    Attributes:
        max_stance_s: the longest stance a skipped swing may make, s (inf: no limit). The
            controller sets it at every MPC step from the ground speed; copies (the
            candidates') carry it.
    """

    def __init__(self, gait: Gait, phase: float = 0.0, min_swing_fraction: float = 0.5) -> None:
        self.min_swing_fraction = min_swing_fraction
        self.reset(gait, phase)

    def reset(self, gait: Gait, phase: float = 0.0) -> None:
        """Start over at time 0 in ``gait`` at ``phase``, with no stance limit until the controller
        sets one."""
        self.time_s = 0.0
        # Not the last episode's: a switch scored before the first MPC step (GaitChoice decides at
        # t = 0) would otherwise depend on what the env ran before.
        self.max_stance_s = np.inf
        self._clocks = [_Clock(gait, 0.0, phase % 1.0)]
        self._stance = self._clocks[0].contacts(0.0).copy()
        self._mode_start_s = np.zeros(NUM_LEGS)
        # advance()'s shortcut: the clock list it was computed for, and the time up to which
        # no leg can change mode and no switch start (see _Clock.quiet_until_s).
        self._quiet_clocks: list[_Clock] | None = None
        self._quiet_until_s = _NEVER
        # time_left_in_mode_s()'s last answer: (time, the clock list, (4,) time left).
        self._time_left: tuple[float, list[_Clock], np.ndarray] | None = None

    # --- queries -----------------------------------------------------------------
    @property
    def gait(self) -> Gait:
        """The gait in force now."""
        return self._clock_at(self.time_s).gait

    @property
    def phase(self) -> float:
        """Phase of the gait in force now, in [0, 1)."""
        return float(self._clock_at(self.time_s).phase(self.time_s))

    @property
    def clock_now(self) -> _Clock:
        """The clock in force now (read-only use: :mod:`gait_env.core.gait.switch_batch`)."""
        return self._clock_at(self.time_s)

    @property
    def pending_switch_s(self) -> float | None:
        """Absolute time of a scheduled switch not yet reached, if any."""
        last = self._clocks[-1]
        return last.start_s if last.start_s > self.time_s else None

    def contacts(self) -> np.ndarray:
        """(4,) bool: planned stance of each leg now."""
        return self._stance.copy()

    def contacts_view(self) -> np.ndarray:
        """(4,) bool: :meth:`contacts` without the copy, for the per-tick path. Read only: the
        scheduler replaces the array when a mode changes and never writes into it, so the same
        object back means the same stance."""
        return self._stance

    def contacts_at(self, times_s: np.ndarray) -> np.ndarray:
        """(n, 4) bool: planned stance at absolute times ``times_s`` (n,), switches included."""
        times_s = np.asarray(times_s, dtype=float)
        if len(self._clocks) == 1 and times_s.ndim == 1:
            return self._clocks[0].contacts(times_s)  # no switch pending: one clock answers all
        out = np.empty((times_s.size, NUM_LEGS), dtype=bool)
        bounds = [c.start_s for c in self._clocks[1:]] + [np.inf]
        lower = -np.inf
        for clock, upper in zip(self._clocks, bounds, strict=True):
            mask = (times_s >= lower) & (times_s < upper)
            if mask.any():
                out[mask] = clock.contacts(times_s[mask])
            lower = upper
        return out

    def contact_plan(self, horizon: int, dt_s: float) -> np.ndarray:
        """(horizon, 4) bool: stance of each leg over MPC steps k = 0..horizon-1.

        Step k covers [t + k dt, t + (k + 1) dt) and is sampled at its midpoint.
        """
        if len(self._clocks) > 1:  # a switch pending: each step from the clock in force then
            return self.contacts_at(self.time_s + (np.arange(horizon) + 0.5) * dt_s)
        # One clock: compiled, the same arithmetic as contacts_at's numpy path.
        clock = self._clocks[0]
        plan = np.empty((horizon, NUM_LEGS), dtype=bool)
        _plan_kernels().clock_contact_plan(*clock.kernel_args(), self.time_s, dt_s, plan)
        return plan

    def time_in_mode_s(self) -> np.ndarray:
        """(4,) time since each leg entered its current mode (stance or swing), s."""
        return self.time_s - self._mode_start_s

    def time_left_in_mode_s(self) -> np.ndarray:
        """(4,) time until each leg next changes mode, s (inf for a leg that never lifts)."""
        # An MPC step asks twice at one time (footholds, swing timing): the answer depends on the
        # time and the clocks only, and a switch or a reset makes a new clock list.
        cached = self._time_left
        if cached is not None and cached[0] == self.time_s and cached[1] is self._clocks:
            return cached[2].copy()
        if len(self._clocks) > 1:
            left = self.time_left_in_mode_plain_s()  # a switch pending: rare, the plain rules
        else:
            # One clock: compiled, _Clock.next_change_s's arithmetic for all legs at once.
            clock = self._clocks[0]
            left = np.empty(NUM_LEGS)
            _plan_kernels().clock_time_left(*clock.kernel_args(), self.time_s, left)
        self._time_left = (self.time_s, self._clocks, left)
        return left.copy()

    def time_left_in_mode_plain_s(self) -> np.ndarray:
        """(4,) :meth:`time_left_in_mode_s` by the plain rules (:meth:`_next_change_s` per leg),
        uncached: the form the compiled one-clock path is tested against."""
        return np.array([self._next_change_s(leg, self.time_s) for leg in range(NUM_LEGS)]) - self.time_s

    def swing_progress(self) -> np.ndarray:
        """(4,) fraction of the current swing done, in [0, 1]; 0 for legs in stance."""
        elapsed = self.time_in_mode_s()
        total = elapsed + self.time_left_in_mode_s()
        progress = np.where(np.isfinite(total) & (total > 0), elapsed / np.maximum(total, 1e-9), 0.0)
        return np.where(self._stance, 0.0, np.clip(progress, 0.0, 1.0))

    @property
    def next_clock(self) -> _Clock:
        """The clock of the next touchdowns: a pending switch's, else the one in force
        (read-only use: the controller's footholds)."""
        return self._clocks[-1]

    def next_stance_duration_s(self) -> np.ndarray:
        """(4,) stance time each leg will get at its next touchdown, s (for the footstep planner)."""
        return self._clocks[-1].gait.stance_duration_s

    # --- changes -----------------------------------------------------------------
    def advance(self, dt_s: float) -> None:
        """Move the clock on by ``dt_s`` seconds."""
        self.time_s += dt_s
        # Between mode changes (most ticks of a gait cycle) nothing can change: skip the
        # evaluation. A switch or a reset makes a new clock list, which ends the shortcut.
        if self.time_s < self._quiet_until_s and self._clocks is self._quiet_clocks:
            return
        while len(self._clocks) > 1 and self._clocks[1].start_s <= self.time_s:
            self._clocks.pop(0)
        clock = self._clocks[0]
        stance = clock.contacts_now(self.time_s)
        if stance.tobytes() != self._stance.tobytes():
            self._mode_start_s[stance != self._stance] = self.time_s
            self._stance = stance
        until = clock.quiet_until_s(self.time_s)
        if len(self._clocks) > 1:
            until = min(until, self._clocks[1].start_s - _QUIET_MARGIN_S)
        self._quiet_until_s = until
        self._quiet_clocks = self._clocks

    def switch(self, target: Gait, entry_phase: float, delay_s: float = 0.0) -> None:
        """Switch to ``target`` entering it at ``entry_phase``, now or after ``delay_s``.

        A later call replaces a switch that has not happened yet.
        """
        if delay_s < 0.0:
            raise ValueError(f"delay_s must be >= 0, got {delay_s}")
        switch_s = self.time_s + delay_s
        self._clocks = [c for c in self._clocks if c.start_s <= self.time_s]
        before = self._clocks[-1]
        after = _Clock(target, switch_s, entry_phase % 1.0)
        stance_before = before.contacts(switch_s)
        stance_after = after.contacts(switch_s)
        min_swing_s = self.min_swing_fraction * target.swing_duration_s
        for leg in range(NUM_LEGS):
            if not stance_before[leg]:
                after.swing_hold_until_s[leg] = before.next_change_s(leg, switch_s)
            elif not stance_after[leg]:
                touchdown_s = after.next_change_s(leg, switch_s)
                if touchdown_s - switch_s < min_swing_s[leg]:
                    stance_s = touchdown_s - self.stance_start_s(before, leg, switch_s)
                    if stance_s + target.stance_duration_s[leg] <= self.max_stance_s:
                        after.stance_hold_until_s[leg] = touchdown_s
        if delay_s == 0.0:
            self._clocks = [after]
            # contacts() answers for the new clock at once; a leg whose mode changes
            # here starts its new mode now.
            stance = after.contacts_now(self.time_s)
            self._mode_start_s[stance != self._stance] = self.time_s
            self._stance = stance
        else:
            self._clocks.append(after)

    def copy(self) -> GaitScheduler:
        """An independent copy (for evaluating candidate switches)."""
        return copy.deepcopy(self)

    # --- internals ---------------------------------------------------------------
    def stance_start_s(self, clock: _Clock, leg: int, time_s: float) -> float:
        """Start of the stance ``leg`` is in at ``time_s`` under ``clock`` (the clock in force now),
        s: what :meth:`switch` measures a stance from (and :mod:`gait_env.core.gait.switch_batch`).

        A stance that began before the last reset counts from the reset.
        """
        gait = clock.gait
        progress = _clock_kernels().leg_progress(float(clock.phase(time_s)), gait.offsets[leg])
        start = time_s - progress * gait.period_s  # where the gait's own stance began
        if clock.stance_hold_until_s[leg] > time_s or start < clock.start_s:
            # Down since before this clock: a stance carried over a switch (held) or the reset.
            return float(self._mode_start_s[leg]) if self._stance[leg] else clock.start_s
        return max(start, float(clock.swing_hold_until_s[leg]))  # a late touchdown starts it later

    def _clock_at(self, time_s: float) -> _Clock:
        current = self._clocks[0]
        if len(self._clocks) == 1:  # no switch pending (the leg tick asks for the gait every tick)
            return current
        for clock in self._clocks[1:]:
            if clock.start_s <= time_s:
                current = clock
        return current

    def _next_change_s(self, leg: int, time_s: float) -> float:
        """Next mode change of ``leg``, following a pending switch if it comes first."""
        clock = self._clock_at(time_s)
        change_s = clock.next_change_s(leg, time_s)
        pending = self._clocks[-1]
        if pending is not clock and pending.start_s <= change_s:
            stance_now = bool(clock.contacts(time_s)[leg])
            if bool(pending.contacts(pending.start_s)[leg]) != stance_now:
                return pending.start_s
            return pending.next_change_s(leg, pending.start_s)
        return change_s
