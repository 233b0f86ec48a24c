"""Late touchdown: a gait that waits for a foot late to touch down (its planned stance begun, the
foot still in the air) plans it no force until it touches or has waited its window out; no wait
for a foot's first touchdown after a switch if it was in swing before it.

The contact sensor is replaced by one with a known timing: each foot touches down a chosen time
after its planned touchdown (``robot.feet_in_contact`` is what the controller reads), so that
which feet must wait at which tick is known by hand from the scheduler's clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pytest

from gait_env.control.controller import LocomotionController
from gait_env.core.gait.gaits import Gait, default_library, get_gait
from gait_env.core.planning.reference import Command
from gait_env.sim.robot import MiniCheetah

# Each foot touches the ground this long after its planned touchdown, s: two and a half leg ticks,
# inside the trot's window (15% of its 0.13 s stance); the hind left foot never (its wait ends
# with the window).
DELAY_S = np.array([0.005, 0.005, 0.005, np.inf])


def _with_wait(name: str, waits: bool | None) -> Gait:
    """The library's ``name`` with its late-touchdown setting replaced (None: as shipped)."""
    gait = get_gait(name)
    if waits is None:
        return gait
    return replace(gait, tuning=replace(gait.tuning, late_touchdown=waits))


def _controller(gait: Gait, speed_m_s: float = 0.5) -> LocomotionController:
    """A controller from the home pose whose feet touch down ``DELAY_S`` late."""
    robot = MiniCheetah()
    robot.reset_home()
    controller = LocomotionController(robot, gait)
    controller.set_command(Command(vx=speed_m_s))
    scheduler = controller.scheduler

    def feet_in_contact() -> np.ndarray:
        return scheduler.contacts() & (scheduler.time_in_mode_s() >= DELAY_S)

    robot.feet_in_contact = feet_in_contact  # the sensor the controller reads
    return controller


@dataclass
class _Record:
    """Per tick: the feet the controller holds late, those a hand count says a waiting gait must
    hold late, and those in the air in their planned stance that had not lifted since the gait's
    clock began (late, but not to be waited for)."""

    late: list[np.ndarray] = field(default_factory=list)
    expected: list[np.ndarray] = field(default_factory=list)
    unwaited: list[np.ndarray] = field(default_factory=list)
    # At each MPC step: its first step's contact plan, the hand count's late feet, the forces solved.
    plans: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)


def _run(
    controller: LocomotionController, seconds: float, contacts_before: np.ndarray | None = None
) -> _Record:
    """Tick ``seconds``; by hand, a waiting gait holds a foot late after a tick if its planned
    stance has begun, it lifted off since the gait's clock began (from a reset, a foot in swing
    starts its swing with the clock; a swing begun before a switch is not waited for), and the
    time since its planned touchdown is below both its delay and the window
    (``legs.late_touchdown_window`` of the stance's length). ``contacts_before``: the planned
    contacts just before a switch made before this call (None: a fresh gait)."""
    record = _Record()
    scheduler = controller.scheduler
    window = controller.config.legs.late_touchdown_window
    previous = scheduler.contacts() if contacts_before is None else contacts_before
    lifted = ~previous if contacts_before is None else np.zeros(4, dtype=bool)
    seen: list[np.ndarray] = []
    controller.problem_hook = lambda x0, x_ref, feet, plan: seen.append(plan[0].copy())
    for _ in range(round(seconds / controller.config.leg_dt_s)):
        stance = scheduler.contacts()
        in_mode, left = scheduler.time_in_mode_s(), scheduler.time_left_in_mode_s()
        lifted |= previous & ~stance
        previous = stance
        in_air = stance & (in_mode < DELAY_S) & (in_mode < window * (in_mode + left))
        controller.tick()
        record.late.append(controller.late_feet().copy())
        record.expected.append(in_air & lifted)
        record.unwaited.append(in_air & ~lifted)
        if seen:
            record.plans.append((seen.pop(), in_air & lifted, controller.stance_forces.copy()))
    controller.problem_hook = None
    return record


@pytest.mark.parametrize("name", sorted(set(default_library()) - {"stand"}))
def test_each_gait_waits_for_late_feet_exactly_as_the_clock_says_if_it_waits(name: str) -> None:
    """Two periods of every gait of the library with late feet: the feet held late are, tick by
    tick, the hand count's where the gait waits, and none where it does not; of the shipped
    gaits only the trot waits (the other gaits' feet are as late, and not waited for)."""
    gait = get_gait(name)
    record = _run(_controller(gait), 2 * gait.period_s)
    assert any(expected.any() for expected in record.expected)  # feet were late: not a trivial case
    waited = any(late.any() for late in record.late)
    assert waited == (name == "trot"), name
    if waited:
        np.testing.assert_array_equal(record.late, record.expected)


@pytest.mark.parametrize("waits", [True, False])
def test_a_late_foot_is_planned_no_force_and_its_wait_ends_at_touchdown_or_the_window(waits: bool) -> None:
    """The trot, waiting and not: while a foot is late the MPC's first step plans it no force
    and solves none for it; a foot that never touches waits the window out (10 ticks of 2 ms:
    15% of 0.13 s is 19.5 ms). Without the wait the same late feet are planned to push."""
    record = _run(_controller(_with_wait("trot", waits)), 0.8)
    np.testing.assert_array_equal(record.late, record.expected if waits else np.zeros_like(record.late))
    # The hind left foot's 3 touchdowns at 0.26, 0.52 and 0.78 s, 10 ticks each.
    assert sum(expected[3] for expected in record.expected) == 30
    late_steps = [(plan, late, forces) for plan, late, forces in record.plans if late.any()]
    assert len(late_steps) >= 3  # the trot's touchdowns fall on MPC steps
    for plan, late, forces in late_steps:
        if waits:
            assert not (plan & late).any()
            np.testing.assert_array_equal(forces[late], 0.0)
        else:
            assert plan[late].all()  # planned to push, although in the air


def test_a_foot_in_swing_at_a_switch_is_not_waited_for_at_its_first_touchdown() -> None:
    """The bound (it does not wait) switched at 1.04 s, an MPC step, to the trot at phase 0.25:
    the feet in swing at the switch touch down late in the trot and are not waited for until
    they have lifted again; the trot's own swings are (the hand count of every tick after the
    switch, the trot's clock starting at the switch)."""
    controller = _controller(get_gait("bound"), speed_m_s=1.0)
    before = _run(controller, 1.04)
    assert not any(late.any() for late in before.late)  # the bound waits for none
    assert any(expected.any() for expected in before.expected)
    ticks = round(1.04 / controller.config.leg_dt_s)
    assert ticks % controller.config.mpc_every_ticks == 0  # the env switches at an MPC step
    contacts = controller.scheduler.contacts()
    swinging = ~contacts
    assert swinging.any()
    controller.switch_gait(get_gait("trot"), 0.25)
    after = _run(controller, 0.6, contacts_before=contacts)
    np.testing.assert_array_equal(after.late, after.expected)
    # Not a trivial case: the feet in swing at the switch landed late, and later waited.
    assert np.array(after.unwaited)[:, swinging].any()
    assert np.array(after.late)[:, swinging].any()
