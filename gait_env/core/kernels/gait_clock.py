"""The gait clock, compiled: a clock's phase, a leg's planned stance, its next contact change
and the nudge past a hold's end, each written once.

The scheduler (:mod:`gait_env.core.gait.scheduler`), the plan kernels
(:mod:`gait_env.core.kernels.plan_kernels`) and the switch batch
(:mod:`gait_env.core.gait.switch_batch`) all call these, so that their answers agree bit for bit:
the same operations in the same order wherever a clock is read. The scheduler's array forms
(``_Clock.phase`` and ``_Clock.contacts`` over many times) write the same arithmetic in numpy;
the loop uses them (plans over a horizon), so they are not twins kept beside it.

A clock runs one gait from ``start_s`` (s) with phase ``phase_at_start`` then; its phase at
``t`` is ``(phase_at_start + (t - start_s) / period_s) mod 1`` (Python's float modulo: numba's
and numpy's are the same, fmod then + 1 below zero). A leg is in stance while its progress
``(phase - offset) mod 1`` is below its duty factor. A hold overrides the gait for one leg: a
swing hold keeps it in the air until ``swing_hold_until_s`` (a swing in progress at a switch
finishes), a stance hold keeps it down until ``stance_hold_until_s`` (a short swing skipped);
-inf is no hold.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gait_env.core.kernels import kernel_basics  # noqa: F401  (first: it sets up numba's cache)

# At a hold's end the phase may round either way: the mode after a hold is asked this long
# after it, s (far below a tick, far above the phase's rounding).
AFTER_HOLD_S = 1e-9


@njit(cache=True)
def clock_phase(phase_at_start: float, start_s: float, period_s: float, t: float) -> float:
    """The clock's phase at time ``t`` (s), in [0, 1)."""
    return (phase_at_start + (t - start_s) / period_s) % 1.0


@njit(cache=True)
def leg_progress(phase: float, offset: float) -> float:
    """How far a leg with phase ``offset`` is through its cycle at clock ``phase``, in [0, 1)
    (its stance is [0, duty), its swing [duty, 1))."""
    return (phase - offset) % 1.0


@njit(cache=True)
def leg_in_stance(phase: float, offset: float, duty: float) -> bool:
    """The gait's own stance of one leg at clock ``phase`` (no holds)."""
    return leg_progress(phase, offset) < duty


@njit(cache=True)
def held_stance(stance: bool, t: float, swing_hold_until_s: float, stance_hold_until_s: float) -> bool:
    """``stance`` at time ``t`` with one leg's holds applied (a stance hold wins)."""
    if t < swing_hold_until_s:
        stance = False
    if t < stance_hold_until_s:
        stance = True
    return stance


@njit(cache=True)
def after_hold_s(hold_s: float) -> float:
    """The time at which the mode after a hold ending at ``hold_s`` is asked, s."""
    return hold_s + AFTER_HOLD_S


@njit(cache=True)
def next_change_s(phase: float, offset: float, duty: float, t: float, period_s: float) -> float:
    """The gait's own next stance/swing change of one leg after ``t`` at clock ``phase``,
    absolute s (no holds; inf for a leg that never lifts)."""
    if duty >= 1.0:
        return math.inf
    progress = leg_progress(phase, offset)
    left = (duty - progress) if progress < duty else (1.0 - progress)
    return t + left * period_s


@njit(cache=True)
def clock_leg_stance(
    phase_at_start: float,
    start_s: float,
    period_s: float,
    offset: float,
    duty: float,
    swing_hold_until_s: float,
    stance_hold_until_s: float,
    t: float,
) -> bool:
    """One leg's planned stance at time ``t`` under one clock, holds included."""
    stance = leg_in_stance(clock_phase(phase_at_start, start_s, period_s, t), offset, duty)
    return held_stance(stance, t, swing_hold_until_s, stance_hold_until_s)


@njit(cache=True)
def clock_leg_next_change_s(
    phase_at_start: float,
    start_s: float,
    period_s: float,
    offset: float,
    duty: float,
    swing_hold_until_s: float,
    stance_hold_until_s: float,
    t: float,
) -> float:
    """When one leg next changes mode after ``t`` under one clock, holds included, absolute s.

    A hold still to end ends the mode at the hold, unless the gait's own mode just after it
    (:func:`after_hold_s`) is the same: then the gait's next change after that. Else the gait's
    own next change.
    """
    for hold in (swing_hold_until_s, stance_hold_until_s):
        if t < hold:
            during = clock_leg_stance(
                phase_at_start, start_s, period_s, offset, duty, swing_hold_until_s, stance_hold_until_s, t
            )
            after = after_hold_s(hold)
            stance_after = clock_leg_stance(
                phase_at_start,
                start_s,
                period_s,
                offset,
                duty,
                swing_hold_until_s,
                stance_hold_until_s,
                after,
            )
            if stance_after != during:
                return hold
            return next_change_s(
                clock_phase(phase_at_start, start_s, period_s, after), offset, duty, after, period_s
            )
    return next_change_s(clock_phase(phase_at_start, start_s, period_s, t), offset, duty, t, period_s)


@njit(cache=True)
def clock_contacts(
    phase_at_start: float,
    start_s: float,
    period_s: float,
    offsets: np.ndarray,
    duty: np.ndarray,
    swing_hold_until_s: np.ndarray,
    stance_hold_until_s: np.ndarray,
    t: float,
    out: np.ndarray,
) -> None:
    """(4,) bool planned stance of every leg at time ``t`` under one clock, into ``out``."""
    phase = clock_phase(phase_at_start, start_s, period_s, t)
    for leg in range(out.shape[0]):
        stance = leg_in_stance(phase, offsets[leg], duty[leg])
        out[leg] = held_stance(stance, t, swing_hold_until_s[leg], stance_hold_until_s[leg])


@njit(cache=True)
def clock_quiet_until_s(
    phase_at_start: float,
    start_s: float,
    period_s: float,
    offsets: np.ndarray,
    duty: np.ndarray,
    swing_hold_until_s: np.ndarray,
    stance_hold_until_s: np.ndarray,
    t: float,
) -> float:
    """The earliest, after ``t``, of every leg's next gait change and of every hold still to
    end, absolute s (inf if none): before it no leg's planned stance can change."""
    phase = clock_phase(phase_at_start, start_s, period_s, t)
    until = math.inf
    for leg in range(offsets.shape[0]):
        if duty[leg] < 1.0:
            until = min(until, next_change_s(phase, offsets[leg], duty[leg], t, period_s))
        for hold in (swing_hold_until_s[leg], stance_hold_until_s[leg]):
            if hold > t:
                until = min(until, hold)
    return until
