"""The gait library and the gait scheduler: duty factors, periodicity, modes, switches (no MuJoCo)."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from gait_env.core.gait.gaits import Gait, default_library, gait_for_turn, get_gait, load_gait_library
from gait_env.core.gait.scheduler import GaitScheduler
from gait_env.core.legs import NUM_LEGS
from gait_env.errors import ConfigError

LIBRARY = default_library()
GAIT_NAMES = sorted(LIBRARY)
MOVING = [name for name in GAIT_NAMES if name != "stand"]
TICK_S = 0.002
MPC_DT_S = 0.026


def test_library_has_the_seed_gaits() -> None:
    assert {"stand", "walk", "trot", "pace", "bound", "pronk", "gallop"} <= set(LIBRARY)
    for name, gait in LIBRARY.items():
        assert gait.name == name
        assert get_gait(name) is gait


def test_the_gallop_turning_left_fast_runs_its_mirror_image() -> None:
    """Left and right legs swapped in the mirror: a leg's stance pattern is its partner's."""
    gallop = LIBRARY["gallop"]
    assert gallop.mirror_turning_left_rad_s == 0.3
    left = gait_for_turn(gallop, 0.75)
    assert left.name == "gallop" and left.tuning == gallop.tuning and left != gallop
    assert left.offsets == (0.2, 0.0, 0.9, 0.7)
    phases = np.linspace(0.0, 1.0, 1000, endpoint=False)
    np.testing.assert_array_equal(left.contacts(phases), gallop.contacts(phases)[:, [1, 0, 3, 2]])
    # The same object each time; up to the threshold and turning right, the gallop itself.
    assert gait_for_turn(gallop, 0.375) is left
    for yaw_rate in (0.3, 0.2, 0.0, -0.75):
        assert gait_for_turn(gallop, yaw_rate) is gallop
    # Only gaits that ask for it.
    for name in GAIT_NAMES:
        if name != "gallop":
            assert gait_for_turn(LIBRARY[name], 1.5) is LIBRARY[name]


@pytest.mark.parametrize("name", GAIT_NAMES)
def test_stance_fraction_equals_duty(name: str) -> None:
    gait = LIBRARY[name]
    # Fine samples over 50 periods, offset so that none falls on a mode change.
    times = (np.arange(200_000) + 0.5) * (50 * gait.period_s / 200_000)
    sched = GaitScheduler(gait, phase=0.137)
    np.testing.assert_allclose(sched.contacts_at(times).mean(axis=0), gait.duty_array, atol=1e-3)
    # The per-tick path (advance + contacts) agrees.
    ticks = round(20 * gait.period_s / 0.0005)
    stance = np.empty((ticks, NUM_LEGS), dtype=bool)
    for i in range(ticks):
        stance[i] = sched.contacts()
        sched.advance(0.0005)
    np.testing.assert_allclose(stance.mean(axis=0), gait.duty_array, atol=2e-3)


@pytest.mark.parametrize("name", GAIT_NAMES)
def test_contact_plan_is_periodic(name: str) -> None:
    gait = LIBRARY[name]
    sched = GaitScheduler(gait, phase=0.3)
    steps = round(gait.period_s / MPC_DT_S)
    assert abs(steps * MPC_DT_S - gait.period_s) < 1e-12  # the library's period is 10 MPC steps
    plan = sched.contact_plan(2 * steps, MPC_DT_S)
    np.testing.assert_array_equal(plan[:steps], plan[steps:])
    times = np.random.default_rng(0).uniform(0.0, 3.0, 500)
    np.testing.assert_array_equal(sched.contacts_at(times), sched.contacts_at(times + gait.period_s))
    # And a period that is no multiple of the MPC step.
    other = GaitScheduler(gait.with_period(0.3113), phase=0.3)
    np.testing.assert_array_equal(other.contacts_at(times), other.contacts_at(times + 0.3113))


def test_plan_matches_the_gait_table() -> None:
    trot = LIBRARY["trot"]
    plan = GaitScheduler(trot).contact_plan(10, MPC_DT_S)
    expected = np.zeros((10, 4), dtype=bool)
    expected[:5, [0, 3]] = True
    expected[5:, [1, 2]] = True
    np.testing.assert_array_equal(plan, expected)


def test_stand_is_always_in_stance() -> None:
    sched = GaitScheduler(LIBRARY["stand"], phase=0.42)
    assert sched.contacts_at(np.linspace(0.0, 10.0, 1001)).all()
    for _ in range(500):
        assert sched.contacts().all()
        sched.advance(TICK_S)
    assert np.all(np.isinf(sched.time_left_in_mode_s()))
    assert np.all(sched.swing_progress() == 0.0)


@pytest.mark.parametrize("name", MOVING)
def test_time_in_mode_plus_time_left_is_the_mode_duration(name: str) -> None:
    gait = LIBRARY[name]
    sched = GaitScheduler(gait)
    for _ in range(round(1.5 * gait.period_s / TICK_S)):  # past every leg's first, partial mode
        sched.advance(TICK_S)
    for _ in range(round(2 * gait.period_s / TICK_S)):
        total = sched.time_in_mode_s() + sched.time_left_in_mode_s()
        expected = np.where(sched.contacts(), gait.stance_duration_s, gait.swing_duration_s)
        # A mode change is seen at the first tick at or after it: up to one tick short.
        assert np.all(total <= expected + 1e-9)
        assert np.all(total >= expected - TICK_S - 1e-9)
        progress = sched.swing_progress()
        assert np.all((progress >= 0.0) & (progress <= 1.0))
        sched.advance(TICK_S)


# --- switches ----------------------------------------------------------------------------------------


def _intervals(stance: np.ndarray, times: np.ndarray) -> list[tuple[float, float, bool]]:
    """Runs of one leg's sampled mode: (start, end, in_stance); the first and last are cut."""
    edges = np.flatnonzero(np.diff(stance.astype(int))) + 1
    bounds = np.concatenate([[0], edges, [len(stance)]])
    return [(times[a], times[b - 1], bool(stance[a])) for a, b in itertools.pairwise(bounds)]


