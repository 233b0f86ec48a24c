"""The compiled planning kernels (:mod:`gait_env.core.kernels.plan_kernels`) against the numpy forms
they stand for: contact plan, footholds and stance feet (no MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HIP_POS_BODY
from test_scalar_paths import assert_same

from gait_env.core.gait.gaits import default_library
from gait_env.core.gait.scheduler import GaitScheduler
from gait_env.core.kernels.plan_kernels import clock_contact_plan, footholds, stance_feet, touchdown_times
from gait_env.core.planning.footstep import FootstepConfig, centrifugal_setting, plan_footholds

LIBRARY = default_library()


def _settings(config: FootstepConfig) -> np.ndarray:
    return np.array(
        [config.raibert_gain, config.max_offset_m, config.lateral_offset_m, centrifugal_setting(config)]
    )


@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_contact_plan_kernel_is_contacts_at(name: str) -> None:
    """The one-clock plan, holds included (after a switch), is contacts_at's at the midpoints."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        sched = GaitScheduler(LIBRARY[name], float(rng.uniform()), min_swing_fraction=0.9)
        sched.advance(float(rng.uniform(0.0, 2.0)))
        if rng.uniform() < 0.7:  # an immediate switch leaves one clock with holds
            sched.switch(LIBRARY[str(rng.choice(sorted(LIBRARY)))], float(rng.uniform()))
            sched.advance(float(rng.uniform(0.0, 0.1)))
        clock = sched.clock_now
        for horizon, dt in ((10, 0.026), (16, 0.026), (7, 0.0313)):
            times = sched.time_s + (np.arange(horizon) + 0.5) * dt
            expected = clock.contacts(times)
            got = np.empty((horizon, 4), dtype=bool)
            clock_contact_plan(*clock.kernel_args(), sched.time_s, dt, got)
            np.testing.assert_array_equal(got, expected)
            np.testing.assert_array_equal(sched.contact_plan(horizon, dt), sched.contacts_at(times))


@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_time_left_kernel_is_the_plain_rules(name: str) -> None:
    """The one-clock time left in mode (compiled) is the plain per-leg rules', to the bit, holds
    included: at every tick of a cycle after an immediate switch and at the holds' own ends."""
    rng = np.random.default_rng(5)
    holds_seen = 0
    for _ in range(12):
        sched = GaitScheduler(LIBRARY[name], float(rng.uniform()), min_swing_fraction=0.9)
        sched.advance(float(rng.uniform(0.0, 2.0)))
        if rng.uniform() < 0.8:  # an immediate switch leaves one clock with holds
            sched.switch(LIBRARY[str(rng.choice(sorted(LIBRARY)))], float(rng.uniform()))
        clock = sched.clock_now
        holds = np.concatenate([clock.swing_hold_until_s, clock.stance_hold_until_s])
        holds_seen += int(np.sum(holds > sched.time_s))
        for _ in range(int(clock.gait.period_s / 0.002) + 1):
            assert len(sched._clocks) == 1
            sched._time_left = None  # the compiled path, not the cached answer
            np.testing.assert_array_equal(sched.time_left_in_mode_s(), sched.time_left_in_mode_plain_s())
            sched.advance(0.002)
        for hold in holds[np.isfinite(holds)]:  # exactly at a hold's end and just around it
            for t in (hold - 1e-12, hold, hold + 1e-12):
                sched.time_s, sched._time_left = float(t), None
                np.testing.assert_array_equal(sched.time_left_in_mode_s(), sched.time_left_in_mode_plain_s())
    assert holds_seen > 0 or LIBRARY[name].duty == (1.0,) * 4


@pytest.mark.parametrize("centrifugal", [True, False])
@pytest.mark.parametrize("lateral_offset_m", [0.062, 0.0])
@pytest.mark.parametrize("centrifugal_gain", [0.5, 1.0])
def test_footholds_kernel_is_plan_footholds(
    centrifugal: bool, lateral_offset_m: float, centrifugal_gain: float
) -> None:
    rng = np.random.default_rng(1)
    config = FootstepConfig(
        use_centrifugal=centrifugal, lateral_offset_m=lateral_offset_m, centrifugal_gain=centrifugal_gain
    )
    for _ in range(200):
        args = (
            HIP_POS_BODY,
            rng.normal(0.0, 1.0, 3) + np.array([0.0, 0.0, 0.3]),
            float(rng.uniform(-np.pi, np.pi)),
            rng.normal(0.0, 1.5, 3),
            rng.normal(0.0, 1.5, 3),
            float(rng.normal(0.0, 1.0)),
            np.where(rng.uniform(size=4) < 0.1, np.inf, rng.uniform(0.0, 0.3, 4)),
            rng.uniform(0.05, 0.3, 4),
            0.02,
        )
        out = np.empty((4, 3))
        footholds(*args, _settings(config), out)
        assert_same(out, plan_footholds(*args, config))


def test_footholds_kernel_clips_the_offset() -> None:
    config = FootstepConfig(max_offset_m=0.05)
    args = (HIP_POS_BODY, np.zeros(3), 0.0, np.array([3.0, 0.0, 0.0]), np.zeros(3), 0.0, np.zeros(4))
    rest = (np.full(4, 0.2), 0.0)
    out = np.empty((4, 3))
    footholds(*args, *rest, _settings(config), out)
    expected = plan_footholds(*args, *rest, config)
    np.testing.assert_array_equal(out, expected)
    assert np.all(expected[:, 0] - HIP_POS_BODY[:, 0] == pytest.approx(0.05))


def test_stance_feet_kernel_is_the_accumulated_where() -> None:
    rng = np.random.default_rng(4)
    for _ in range(100):
        plan = rng.uniform(size=(10, 4)) < 0.6
        holds, now = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
        lifted_before = np.logical_or.accumulate(~plan, axis=0)
        expected = np.where(lifted_before[:, :, None], holds[None], now[None])
        got = np.empty((10, 4, 3))
        stance_feet(plan, holds, now, got)
        np.testing.assert_array_equal(got, expected)


def test_touchdown_times_kernel_is_the_numpy_form() -> None:
    """To touchdown: time left, plus the swing for a foot in stance; the next stance, the next
    touchdown's gait's (GaitScheduler.next_stance_duration_s)."""
    rng = np.random.default_rng(5)
    names = sorted(LIBRARY)
    for _ in range(100):
        now, last = LIBRARY[str(rng.choice(names))], LIBRARY[str(rng.choice(names))]
        left = np.where(rng.uniform(size=4) < 0.1, np.inf, rng.uniform(0.0, 0.3, 4))
        stance = rng.uniform(size=4) < 0.5
        to_touchdown, next_stance = np.empty(4), np.empty(4)
        touchdown_times(
            left,
            stance,
            now.duty_array,
            now.period_s,
            last.duty_array,
            last.period_s,
            to_touchdown,
            next_stance,
        )
        np.testing.assert_array_equal(to_touchdown, np.where(stance, left + now.swing_duration_s, left))
        np.testing.assert_array_equal(next_stance, last.stance_duration_s)
