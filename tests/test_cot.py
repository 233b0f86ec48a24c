"""``gait-env cot``: the quick sweep's outputs, the Joule estimate by hand, the crossover finder on
a made-up table, the falls per point, and bad input refused before anything is written."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gait_env.cli import main
from gait_env.errors import ConfigError
from gait_env.sim.robot import MiniCheetah
from gait_env.studies.cost_of_transport import (
    GEAR_RATIOS,
    CotConfig,
    aggregate,
    find_crossovers,
    joule_power_w,
    least_gaits,
    load_cot_config,
    motor_currents_a,
    run_with_joule,
)
from gait_env.studies.gait_run import RunSpec, run_gait

# The published constants, typed here again on purpose: the module's must equal them.
KT, R, I_FACTOR = 0.05, 0.173, 1.5
HAND_GEARS = (6.0, 6.0, 9.33)


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("gait-env: error: ")
    return err


def test_the_packaged_yaml_is_the_code_defaults() -> None:
    config = load_cot_config()
    assert config == CotConfig()
    assert config.gaits == ("walk", "trot", "pace", "bound", "gallop", "pronk")
    assert len(config.speeds_m_s) == 14 and min(config.speeds_m_s) == 0.25 and max(config.speeds_m_s) == 3.5
    assert (config.starts, config.duration_s, config.yaw_rate_rad_s) == (3, 8.0, 0.0)


def test_the_gears_agree_with_the_mjcf_torque_limits() -> None:
    # ctrlrange = 3 N m at the motor times the gear (18, 18, 28: 9.33 x 3 is 27.99).
    limits = MiniCheetah().torque_limits()
    assert GEAR_RATIOS == HAND_GEARS
    np.testing.assert_allclose(limits / 3.0, np.tile(HAND_GEARS, (4, 1)), atol=0.01)


def test_joule_losses_by_hand() -> None:
    tau = np.zeros((4, 3))
    tau[0] = (1.0, -2.0, 4.0)  # FR: ab/ad, hip, knee
    tau[3, 2] = -9.33 * 0.075  # HL knee: exactly 1 A
    currents = motor_currents_a(tau)
    assert currents[0, 0] == pytest.approx(1.0 / 6.0 / (I_FACTOR * KT))
    assert currents[3, 2] == pytest.approx(-1.0)
    hand = (
        (1.0 / (6.0 * 0.075)) ** 2 * R
        + (2.0 / (6.0 * 0.075)) ** 2 * R
        + (4.0 / (9.33 * 0.075)) ** 2 * R
        + 1.0**2 * R
    )
    assert joule_power_w(tau) == pytest.approx(hand, rel=1e-12)
    assert joule_power_w(tau.reshape(-1)) == pytest.approx(hand, rel=1e-12)


@pytest.mark.parametrize("speed", [0.0, 1.5])
def test_the_electrical_estimate_on_a_known_torque_and_velocity(speed: float) -> None:
    """The two terms the sweep adds per tick, read from MuJoCo as the sweep reads them: at zero
    joint speed the positive work is 0 and all that is left is the Joule term; at a known speed
    the work is sum max(tau qdot, 0)."""
    robot = MiniCheetah()
    robot.reset_home()
    tau = np.array([[2.0, -5.0, 10.0], [-3.0, 6.0, -12.0], [1.0, 0.5, 20.0], [0.0, -18.0, 28.0]])
    qdot = speed * np.array([[1.0, 1.0, -1.0], [1.0, -1.0, 1.0], [0.0, 2.0, 1.0], [1.0, 1.0, 1.0]])
    qpos, qvel = robot.get_state()
    qvel[6:] = qdot.reshape(-1)
    robot.set_state(qpos, qvel)
    robot.apply_leg_torques(tau)
    mujoco.mj_forward(robot.model, robot.data)
    np.testing.assert_array_equal(robot.data.actuator_force, tau.reshape(-1))
    gears = np.tile(HAND_GEARS, (4, 1))
    joule_by_hand = float(np.sum((tau / gears / (I_FACTOR * KT)) ** 2 * R))
    work_by_hand = float(np.sum(np.maximum(tau * qdot, 0.0)))
    electrical = robot.positive_joint_power_w() + joule_power_w(robot.data.actuator_force)
    if speed == 0.0:
        assert robot.positive_joint_power_w() == 0.0
        assert electrical == pytest.approx(joule_by_hand, rel=1e-12)
    else:
        assert work_by_hand > 0
        assert electrical == pytest.approx(work_by_hand + joule_by_hand, rel=1e-12)


def test_the_sweeps_run_is_run_closed_loops_run() -> None:
    """The sweep's own loop (for the per-tick torques) gives run_gait's run exactly."""
    spec = RunSpec("trot", (1.0, 0.0, 0.0), 1.5, 2)
    mine, joule_j = run_with_joule(spec)
    theirs = run_gait(spec)
    assert mine.cost_of_transport() == theirs.cost_of_transport()
    assert mine.mean_positive_power_w == theirs.mean_positive_power_w
    assert (mine.fell, mine.sim_time_s, mine.mpc_solves) == (
        theirs.fell,
        theirs.sim_time_s,
        theirs.mpc_solves,
    )
    for name, array in theirs.log.arrays().items():
        np.testing.assert_array_equal(mine.log.arrays()[name], array, err_msg=name)
    assert joule_j > 0


def test_the_crossover_finder_on_a_made_up_table() -> None:
    speeds = [4.0, 1.0, 2.0, 3.0, 5.0]  # any order
    cot = {
        # A rises through B's flat 3 between 2 and 3 m/s: 2 + 1.5 t = 3 at t = 2/3.
        "A": [4.0, 1.0, 2.0, 3.5, None],
        "B": [3.0, 3.0, 3.0, 3.0, None],
        # C counts only at 4 m/s, below B there: the B -> C crossover is the midpoint of 3 and 4.
        "C": [2.0, None, None, None, None],
    }
    in_order = {g: [v[speeds.index(s)] for s in sorted(speeds)] for g, v in cot.items()}
    assert least_gaits(sorted(speeds), in_order) == ["A", "A", "B", "C", None]
    found = find_crossovers(speeds, cot)
    assert [(c["from"], c["to"], c["method"]) for c in found] == [
        ("A", "B", "interpolated"),
        ("B", "C", "midpoint"),
    ]
    assert found[0]["speed_m_s"] == pytest.approx(2.0 + 2.0 / 3.0)
    assert found[0]["bracket_m_s"] == [2.0, 3.0]
    assert found[1]["speed_m_s"] == 3.5
    # A speed where no gait counts is stepped over; one gait everywhere: no crossover.
    assert find_crossovers([1.0, 2.0, 3.0], {"A": [1.0, None, 2.0], "B": [2.0, None, 3.0]}) == []
    gap = find_crossovers([1.0, 2.0, 3.0], {"A": [1.0, None, 3.0], "B": [2.0, None, 2.0]})
    assert [(c["from"], c["to"], c["bracket_m_s"]) for c in gap] == [("A", "B", [1.0, 3.0])]
    assert gap[0]["speed_m_s"] == pytest.approx(2.0)


def _run(fell: bool, cot: float | None, error: float = 0.05) -> dict:
    return {
        "fell": fell,
        "cot_mechanical": None if fell else cot,
        "cot_electrical": None if fell else 2 * cot,
        "mean_speed_m_s": 1.0,
        "mean_abs_vx_error_after_ramp_m_s": error,
        "mean_positive_power_w": 60.0,
        "mean_joule_power_w": 40.0,
    }


def test_falls_are_marked_per_point_not_averaged_in() -> None:
    config = CotConfig()
    held = aggregate([_run(False, 0.4), _run(False, 0.6), _run(False, 0.5)], 1.0, config)
    assert held["status"] == "held" and held["counts"] and held["falls"] == 0
    assert held["mechanical"]["mean"] == pytest.approx(0.5)
    assert held["mechanical"]["std"] == pytest.approx(0.1)
    assert (held["mechanical"]["min"], held["mechanical"]["max"]) == (0.4, 0.6)
    assert held["electrical"]["mean"] == pytest.approx(1.0)
    assert held["joule_share_of_electrical"] == pytest.approx(0.4)
    some = aggregate([_run(False, 0.4), _run(True, 0.0), _run(False, 0.6)], 1.0, config)
    assert some["status"] == "some fell" and some["fall_share"] == pytest.approx(1 / 3)
    assert some["mechanical"]["mean"] == pytest.approx(0.5) and not some["counts"]
    fallen = aggregate([_run(True, 0.0)] * 3, 1.0, config)
    assert fallen["status"] == "fallen" and fallen["mechanical"]["mean"] is None and not fallen["counts"]
    # Off the command (mean |v_x error| 0.5 m/s at 1 m/s, over max(0.1, 0.2 x 1)): shown, not counted.
    slow = aggregate([_run(False, 0.4, error=0.5)], 1.0, config)
    assert slow["status"] == "held" and slow["mechanical"]["mean"] == 0.4 and not slow["counts"]


def test_the_quick_sweep_writes_the_json_and_the_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cot"
    assert main(["cot", "--quick", "--workers", "1", "--no-progress", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "## cost of transport, mechanical" in printed and "## cost of transport, electrical" in printed
    assert (out / "cot.png").stat().st_size > 10_000
    data = json.loads((out / "cot.json").read_text())
    quick = CotConfig().quick
    assert list(data["gaits"]) == list(quick.gaits)
    assert data["settings"]["quick"] and data["settings"]["hip_height_m"] == 0.29
    assert data["settings"]["speeds_m_s"] == list(quick.speeds_m_s)
    assert "i = tau_m / (1.5 KT)" in data["settings"]["electrical"]
    assert set(data["crossovers"]) == {"mechanical", "electrical"}
    for entry in data["gaits"].values():
        assert [p["speed_cmd_m_s"] for p in entry["points"]] == list(quick.speeds_m_s)
        for point in entry["points"]:
            (run,) = point["runs"]
            assert run["seed"] == 1 and not run["fell"]
            assert run["cot_electrical"] > run["cot_mechanical"] > 0
            assert point["aggregate"]["mechanical"]["mean"] == run["cot_mechanical"]
    assert [row["speed_cmd_m_s"] for row in data["least"]] == list(quick.speeds_m_s)
    assert not list(out.glob(".*.tmp"))


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["--gaits", "trot,hop"], ["--gaits", "'hop'"]),
        (["--gaits", "stand"], ["--gaits", "'stand'"]),
        (["--speeds", "0.5,5"], ["--speeds", "speeds_m_s[1]", "5"]),
        (["--speeds", "0.0,1.0"], ["--speeds", "speeds_m_s[0]"]),
        (["--starts", "0"], ["--starts"]),
        (["--duration", "0.5"], ["--duration"]),
        (["--yaw-rate", "9"], ["--yaw-rate", "yaw_rate_rad_s"]),
        (["--yaw-rate", "nan"], ["--yaw-rate", "finite"]),
    ],
)
def test_bad_input_is_one_line_naming_it_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], names: list[str]
) -> None:
    out = tmp_path / "out"
    assert main(["cot", "--quick", *argv, "--out", str(out)]) == 2
    err = one_line_error(capsys)
    for name in names:
        assert name in err, err
    assert not out.exists()


def test_a_bad_yaml_names_the_key_and_the_file(tmp_path: Path) -> None:
    path = tmp_path / "my_cot.yaml"
    path.write_text("speeds_m_s: [0.5, 1.0]\nstart: 3\n")
    with pytest.raises(ConfigError, match=r"my_cot\.yaml.*'start'"):
        load_cot_config(path)
    path.write_text("speeds_m_s: [0.5, 4.5]\n")
    with pytest.raises(ConfigError, match=r"my_cot\.yaml.*speeds_m_s\[1\]"):
        load_cot_config(path)
    path.write_text("gaits: [trot, gallop, hop]\n")
    with pytest.raises(ConfigError, match=r"my_cot\.yaml.*'hop'"):
        load_cot_config(path)
    path.write_text("quick: {gaits: [trot], starts: 0}\n")
    with pytest.raises(ConfigError, match=r"my_cot\.yaml.*quick\.starts"):
        load_cot_config(path)
    assert math.isfinite(CotConfig().speed_error_limit_m_s(3.0))