def _expected_after_switch(
    old: Gait,
    old_phase0: float,
    target: Gait,
    entry_phase: float,
    switch_s: float,
    min_frac: float,
    times,
    max_stance_s: float = np.inf,
) -> np.ndarray:
    """The switch rules, written out independently of the scheduler: (n, 4) stance at ``times``
    (the scheduler started in ``old`` at ``old_phase0`` at time 0 and ran without a switch)."""
    old_phase = (old_phase0 + switch_s / old.period_s) % 1.0
    target_phase = (entry_phase + (times - switch_s) / target.period_s) % 1.0
    out = target.contacts(target_phase)
    old_prog = (old_phase - old.offsets_array) % 1.0
    new_prog = (entry_phase - target.offsets_array) % 1.0
    for leg in range(NUM_LEGS):
        if old_prog[leg] >= old.duty[leg]:  # in swing at the switch: finish the old swing
            touchdown = switch_s + (1.0 - old_prog[leg]) * old.period_s
            out[times < touchdown, leg] = False
        elif new_prog[leg] >= target.duty[leg]:  # the target lifts it: skip too short a swing
            left = (1.0 - new_prog[leg]) * target.period_s
            # Its stance so far (counted from time 0 at most), the skipped swing and the next stance.
            stance_s = min(switch_s, old_prog[leg] * old.period_s) + left + target.stance_duration_s[leg]
            if left < min_frac * target.swing_duration_s[leg] and stance_s <= max_stance_s:
                out[times < switch_s + left, leg] = True
    return out


def _switch_cases() -> list[tuple[str, str, float, float]]:
    rng = np.random.default_rng(3)
    cases = []
    for old in [*MOVING, "stand"]:
        for target in [*MOVING, "stand"]:
            if old == target:
                continue
            cases.append((old, target, float(rng.uniform()), float(rng.uniform())))
    return cases


SWITCH_CASES = _switch_cases()


@pytest.mark.parametrize(("old_name", "target_name", "old_phase", "entry_phase"), SWITCH_CASES)
def test_delayed_switch_follows_old_then_target(
    old_name: str, target_name: str, old_phase: float, entry_phase: float
) -> None:
    old, target = LIBRARY[old_name], LIBRARY[target_name]
    min_frac = 0.5
    sched = GaitScheduler(old, old_phase, min_swing_fraction=min_frac)
    sched.advance(0.05)
    delay = 0.1131
    switch_s = sched.time_s + delay
    sched.switch(target, entry_phase, delay_s=delay)
    assert sched.pending_switch_s == pytest.approx(switch_s)
    times = sched.time_s + (np.arange(20_000) + 0.37) * 1e-4  # 2 s, never on a mode change
    got = sched.contacts_at(times)
    before = times < switch_s
    reference = GaitScheduler(old, old_phase)
    np.testing.assert_array_equal(got[before], reference.contacts_at(times[before]))
    expected = _expected_after_switch(old, old_phase, target, entry_phase, switch_s, min_frac, times[~before])
    np.testing.assert_array_equal(got[~before], expected)
    # The per-tick path sees the same: advance through the switch and compare.
    dt = 5e-4
    tick_times = sched.time_s + dt * np.arange(1, 800)
    for t in tick_times:
        sched.advance(dt)
        assert abs(sched.time_s - t) < 1e-9
        np.testing.assert_array_equal(sched.contacts(), sched.contacts_at([sched.time_s])[0])
    assert sched.gait is target
    assert sched.pending_switch_s is None


