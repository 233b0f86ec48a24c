"""Late touchdown per gait: the trot waits for a foot that is late to touch down (its planned
stance begun, the foot still in the air), the other gaits do not, and no gait waits for the first
touchdown after a switch of a foot that was in swing before it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gait_env.closed_loop import ClosedLoop
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gaits import get_gait
from gait_env.core.reference import Command

# The envelope's trot corner: 2.5 m/s turning left at 0.75 rad/s, 0.4 m/s to the right (outward).
CORNER = Command(2.5, -0.4, 0.75)


def test_the_shipped_trot_waits_for_late_feet_and_no_other_gait_does() -> None:
    assert ControllerConfig().legs.late_touchdown is False
    assert get_gait("trot").tuning.late_touchdown is True
    for name in ("walk", "pace", "bound", "gallop", "pronk"):
        assert get_gait(name).tuning.late_touchdown is None, name


@pytest.mark.parametrize(("gait", "waits"), [("trot", True), ("bound", False)])
def test_late_feet_are_waited_for_only_in_a_gait_that_says_so(gait: str, waits: bool) -> None:
    """2 s at the trot's corner (the bound straight at 2.5 m/s): the trot has late feet at some
    ticks, the bound none, although its feet are late too (planned stance, not in contact)."""
    command = CORNER if gait == "trot" else Command(2.5)
    loop = ClosedLoop(gait, seed=1, command=command)
    late = in_air = 0
    for _ in range(int(2.0 / loop.leg_dt_s)):
        loop.tick()
        late += int(loop.controller.late_feet().sum())
        in_air += int((loop.controller.scheduler.contacts() & ~loop.robot.feet_in_contact()).sum())
    assert in_air > 20
    assert (late > 20) if waits else (late == 0)


def test_a_foot_in_swing_before_a_switch_is_not_waited_for_at_its_first_touchdown() -> None:
    """A bound at 1.5 m/s switched to the trot at 1 s: the rear feet, in swing since before the
    switch, touch down in the trot late (planned stance begun, not in contact), yet are not
    waited for until they have lifted again; the trot's own swings are."""
    loop = ClosedLoop("bound", seed=1, command=Command(1.5))
    controller, scheduler = loop.controller, loop.controller.scheduler
    for _ in range(int(1.0 / loop.leg_dt_s)):
        loop.tick()
    while controller._tick % controller._mpc_every_ticks:  # the env switches at an MPC step
        loop.tick()
    switch_s = scheduler.time_s
    swung_before = ~scheduler.contacts() & (switch_s - scheduler.time_in_mode_s() < switch_s - 1e-9)
    assert swung_before.any()
    controller.switch_gait(get_gait("trot"), 0.2)
    lifted = np.zeros(4, dtype=bool)
    previous = scheduler.contacts().copy()
    late_before = touched_late = late_own = 0
    for _ in range(int(0.5 / loop.leg_dt_s)):
        loop.tick()
        stance = scheduler.contacts()
        lifted |= previous & ~stance
        previous = stance.copy()
        first = swung_before & ~lifted
        late_before += int((controller.late_feet() & first).sum())
        touched_late += int((stance & ~loop.robot.feet_in_contact() & first).sum())
        late_own += int((controller.late_feet() & lifted).sum())
    assert touched_late > 0
    assert late_before == 0
    assert late_own > 0


def test_waiting_for_late_feet_holds_the_trots_corner_on_its_command() -> None:
    """At the corner the trot without waiting slid outward (0.37 m/s over the command) and ran
    0.25 m/s slow: a quarter of the MPC's vertical force went to feet still in the air. 6 s from
    start 1: with waiting both stay under 0.1 m/s from 2 s on."""
    trot = get_gait("trot")
    results = {}
    for waits in (True, False):
        gait = replace(trot, tuning=replace(trot.tuning, late_touchdown=waits))
        loop = ClosedLoop(gait, seed=1, command=CORNER)
        vel = []
        for tick in range(int(6.0 / loop.leg_dt_s)):
            loop.tick()
            if tick * loop.leg_dt_s >= 2.0:
                vel.append(loop.robot.base_lin_vel_body())
        assert loop.fall_check() is None
        vel = np.array(vel)
        results[waits] = (np.mean(np.abs(vel[:, 0] - CORNER.vx)), np.mean(vel[:, 1] - CORNER.vy))
    (speed_error, drift), (speed_error_plain, drift_plain) = results[True], results[False]
    assert speed_error < 0.1 and abs(drift) < 0.1, results
    assert speed_error_plain > 0.15 and drift_plain < -0.2, results
