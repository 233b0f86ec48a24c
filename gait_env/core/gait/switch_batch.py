"""What K immediate switches to one gait would plan, computed at once and without copying.

Scoring switch candidates (:mod:`gait_env.core.planning.candidates`) needs, for every entry
phase, what a copy of the scheduler would answer after ``switch(target, phase)``: its contact plan
over the horizon, its contacts now and each leg's time left in its mode. A deepcopy per candidate
and the scheduler's per-leg Python loops would cost more than the candidates' QPs, so this module
evaluates the same rules (:meth:`GaitScheduler.switch`, :meth:`_Clock.next_change_s`) for all
phases in one compiled loop, on the clock of :mod:`gait_env.core.kernels.gait_clock` as the
scheduler reads it, so the answers are the same bit for bit (``tests/test_candidate_batch.py``
compares them with real switched copies).

What is shared: the clock in force now and, for a leg swinging now, its touchdown on that
clock (a swing in progress finishes first, whatever the entry phase).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from gait_env.core.gait.gaits import Gait
from gait_env.core.gait.scheduler import _NEVER, GaitScheduler
from gait_env.core.kernels import kernel_cache
from gait_env.core.kernels.gait_clock import (
    after_hold_s,
    clock_phase,
    held_stance,
    leg_in_stance,
    next_change_s,
)
from gait_env.core.legs import NUM_LEGS

# Before the first @njit(cache=True): a cache folder where numba would find none.
kernel_cache.configure()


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
    before = scheduler.clock_now
    stance_before = before.contacts(now).reshape(NUM_LEGS)  # (4,) (the clock answers (1, 4))
    # A leg swinging now lands at its touchdown on the clock in force, whatever the entry: (4,).
    swing_hold = np.full(NUM_LEGS, _NEVER)
    for leg in np.flatnonzero(~stance_before):
        swing_hold[leg] = before.next_change_s(int(leg), now)
    # Each stance leg's stance start: a short swing is skipped only if the whole stance, now and
    # the target's next, stays within max_stance_s (GaitScheduler.switch).
    limited = bool(np.isfinite(scheduler.max_stance_s))
    start = np.full(NUM_LEGS, now)
    if limited:
        for leg in range(NUM_LEGS):
            if stance_before[leg]:
                start[leg] = scheduler.stance_start_s(before, leg, now)
    # Per leg (4,): the shortest swing worth lifting for, and the target's stance time, s.
    min_swing_s = scheduler.min_swing_fraction * target.swing_duration_s
    plans, contacts, time_left = _switched_kernel(
        entry, now, horizon, dt_s, target.period_s, target.offsets_array, target.duty_array, swing_hold,
        stance_before,
        min_swing_s, limited, start, target.stance_duration_s, scheduler.max_stance_s, _NEVER,
    )  # fmt: skip
    return SwitchedPlans(plans, contacts, time_left)


@njit(cache=True)
def _switched_kernel(
    entry, now, horizon, dt_s, period_s, offsets, duty, swing_hold, stance_before, min_swing_s, limited,
    start, stance_duration_s, max_stance_s, never,
):  # fmt: skip
    """The switch's holds and the new clocks' answers for K entry phases (K,): the scheduler's
    arithmetic (_Clock.phase, Gait.contacts, _Clock.next_change_s), operation for operation, per
    element. Returns the plans (K, h, 4), contacts now (K, 4) and time left in mode (K, 4), s."""
    k = entry.shape[0]
    plans = np.empty((k, horizon, NUM_LEGS), dtype=np.bool_)
    contacts = np.empty((k, NUM_LEGS), dtype=np.bool_)
    time_left = np.empty((k, NUM_LEGS))
    stance_hold = np.empty(NUM_LEGS)
    hold = np.empty(NUM_LEGS)
    held = np.empty(NUM_LEGS, dtype=np.bool_)
    at_after = np.empty(NUM_LEGS)
    for i in range(k):
        # A leg in stance that the target puts in swing lifts, unless that swing would be short.
        phase_now = clock_phase(entry[i], now, period_s, now)
        for leg in range(NUM_LEGS):
            stance_after = leg_in_stance(phase_now, offsets[leg], duty[leg])
            touchdown_s = next_change_s(phase_now, offsets[leg], duty[leg], now, period_s)
            short = stance_before[leg] and not stance_after and (touchdown_s - now < min_swing_s[leg])
            if limited:
                short = short and (touchdown_s - start[leg]) + stance_duration_s[leg] <= max_stance_s
            stance_hold[leg] = touchdown_s if short else never
            # _Clock.next_change_s at ``now`` queries a held leg just past its hold's end.
            use_swing = now < swing_hold[leg]
            held[leg] = use_swing or (now < stance_hold[leg])
            hold[leg] = swing_hold[leg] if use_swing else (stance_hold[leg] if held[leg] else np.nan)
            at_after[leg] = after_hold_s(hold[leg]) if held[leg] else now
        # The new clocks with the holds applied (_Clock.contacts): the steps' midpoints, now,
        # and each leg at its at_after.
        for q in range(horizon + 1):
            t = now + (q + 0.5) * dt_s if q < horizon else now
            phase = clock_phase(entry[i], now, period_s, t)
            for leg in range(NUM_LEGS):
                stance = held_stance(
                    leg_in_stance(phase, offsets[leg], duty[leg]), t, swing_hold[leg], stance_hold[leg]
                )
                if q < horizon:
                    plans[i, q, leg] = stance
                else:
                    contacts[i, leg] = stance
        for leg in range(NUM_LEGS):
            t = at_after[leg]
            phase = clock_phase(entry[i], now, period_s, t)
            stance_at = held_stance(
                leg_in_stance(phase, offsets[leg], duty[leg]), t, swing_hold[leg], stance_hold[leg]
            )
            if held[leg] and stance_at != contacts[i, leg]:
                change_s = hold[leg]
            else:
                change_s = next_change_s(phase, offsets[leg], duty[leg], t, period_s)
            time_left[i, leg] = change_s - now
    return plans, contacts, time_left