@pytest.mark.parametrize("delay_s", [0.0, 0.1131])
@pytest.mark.parametrize(("old_name", "target_name", "old_phase", "entry_phase"), SWITCH_CASES)
def test_a_skipped_swing_keeps_a_stance_within_max_stance(
    old_name: str, target_name: str, old_phase: float, entry_phase: float, delay_s: float
) -> None:
    """A leg stays down through a short swing only if its whole stance fits ``max_stance_s``."""
    old, target = LIBRARY[old_name], LIBRARY[target_name]
    times_kept = {}
    for max_stance_s in (0.12, 0.2, 0.3):
        sched = GaitScheduler(old, old_phase, min_swing_fraction=0.9)
        sched.max_stance_s = max_stance_s
        sched.advance(0.0371)
        switch_s = sched.time_s + delay_s
        sched.switch(target, entry_phase, delay_s=delay_s)
        times = switch_s + (np.arange(10_000) + 0.37) * 1e-4
        expected = _expected_after_switch(
            old, old_phase, target, entry_phase, switch_s, 0.9, times, max_stance_s
        )
        got = sched.contacts_at(times)
        np.testing.assert_array_equal(got, expected)
        times_kept[max_stance_s] = got.sum()
    # A longer limit never lifts a leg a shorter one keeps down.
    assert times_kept[0.12] <= times_kept[0.2] <= times_kept[0.3]


def test_a_fast_gallop_entry_lifts_the_foot_it_would_drag() -> None:
    """Bound to gallop at phase 0.92 at the end of the front feet's stance: FL's swing left
    (0.073 s, half of the gallop's 0.156 s swing at most) is short, so it would stay down
    through it and the gallop's stance, 0.28 s of stance in all. At 2.7 m/s its foot would
    fall 0.76 m behind its hip: with 0.4 m of travel (max_stance_s 0.15 s) it lifts off; at
    0.5 m/s (0.8 s) it stays down."""
    bound, gallop = LIBRARY["bound"], LIBRARY["gallop"]
    fl = 1
    for speed, entry, stays_down in ((2.7, 0.92, False), (0.5, 0.92, True)):
        sched = GaitScheduler(bound, 0.5, min_swing_fraction=0.5)
        sched.advance(0.4 * bound.period_s - 1e-3)  # just before the front feet lift
        assert sched.contacts()[fl]
        sched.max_stance_s = 0.4 / speed
        sched.switch(gallop, entry)
        assert bool(sched.contacts()[fl]) is stays_down


@pytest.mark.parametrize(("old_name", "target_name", "old_phase", "entry_phase"), SWITCH_CASES)
def test_switch_finishes_swings_and_skips_short_ones(
    old_name: str, target_name: str, old_phase: float, entry_phase: float
) -> None:
    old, target = LIBRARY[old_name], LIBRARY[target_name]
    for min_frac in (0.0, 0.5, 0.9):
        sched = GaitScheduler(old, old_phase, min_swing_fraction=min_frac)
        sched.advance(0.0371)
        switch_s = sched.time_s
        swinging = ~sched.contacts_at([switch_s])[0]
        old_left = sched.time_left_in_mode_s()
        sched.switch(target, entry_phase)  # immediate
        times = switch_s + (np.arange(20_000) + 0.37) * 1e-4
        got = sched.contacts_at(times)
        for leg in range(NUM_LEGS):
            if swinging[leg]:
                # Stays in swing until its old planned touchdown.
                assert not got[times < switch_s + old_left[leg] - 1e-9, leg].any()
            for start, end, stance in _intervals(got[:, leg], times)[1:-1]:
                if not stance:  # a whole swing that began at or after the switch
                    assert end - start + 1e-4 >= min_frac * target.swing_duration_s[leg] - 1e-9


@pytest.mark.parametrize("delay_s", [0.0, 0.1131])
@pytest.mark.parametrize(("old_name", "target_name", "old_phase", "entry_phase"), SWITCH_CASES)
def test_time_left_matches_the_plan_after_a_switch(
    old_name: str, target_name: str, old_phase: float, entry_phase: float, delay_s: float
) -> None:
    """After a switch, each leg's time left in its mode is where its plan first changes."""
    for min_frac in (0.0, 0.5, 0.9):
        sched = GaitScheduler(LIBRARY[old_name], old_phase, min_swing_fraction=min_frac)
        sched.advance(0.0371)
        sched.switch(LIBRARY[target_name], entry_phase, delay_s=delay_s)
        sched.advance(1e-6)  # the cached contacts of the present tick are refreshed by advance
        times = sched.time_s + (np.arange(20_000) + 0.37) * 1e-4
        got = sched.contacts_at(times)
        np.testing.assert_array_equal(sched.contacts(), got[0])
        left = sched.time_left_in_mode_s()
        for leg in range(NUM_LEGS):
            changes = np.flatnonzero(got[:, leg] != got[0, leg])
            if changes.size:
                assert abs(times[changes[0]] - (sched.time_s + left[leg])) <= 1e-4 + 1e-9, (min_frac, leg)
            else:
                assert left[leg] > times[-1] - sched.time_s, (min_frac, leg)


