"""A fast slice of the envelope: every gait, a turning trot and one shipped env episode hold.

The full envelope and switch table are slow (`gait-env envelope`, `gait-env switches` and the
slow-marked tests); these runs catch a controller change that breaks a gait outright.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import gait_env  # noqa: F401  (registers the env ids)
from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.planning.reference import Command
from gait_env.studies.gait_run import RunSpec, run_gait

# A command inside each gait's envelope that exercises it (turning where the gait turns).
GAIT_COMMANDS = {
    "walk": Command(0.4, 0.0, 0.5),
    "trot": Command(1.5, 0.2, 0.75),
    "pace": Command(0.5, 0.0, 0.5),
    "bound": Command(2.5, 0.0, 0.375),
    "gallop": Command(2.5, 0.0, 0.375),
    "pronk": Command(0.5, 0.0, 0.5),
}


@pytest.mark.parametrize("gait", sorted(GAIT_COMMANDS))
def test_every_gait_holds_a_turning_command(gait: str) -> None:
    """6 s from the home pose; the speed error over the last 3 s, once the reference has ramped to
    the command, and, looser, from the first second on (the ramp from the stand counts there:
    the bound's 0.089 m/s, the most of the six, against 0.055 from 3 s on)."""
    command = GAIT_COMMANDS[gait]
    result = run_gait(RunSpec(gait, command, 6.0, seed=2))
    assert not result.fell, f"{gait} fell ({result.fall_reason}) at {result.sim_time_s:.2f} s"
    late = result.log.time_s >= 3.0
    assert np.mean(np.abs(result.log.lin_vel_body[late, 0] - command.vx)) < 0.1
    # The ramp too: from the first second on (0.2 before the ramp over the horizon).
    assert result.summary()["mean_speed_error"] < 0.15


def test_the_trot_turns_at_one_rad_per_second_without_rolling() -> None:
    """1 m/s at 1 rad/s: the roll stays small and the body does not drift outward."""
    result = run_gait(RunSpec("trot", Command(1.0, 0.0, 1.0), 5.0, seed=1))
    assert not result.fell
    settled = result.settled()
    roll_deg = np.degrees(result.log.rpy[settled, 0])
    assert np.mean(np.abs(roll_deg)) < 4.0
    assert abs(np.mean(result.log.lin_vel_body[settled, 1])) < 0.05


def test_the_gallop_turns_left_at_three_m_per_s() -> None:
    """3 m/s at +0.75 rad/s, in the gallop's mirror image: before it (the table that holds turns
    to the right), this run fell at 3.2 s, and 5 of 5 starts fell within 5.4 s."""
    result = run_gait(RunSpec("gallop", Command(3.0, 0.0, 0.75), 5.0, seed=3))
    assert not result.fell, f"fell ({result.fall_reason}) at {result.sim_time_s:.2f} s"


def test_one_episode_of_the_shipped_env_under_argmin_runs_to_its_end() -> None:
    """GaitTransition-v1 as shipped, seed 10000 (the first of the README's evaluation seeds,
    which argmin holds): 12 s with several switches between trot, bound and gallop."""
    env = gymnasium.make("GaitTransition-v1")
    _, info = env.reset(seed=10000)
    terminated = truncated = False
    switches = 0
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(int(np.argmin(info["candidate_costs"])))
        switches += 1
    env.close()
    assert truncated and not terminated
    assert switches >= 3


def _mean_over_3_to_6_s(gait: str, command: Command, read) -> float:
    """The mean of ``read(robot)`` over seconds 3 to 6 of ``gait`` from start 1 (it must hold)."""
    loop = ClosedLoop(gait, seed=1, command=command)
    values = []
    for tick in range(int(6.0 / loop.leg_dt_s)):
        loop.tick()
        if tick * loop.leg_dt_s >= 3.0:
            values.append(read(loop.robot))
    assert loop.fall_check() is None
    return float(np.mean(values))


def test_the_gallop_runs_straight_without_sliding_sideways() -> None:
    """Straight at 2.5 m/s the gallop's footfalls are not symmetric: its lateral trim holds the
    mean body-frame lateral speed over seconds 3 to 6 under 0.05 m/s (0.08 and more without
    it; that the trim reaches the MPC is tests/test_controller_reference.py)."""
    slide = _mean_over_3_to_6_s("gallop", Command(vx=2.5), lambda robot: robot.base_lin_vel_body()[1])
    assert abs(slide) < 0.05, slide


@pytest.mark.parametrize("yaw_rate", [0.0, 0.75])
def test_the_bound_rides_level(yaw_rate: float) -> None:
    """At 2.5 m/s, straight and turning at 0.75 rad/s, the bound's pitch trim keeps its mean
    pitch over seconds 3 to 6 under 0.5 degrees (measured 0.19 and 0.31; 1.8 and 2.5 nose down
    without it)."""
    pitch = _mean_over_3_to_6_s(
        "bound", Command(vx=2.5, yaw_rate=yaw_rate), lambda robot: np.degrees(robot.base_rpy()[1])
    )
    assert abs(pitch) < 0.5, pitch


def test_the_trot_turns_without_rolling_outward() -> None:
    """At 1 m/s turning left at 0.75 rad/s the trot's roll trim keeps its mean roll over
    seconds 3 to 6 under 0.5 degrees (above 0.8, right side down, without it)."""
    roll = _mean_over_3_to_6_s(
        "trot", Command(vx=1.0, yaw_rate=0.75), lambda robot: np.degrees(robot.base_rpy()[0])
    )
    assert abs(roll) < 0.5, roll


def test_the_candidates_see_the_reference_the_mpc_tracks_next() -> None:
    """With the bound's pitch trim and the trot's roll trim wound up, the reference the transition
    candidates are scored against (candidate_eval.coming_reference) is the one the next MPC step
    hands the MPC (read through the controller's problem hook), bit for bit."""
    from gait_env.control.candidate_eval import coming_reference

    for gait, command in (("bound", Command(vx=2.5)), ("trot", Command(vx=1.0, yaw_rate=0.75))):
        loop = ClosedLoop(gait, seed=1, command=command)
        while loop.ticks < int(3.0 / loop.leg_dt_s) or not loop.at_mpc_step:
            loop.tick()
        loop.fall_check()
        reference = loop.controller.reference
        assert abs(reference.pitch_trim if gait == "bound" else reference.roll_trim) > 0.005
        horizon = loop.config.mpc.horizon_steps
        expected, _, _ = coming_reference(loop.controller, horizon)
        seen = []
        loop.controller.problem_hook = lambda x0, x_ref, feet, plan, seen=seen: seen.append(x_ref.copy())
        loop.tick()
        assert len(seen) == 1
        np.testing.assert_array_equal(seen[0], expected)
