"""The closed-loop runner: determinism, standing, trotting, falls, the summary and the figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gait_env.control.closed_loop import fall_reason
from gait_env.core.legs import NUM_LEGS
from gait_env.core.planning.reference import Command
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.errors import ConfigError
from gait_env.plots.plotting import plot_contacts, plot_tracking
from gait_env.sim.robot import MiniCheetah
from gait_env.studies.gait_run import RunSpec, run_gait

SUMMARY_KEYS = {
    "gait", "speed_cmd", "lateral_cmd", "yaw_rate_cmd", "duration_s", "fell", "mean_speed_error",
    "mean_height_m", "nominal_height_m", "max_tilt_deg", "mpc_solve_ms", "mpc_build_ms", "mpc_qp_ms",
    "mpc_failures", "mpc_solves", "real_time_factor", "cost_of_transport", "seed", "solver",
}  # fmt: skip
# Logs that depend on the wall clock, not on the simulation.
TIMING_KEYS = {"mpc_solve_ms", "mpc_build_ms", "mpc_qp_ms", "real_time_factor", "wall_time_s"}


@pytest.fixture(scope="module")
def trot_run():
    """A 3 s trot at 0.5 m/s from a perturbed start (shared by several tests)."""
    return run_gait(RunSpec("trot", Command(0.5), 3.0, seed=3))


def test_spec_accepts_a_tuple_command() -> None:
    assert RunSpec("trot", (0.5, 0.1, 0.2), 1.0).command == Command(0.5, 0.1, 0.2)


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"gait": "skip"}, "skip"),
        ({"duration_s": -1.0}, "duration_s"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": 4000.0}, "duration_s"),
        ({"command": Command(5.0)}, "5.0"),
        ({"command": Command(0.0, -2.5)}, "-2.5"),
        ({"command": Command(0.0, 0.0, 4.5)}, "yaw_rate"),
        ({"seed": -1}, "seed"),
    ],
)
def test_spec_rejects_bad_values(kwargs: dict, named: str) -> None:
    args = {"gait": "trot", "command": Command(0.5), "duration_s": 1.0, "seed": 0} | kwargs
    with pytest.raises(ConfigError, match=named):
        RunSpec(**args)


def test_logs_have_documented_shapes() -> None:
    result = run_gait(RunSpec("trot", Command(0.5), 0.5))
    log = result.log
    n = len(log)
    assert n == result.mpc_solves == 20  # one row per MPC step: ceil(0.5 s / 0.026 s)
    for name, values in log.arrays().items():
        expected = {"time_s": (n,), "contacts_planned": (n, NUM_LEGS), "contacts_actual": (n, NUM_LEGS)}
        expected["stance_forces"] = (n, NUM_LEGS, 3)
        assert values.shape == expected.get(name, (n, 3)), name
    assert np.all(np.diff(log.time_s) > 0)
    # Swing feet get no force; the trot has two feet in stance (or four at a mode change).
    assert np.all(log.stance_forces[~log.contacts_planned] == 0.0)
    assert np.all(log.stance_forces[..., 2][log.contacts_planned] >= 0.0)


def test_same_seed_same_logs_different_seed_different() -> None:
    spec = RunSpec("trot", Command(0.5), 0.6, seed=7)
    a, b = run_gait(spec), run_gait(spec)
    c = run_gait(RunSpec("trot", Command(0.5), 0.6, seed=8))
    for name, values in a.log.arrays().items():
        np.testing.assert_array_equal(values, b.log.arrays()[name], err_msg=name)
    sa, sb = a.summary(), b.summary()
    assert {k: v for k, v in sa.items() if k not in TIMING_KEYS} == {
        k: v for k, v in sb.items() if k not in TIMING_KEYS
    }
    assert not np.array_equal(a.log.pos, c.log.pos)
    assert not np.array_equal(a.log.rpy, c.log.rpy)


def test_seed_zero_starts_exactly_at_home() -> None:
    robot = MiniCheetah()
    robot.reset_home()
    log = run_gait(RunSpec("stand", Command(), 0.1, seed=0)).log
    np.testing.assert_array_equal(log.pos[0], robot.base_pos_world())
    np.testing.assert_array_equal(log.lin_vel_world[0], np.zeros(3))
    perturbed = run_gait(RunSpec("stand", Command(), 0.1, seed=1)).log
    assert 0.0 < np.abs(perturbed.lin_vel_world[0]).max() <= 0.05


def test_standing_holds_height_and_carries_the_weight() -> None:
    result = run_gait(RunSpec("stand", Command(), 2.0))
    log, nominal = result.log, result.nominal_height_m
    assert not result.fell
    assert np.abs(log.pos[:, 2] - nominal).max() < 0.01
    assert log.contacts_planned.all() and log.contacts_actual[log.time_s > 0.5].all()
    # Physical invariant: at rest the planned vertical forces sum to the weight.
    weight_n = result.mass_kg * GRAVITY_M_S2
    total_fz = log.stance_forces[:, :, 2].sum(axis=1)[log.time_s > 0.5]
    np.testing.assert_allclose(total_fz, weight_n, rtol=0.03)
    assert result.summary()["cost_of_transport"] is None  # no forward speed


def test_trot_half_a_metre_per_second(trot_run) -> None:
    summary = trot_run.summary()
    assert not summary["fell"]
    assert summary["mean_speed_error"] < 0.1
    assert abs(summary["mean_height_m"] - summary["nominal_height_m"]) < 0.02
    assert summary["mpc_failures"] == 0
    assert summary["cost_of_transport"] > 0.0
    # The feet touch the ground mostly as planned.
    agree = trot_run.log.contacts_planned == trot_run.log.contacts_actual
    assert agree[trot_run.settled()].mean() > 0.8


def test_summary_has_every_key_and_is_json(trot_run) -> None:
    summary = trot_run.summary()
    assert SUMMARY_KEYS <= summary.keys()
    assert set(summary["mpc_solve_ms"]) == {"median", "p95"}
    assert summary["gait"] == "trot" and summary["speed_cmd"] == 0.5 and summary["seed"] == 3
    assert summary["duration_s"] == pytest.approx(3.0)
    assert json.loads(json.dumps(summary, allow_nan=False)) == summary


def test_fall_detection() -> None:
    robot = MiniCheetah()
    robot.reset_home()
    assert fall_reason(robot) is None
    qpos, qvel = robot.get_state()
    qpos[3:7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]  # rolled 90 deg
    robot.set_state(qpos, qvel)
    assert fall_reason(robot) == "tilt"
    qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    qpos[2] = 0.1
    robot.set_state(qpos, qvel)
    assert fall_reason(robot) == "height"


def test_a_fall_ends_the_run(monkeypatch, tmp_path) -> None:
    import gait_env.control.closed_loop as closed_loop

    def start_on_the_side(robot: MiniCheetah, seed: int) -> None:
        qpos, qvel = robot.get_state()
        qpos[3:7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]
        robot.set_state(qpos, qvel)

    monkeypatch.setattr(closed_loop, "perturb_initial_state", start_on_the_side)
    result = run_gait(RunSpec("trot", Command(0.5), 2.0))
    assert result.fell and result.fall_reason == "tilt"
    assert result.sim_time_s == 0.0 and len(result.log) == 0
    summary = result.summary()
    assert summary["fell"] and summary["mean_speed_error"] is None
    json.dumps(summary, allow_nan=False)
    assert plot_tracking(result, tmp_path / "fallen.png").stat().st_size > 0


def test_figures_are_written(trot_run, tmp_path) -> None:
    import matplotlib.pyplot as plt

    path = plot_tracking(trot_run, tmp_path / "tracking.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    log = trot_run.log
    plot_contacts(
        log.time_s, log.contacts_planned, tmp_path / "gait.png", title="trot", markers=[(1.0, "switch")]
    )
    assert (tmp_path / "gait.png").stat().st_size > 0
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*.tmp"))
    fig, axes = plt.subplots(2, 1)
    ax = plot_contacts(log.time_s, log.contacts_actual, ax=axes[1])
    assert ax is axes[1] and [t.get_text() for t in ax.get_yticklabels()] == ["HL", "HR", "FL", "FR"]
    plt.close(fig)
    with pytest.raises(ValueError, match="contacts"):
        plot_contacts(log.time_s[:-1], log.contacts_planned)


def test_trot_one_metre_per_second_for_ten_seconds() -> None:
    # About 1 s of wall time at 10x real time, so it stays in the default run.
    summary = run_gait(RunSpec("trot", Command(1.0), 10.0, seed=1)).summary()
    assert not summary["fell"]
    assert summary["mean_speed_error"] < 0.1
    assert abs(summary["mean_height_m"] - summary["nominal_height_m"]) < 0.02
    assert summary["mpc_failures"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.5, 1.0, 1.5])
@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_trot_holds_from_perturbed_starts(speed: float, seed: int) -> None:
    summary = run_gait(RunSpec("trot", Command(speed), 10.0, seed=seed)).summary()
    assert not summary["fell"]
    assert summary["mean_speed_error"] < 0.1
    assert abs(summary["mean_height_m"] - summary["nominal_height_m"]) < 0.02


@pytest.mark.parametrize(("gait", "speed"), [("trot", 1.0), ("pronk", 0.5), ("gallop", 2.0)])
def test_fall_check_refresh_steps_as_mj_forward(gait: str, speed: float) -> None:
    """The fall check refreshes the position and velocity stages only: the run steps on the
    same, bit for bit, as with a full mj_forward at every boundary, and the data it reads is
    mj_forward's."""
    from gait_env.control.closed_loop import ClosedLoop

    loops = [ClosedLoop(gait, seed=3, command=Command(speed)) for _ in range(2)]
    partial, full = loops
    for _ in range(round(0.8 / partial.leg_dt_s)):
        if partial.at_mpc_step:
            reason = partial.fall_check()
            full.robot.forward()
            assert reason == fall_reason(full.robot)
            a, b = partial.robot.data, full.robot.data
            for name in ("xpos", "xmat", "site_xpos", "qfrc_bias", "cvel", "cinert"):
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
            assert a.ncon == b.ncon and a.nefc == b.nefc
        for loop in loops:
            loop.tick()
    a, b = partial.robot.data, full.robot.data
    for name in ("qpos", "qvel", "act", "qacc_warmstart", "ctrl"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