class _EveryTick(GaitScheduler):
    """The scheduler without advance()'s shortcut: the stance evaluated at every tick."""

    def advance(self, dt_s: float) -> None:
        self._quiet_until_s = -np.inf
        super().advance(dt_s)


@pytest.mark.parametrize(("old_name", "target_name", "old_phase", "entry_phase"), SWITCH_CASES[::3])
def test_skipping_quiet_ticks_changes_nothing(
    old_name: str, target_name: str, old_phase: float, entry_phase: float
) -> None:
    """advance() evaluates the stance only near a possible mode change: tick for tick, through an
    immediate and a delayed switch (holds included), the stance and the mode starts are those
    of an evaluation at every tick."""
    fast = GaitScheduler(LIBRARY[old_name], old_phase, min_swing_fraction=0.9)
    plain = _EveryTick(LIBRARY[old_name], old_phase, min_swing_fraction=0.9)
    evaluated = 0
    for tick in range(1200):
        if tick == 137:
            for sched in (fast, plain):
                sched.switch(LIBRARY[target_name], entry_phase)
        if tick == 611:
            for sched in (fast, plain):
                sched.switch(LIBRARY[old_name], entry_phase, delay_s=0.0371)
        before = fast._quiet_until_s
        fast.advance(TICK_S)
        plain.advance(TICK_S)
        evaluated += fast._quiet_until_s != before
        np.testing.assert_array_equal(fast.contacts_view(), plain.contacts_view())
        np.testing.assert_array_equal(fast.time_in_mode_s(), plain.time_in_mode_s())
        assert fast.gait is plain.gait
    assert evaluated < 1200 // 3  # the shortcut did skip most ticks


def test_switch_replaces_a_pending_switch() -> None:
    sched = GaitScheduler(LIBRARY["trot"])
    sched.switch(LIBRARY["pace"], 0.0, delay_s=0.2)
    sched.switch(LIBRARY["bound"], 0.0, delay_s=0.3)
    assert sched.pending_switch_s == pytest.approx(0.3)
    for _ in range(round(0.35 / TICK_S)):
        sched.advance(TICK_S)
    assert sched.gait.name == "bound"


def test_copy_is_independent() -> None:
    sched = GaitScheduler(LIBRARY["trot"])
    other = sched.copy()
    other.switch(LIBRARY["pace"], 0.0)
    other.advance(0.1)
    assert sched.gait.name == "trot" and sched.time_s == 0.0


def test_negative_delay_is_refused() -> None:
    with pytest.raises(ValueError, match="delay_s"):
        GaitScheduler(LIBRARY["trot"]).switch(LIBRARY["pace"], 0.0, delay_s=-0.1)


# --- the library file -----------------------------------------------------------------------------


def test_unknown_gait_names_it() -> None:
    with pytest.raises(ConfigError, match="'canter'") as info:
        get_gait("canter")
    assert "trot" in str(info.value)  # lists the known gaits


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("trot:\n  period_s: 0.26\n  offsets: [0, 0.5, 0.5, 0]\n  duty: 0.5\n  gap: 2\n", ["gap", "trot"]),
        ("trot:\n  period_s: 0.26\n  offsets: [0, 0.5, 0.5, 0]\n  duty: 1.5\n", ["duty", "1.5", "trot"]),
        ("trot:\n  period_s: 0.26\n  offsets: [0, 0.5, 0.5]\n  duty: 0.5\n", ["offsets", "trot"]),
        ("trot:\n  period_s: fast\n  offsets: [0, 0.5, 0.5, 0]\n  duty: 0.5\n", ["period_s", "trot"]),
        ("trot: 3\n", ["trot"]),
        (
            "trot:\n  period_s: 0.26\n  offsets: [0, 0.5, 0.5, 0]\n  duty: 0.5\n"
            "  mirror_turning_left_rad_s: -1\n",
            ["mirror_turning_left_rad_s", "-1", "trot"],
        ),
    ],
)
def test_bad_gait_file_names_key_and_file(tmp_path, body: str, words: list[str]) -> None:
    path = tmp_path / "my_gaits.yaml"
    path.write_text(body)
    with pytest.raises(ConfigError) as info:
        load_gait_library(path)
    message = str(info.value)
    for word in [*words, str(path)]:
        assert re.search(re.escape(word), message), (word, message)
