"""``gait-env run``: outputs, and one-line errors (exit 2, nothing written) for bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gait_env.cli import main
from gait_env.config_loader import load, packaged_config
from gait_env.core.controller_config import ControllerConfig

EXAMPLE_CONFIG = packaged_config("controller.yaml")
SUMMARY_KEYS = {
    "gait", "speed_cmd", "lateral_cmd", "yaw_rate_cmd", "duration_s", "fell", "mean_speed_error",
    "mean_height_m", "nominal_height_m", "max_tilt_deg", "mpc_solve_ms", "mpc_build_ms", "mpc_qp_ms",
    "mpc_failures", "mpc_solves", "real_time_factor", "cost_of_transport", "seed", "solver",
}  # fmt: skip


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("gait-env: error: ")
    return err


def test_run_writes_summary_config_and_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "trot"
    argv = ["run", "--gait", "trot", "--speed", "0.5", "--duration", "1.5", "--seed", "2", "--out", str(out)]
    assert main([*argv, "--config", str(EXAMPLE_CONFIG)]) == 0
    printed = capsys.readouterr().out
    assert "trot" in printed and "mean speed" in printed and "FELL" not in printed
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["gait"] == "trot" and summary["speed_cmd"] == 0.5 and summary["seed"] == 2
    assert summary["duration_s"] == pytest.approx(1.5) and summary["fell"] is False
    assert (out / "tracking.png").read_bytes()[:4] == b"\x89PNG"
    resolved = yaml.safe_load((out / "config.yaml").read_text())
    assert resolved["mpc"]["solver"] == summary["solver"] == "daqp"
    assert sorted(p.name for p in out.iterdir()) == ["config.yaml", "summary.json", "tracking.png"]


def test_solver_option_and_no_plot(tmp_path: Path) -> None:
    pytest.importorskip("daqp")
    out = tmp_path / "run"
    argv = ["run", "--gait", "stand", "--speed", "0", "--duration", "0.3", "--solver", "daqp", "--no-plot"]
    assert main([*argv, "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["solver"] == "daqp"
    assert yaml.safe_load((out / "config.yaml").read_text())["mpc"]["solver"] == "daqp"
    assert not (out / "tracking.png").exists()


def test_default_output_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--gait", "stand", "--speed", "0", "--duration", "0.1", "--no-plot"]) == 0
    assert (tmp_path / "runs" / "run_stand_0" / "summary.json").is_file()


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        (["--gait", "moonwalk", "--speed", "0.5"], "moonwalk"),
        (["--gait", "trot", "--speed", "0.5", "--duration", "-1"], "duration"),
        (["--gait", "trot", "--speed", "9"], "9"),
        (["--gait", "trot", "--speed", "0.5", "--seed", "-3"], "seed"),
        (["--gait", "trot", "--speed", "0.5", "--solver", "nosuchsolver"], "nosuchsolver"),
        (["--gait", "trot", "--speed", "0.5", "--config", "missing.yaml"], "missing.yaml"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], named: str
) -> None:
    out = tmp_path / "out"
    assert main(["run", *extra, "--out", str(out)]) == 2
    assert named in one_line_error(capsys)
    assert not out.exists()


@pytest.mark.parametrize(
    ("content", "named"),
    [
        ({"mpc": {"horizon_stepz": 5}}, "horizon_stepz"),
        ({"swing_apex": 0.1}, "swing_apex"),
        ({"mpc": {"mu": -1}}, "mu"),
        ({"legs": {"swing_kp": [1.0, 2.0]}}, "swing_kp"),
    ],
)
def test_bad_config_file_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: dict, named: str
) -> None:
    config = tmp_path / "bad.yaml"
    config.write_text(yaml.safe_dump(content))
    out = tmp_path / "out"
    assert main(["run", "--gait", "trot", "--speed", "0.5", "--config", str(config), "--out", str(out)]) == 2
    err = one_line_error(capsys)
    assert named in err and "bad.yaml" in err
    assert not out.exists()


def test_example_config_sets_the_defaults() -> None:
    # configs/controller.yaml documents the defaults: update it when a default changes.
    raw = yaml.safe_load(EXAMPLE_CONFIG.read_text())
    assert {"mpc", "footstep", "legs"} <= raw.keys()
    assert load(ControllerConfig, EXAMPLE_CONFIG) == ControllerConfig()


def test_python_m_run_help() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "gait_env", "run", "--help"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    for option in (
        "--gait",
        "--speed",
        "--lateral",
        "--yaw-rate",
        "--duration",
        "--seed",
        "--config",
        "--out",
    ):
        assert option in done.stdout
