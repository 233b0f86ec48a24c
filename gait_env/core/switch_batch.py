"""What K immediate switches to one gait would plan, computed at once and without copying.

Scoring transition candidates (:mod:`gait_env.core.candidates`) needs, for every entry phase,
what a copy of the scheduler would answer after ``switch(target, phase)``: its contact plan over
the horizon, its contacts now and each leg's time left in its mode. A copy per candidate (a
deepcopy, 0.2 ms each) and the scheduler's per-leg Python loops cost more than the candidates'
QPs, so this module evaluates the same rules (:meth:`GaitScheduler.switch`,
:meth:`_Clock.next_change_s`) for all phases as (K, 4) and (K, h, 4) arrays. The arithmetic is
the scheduler's own, operation for operation, so the answers are the same bit for bit
(``tests/test_candidate_batch.py`` compares them with real switched copies).

What is shared: the clock in force now and, for a leg swinging now, its touchdown on that
clock (a swing in progress finishes first, whatever the entry phase).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gait_env.core.gaits import Gait
from gait_env.core.legs import NUM_LEGS
from gait_env.core.scheduler import _NEVER, GaitScheduler

# The scheduler's nudge past a hold's end, s (_Clock.next_change_s): the same value here.
_AFTER_HOLD_S = 1e-9


@dataclass
class SwitchedPlans:
    """Answers of K switched schedulers, one row per entry phase.

    Attributes:
        plans: (K, h, 4) bool stance per MPC step (sampled at each step's midpoint).
        contacts: (K, 4) bool stance now, just after the switch.
        time_left_s: (K, 4) time until each leg next changes mode, s (inf: never).
    """

    plans: np.ndarray
    contacts: np.ndarray
    time_left_s: np.ndarray


@dataclass(frozen=True)
class _Target:
    """The target gait's tables as arrays, made once per call (Gait's properties make new ones)."""

    period_s: float
    offsets: np.ndarray  # (4,)
    duty: np.ndarray  # (4,)

    def phase(self, entry: np.ndarray, start_s: float, times_s: np.ndarray | float) -> np.ndarray:
        """(K, n) phase of clocks started at ``start_s`` with phases ``entry`` (K,), at ``times_s``
        (K, n) or one time: _Clock.phase, the same arithmetic."""
        return np.mod(entry[:, None] + (times_s - start_s) / self.period_s, 1.0)

    def contacts(self, phase: np.ndarray) -> np.ndarray:
        """(K, n, 4) the gait's own stance (no holds) at ``phase`` (K, n): Gait.contacts."""
        return np.mod(phase[..., None] - self.offsets, 1.0) < self.duty

    def next_change_s(self, phase: np.ndarray, times_s: np.ndarray | float) -> np.ndarray:
        """(K, 4) each leg's next stance/swing change after ``times_s`` at ``phase`` (K, 4), absolute
        s: _Clock._gait_next_change_s."""
        progress = np.mod(phase - self.offsets, 1.0)
        left = np.where(progress < self.duty, self.duty - progress, 1.0 - progress)
        return np.where(self.duty >= 1.0, np.inf, times_s + left * self.period_s)


def switched_plans(
    scheduler: GaitScheduler, target: Gait, phases: np.ndarray, horizon: int, dt_s: float
) -> SwitchedPlans:
    """What ``scheduler.copy()`` then ``switch(target, phase)`` (now, no delay) would answer
    for each of the K ``phases``: contact plans over ``horizon`` MPC steps of ``dt_s``, contacts
    now and time left in mode. ``scheduler`` is not changed (a pending switch of its own is
    replaced, as :meth:`GaitScheduler.switch` replaces it).
    """
    now = scheduler.time_s
    entry = np.asarray(phases, dtype=float).reshape(-1) % 1.0  # (K,) the new clocks' phase at start
    k = len(entry)
    gait = _Target(target.period_s, target.offsets_array, target.duty_array)
    before = scheduler.clock_now
    stance_before = before.contacts(now)
    # A leg swinging now lands at its touchdown on the clock in force, whatever the entry: (4,).
    swing_hold = np.full(NUM_LEGS, _NEVER)
    for leg in np.flatnonzero(~stance_before):
        swing_hold[leg] = before.next_change_s(int(leg), now)
    # A leg in stance that the target puts in swing lifts, unless that swing would be short
    # (the new clock's own stance and next change at the switch: no holds yet) ...
    phase_now = gait.phase(entry, now, now)  # (K, 1)
    stance_after = gait.contacts(phase_now)[:, 0]
    touchdown_s = gait.next_change_s(phase_now, now)
    min_swing_s = scheduler.min_swing_fraction * target.swing_duration_s
    short = stance_before & ~stance_after & (touchdown_s - now < min_swing_s)
    # ... and only if its whole stance, now and the target's next, stays within max_stance_s.
    if np.isfinite(scheduler.max_stance_s):
        start = np.array(
            [
                scheduler.stance_start_s(before, leg, now) if stance_before[leg] else now
                for leg in range(NUM_LEGS)
            ]
        )
        short &= (touchdown_s - start) + target.stance_duration_s <= scheduler.max_stance_s
    stance_hold = np.where(short, touchdown_s, _NEVER)  # (K, 4)

    # _Clock.next_change_s at ``now`` queries a held leg just past its hold's end.
    use_swing = now < swing_hold
    held = use_swing | (now < stance_hold)
    hold = np.where(use_swing, swing_hold, np.where(held, stance_hold, np.nan))
    at_after = np.where(held, hold + _AFTER_HOLD_S, now)  # (K, 4): each leg at its own time
    # One query of the new clocks, holds applied (_Clock.contacts): the plan's step midpoints,
    # now, and at_after.
    query = np.empty((k, horizon + 1 + NUM_LEGS))
    query[:, :horizon] = now + (np.arange(horizon) + 0.5) * dt_s
    query[:, horizon] = now
    query[:, horizon + 1 :] = at_after
    t = query[..., None]
    stance = np.where(t < swing_hold, False, gait.contacts(gait.phase(entry, now, query)))
    stance = np.where(t < stance_hold[:, None], True, stance)
    plans, contacts = stance[:, :horizon], stance[:, horizon]
    # Leg l at at_after[:, l]: the diagonal of the last four queries.
    stance_at = stance[:, horizon + 1 + np.arange(NUM_LEGS), np.arange(NUM_LEGS)]
    ends_at_hold = held & (stance_at != contacts)
    change_s = np.where(ends_at_hold, hold, gait.next_change_s(gait.phase(entry, now, at_after), at_after))
    return SwitchedPlans(plans, contacts, change_s - now)
