"""``gait-env envelope``: the grid, the outputs, worker-independence, bad input; the full envelope (slow)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gait_env.cli import main
from gait_env.core.planning.reference import Command
from gait_env.errors import ConfigError
from gait_env.studies.envelope import METRICS, GaitGrid, load_envelope_config, run_envelope
from gait_env.studies.gait_run import RunSpec, run_gait

# Two gaits, a lateral axis for one of them; --quick keeps every value (ends and nearest zero).
TINY_ENVELOPE = """
seeds: 5
duration_s: 10.0
quick: {seeds: 2, duration_s: 1.5}
gaits:
  trot: {vx_m_s: [0.5], vy_m_s: [0.2, 0.0], yaw_rate_rad_s: [0.5]}
  pace: {vx_m_s: [0.5], yaw_rate_rad_s: [0.0]}
"""
RUN_KEYS = {
    "gait",
    "vx_m_s",
    "vy_m_s",
    "yaw_rate_rad_s",
    "seed",
    "fell",
    "fall_reason",
    "fall_time_s",
    *METRICS,
}


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("gait-env: error: ")
    return err


def test_packaged_envelope_is_the_acceptance_grid() -> None:
    config = load_envelope_config()
    assert config.seeds == 5 and config.duration_s == 10.0
    counts = {gait: len(grid.points()) for gait, grid in config.gaits.items()}
    # trot: 7 x 3 x 5, less vx 1.5, 2 and 2.5 m/s at +-1.5 rad/s (over 2 m/s^2) for each vy.
    assert counts == {"trot": 87, "pace": 15, "walk": 20, "bound": 30, "gallop": 25, "pronk": 20}
    trot = config.gaits["trot"].points()
    assert all(abs(c.vx * c.yaw_rate) <= 2.0 for c in trot)
    assert {(c.vx, c.yaw_rate) for c in trot} >= {(1.0, 1.5), (2.5, 0.75), (-0.5, -1.5)}
    quick = config.quick_version()
    assert quick.gaits["bound"].vx_m_s == (0.5, 3.0) and quick.gaits["trot"].vy_m_s == (-0.4, 0.0, 0.4)


def test_grid_points_are_sorted_and_checked() -> None:
    grid = GaitGrid(vx_m_s=(1.0, 0.0), yaw_rate_rad_s=(1.0, -1.0), max_centripetal_m_s2=0.5)
    assert [(c.vx, c.yaw_rate) for c in grid.points()] == [(0.0, -1.0), (0.0, 1.0)]
    for bad, named in [
        ({"vx_m_s": (9.0,)}, "vx_m_s[0]"),
        ({"vx_m_s": ()}, "vx_m_s"),
        ({"vx_m_s": (0.5, 0.5)}, "repeated"),
        ({"yaw_rate_rad_s": (math.nan,)}, "yaw_rate_rad_s[0]"),
        ({"vx_m_s": (2.0,), "max_centripetal_m_s2": 0.1}, "no point"),
    ]:
        with pytest.raises(ConfigError, match=named.replace("[", r"\[")):
            GaitGrid(**{"vx_m_s": (0.5,), "yaw_rate_rad_s": (1.0,), **bad})


def _assert_close(got: dict, expected: dict) -> None:
    """Equal keys; numbers to 1e-12 relative, anything else (None, booleans) exactly.

    pytest.approx refuses None inside a mapping in newer pytest releases, so compare per key.
    """
    assert got.keys() == expected.keys()
    for key, value in expected.items():
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
        else:
            assert got[key] == value, key


def _recomputed(runs: list[dict[str, Any]]) -> dict[str, Any]:
    fell = [r for r in runs if r["fell"]]
    out: dict[str, Any] = {
        "runs": len(runs),
        "falls": len(fell),
        "mean_fall_time_s": sum(r["fall_time_s"] for r in fell) / len(fell) if fell else None,
    }
    for name in METRICS:
        values = [r[name] for r in runs if r[name] is not None]
        out[name] = sum(values) / len(values) if values else None
    return out


def _without_timing(data: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in data.items() if k != "timing"}


def test_quick_envelope_outputs_aggregates_and_worker_independence(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY_ENVELOPE)
    argv = ["envelope", "--quick", "--config", str(config), "--no-progress"]
    assert main([*argv, "--workers", "2", "--out", str(tmp_path / "two")]) == 0
    printed = capsys.readouterr().out
    assert "## trot: 0 falls in 4 runs" in printed and "## pace:" in printed
    assert printed.strip().splitlines()[-1].startswith("total falls: 0 of 6 runs")

    out = tmp_path / "two"
    assert sorted(p.name for p in out.iterdir()) == [
        "envelope.json",
        "envelope_pace.png",
        "envelope_trot.png",
    ]
    assert all((out / f"envelope_{g}.png").read_bytes()[:4] == b"\x89PNG" for g in ("trot", "pace"))
    data = json.loads((out / "envelope.json").read_text())
    assert data.keys() == {"settings", "gaits", "total", "timing"}
    settings = data["settings"]
    assert settings["seeds"] == [1, 2] and settings["duration_s"] == 1.5 and settings["quick"] is True
    assert data["timing"]["workers"] == 2 and data["timing"]["wall_time_s"] > 0
    assert list(data["gaits"]) == ["trot", "pace"]
    trot = data["gaits"]["trot"]["points"]
    # Sorted by lateral speed (then yaw rate, then forward speed).
    assert [(p["vy_m_s"], p["yaw_rate_rad_s"]) for p in trot] == [(0, 0.5), (0.2, 0.5)]
    assert len(data["gaits"]["pace"]["points"]) == 1
    all_runs = []
    for gait, entry in data["gaits"].items():
        for point in entry["points"]:
            runs = point["runs"]
            assert [r["seed"] for r in runs] == [1, 2]
            for r in runs:
                assert RUN_KEYS <= r.keys()
                assert r["gait"] == gait
                assert (r["vx_m_s"], r["vy_m_s"], r["yaw_rate_rad_s"]) == (
                    point["vx_m_s"],
                    point["vy_m_s"],
                    point["yaw_rate_rad_s"],
                )
            _assert_close(point["aggregate"], _recomputed(runs))
            all_runs += runs
        assert entry["runs"] == 2 * len(entry["points"])
        assert entry["falls"] == sum(p["aggregate"]["falls"] for p in entry["points"])
    assert data["total"] == {"runs": 6, "falls": 0, "points": 3, "points_with_falls": 0}

    # One run recomputed by hand: the envelope's |vx error| is the run summary's speed error.
    spec = RunSpec("trot", (0.5, 0.0, 0.5), 1.5, seed=2)
    summary = run_gait(spec).summary()
    record = trot[0]["runs"][1]
    assert record["mean_abs_vx_error_m_s"] == pytest.approx(summary["mean_speed_error"], rel=1e-12)

    # One worker (in this process) gives the same results as two (spawned).
    assert main([*argv, "--workers", "1", "--out", str(tmp_path / "one")]) == 0
    one = json.loads((tmp_path / "one" / "envelope.json").read_text())
    assert _without_timing(one) == _without_timing(data)


@pytest.mark.parametrize(
    ("extra", "yaml_text", "named"),
    [
        (["--gaits", "moonwalk"], None, "moonwalk"),
        (["--gaits", "stand"], None, "stand"),
        (["--gaits", ","], None, "--gaits"),
        (["--seeds", "0"], None, "--seeds"),
        (["--seeds", "100000"], None, "--seeds"),
        (["--duration", "nan"], None, "--duration"),
        (["--duration", "inf"], None, "--duration"),
        (["--duration", "0.5"], None, "--duration"),
        (["--duration", "1e6"], None, "--duration"),
        (["--workers", "0"], None, "--workers"),
        (["--config", "missing.yaml"], None, "missing.yaml"),
        ([], "seed: 3\ngaits: {pace: {vx_m_s: [0.5], yaw_rate_rad_s: [0.0]}}", "'seed'"),
        ([], "seeds: 0\ngaits: {pace: {vx_m_s: [0.5], yaw_rate_rad_s: [0.0]}}", "seeds"),
        ([], "gaits: {pace: {vx_m_s: [0.5], yaw_rate_rad_s: [0.0], speed: 1}}", "'speed'"),
        ([], "gaits: {pace: {vx_m_s: [9.0], yaw_rate_rad_s: [0.0]}}", "gaits.pace: vx_m_s[0]"),
        ([], "gaits: {pace: {vx_m_s: [.nan], yaw_rate_rad_s: [0.0]}}", "vx_m_s"),
        ([], "gaits: {moonwalk: {vx_m_s: [0.5], yaw_rate_rad_s: [0.0]}}", "moonwalk"),
        ([], "gaits: {}", "gaits"),
        ([], "quick: {seeds: -1}\ngaits: {pace: {vx_m_s: [0.5], yaw_rate_rad_s: [0.0]}}", "seeds"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    yaml_text: str | None,
    named: str,
) -> None:
    if yaml_text is not None:
        (tmp_path / "bad.yaml").write_text(yaml_text)
        extra = [*extra, "--config", str(tmp_path / "bad.yaml")]
    out = tmp_path / "out"
    assert main(["envelope", *extra, "--no-progress", "--out", str(out)]) == 2
    assert named in one_line_error(capsys)
    assert not out.exists()


def test_out_that_is_a_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "taken"
    out.write_text("keep me")
    assert main(["envelope", "--quick", "--gaits", "pace", "--out", str(out)]) == 2
    assert "not a directory" in one_line_error(capsys)
    assert out.read_text() == "keep me"


def test_the_quick_envelope_holds_without_a_fall(tmp_path: Path) -> None:
    """``gait-env envelope --quick`` on the packaged grid (each axis's ends and the value nearest
    0, 2 starts of 2 s: 102 runs, about half a minute on 2 cores) in the default run: no fall."""
    out = tmp_path / "envelope"
    assert main(["envelope", "--quick", "--workers", "2", "--no-progress", "--out", str(out)]) == 0
    data = json.loads((out / "envelope.json").read_text())
    assert data["total"]["runs"] > 100
    assert data["total"]["falls"] == 0, data["total"]


@pytest.mark.slow
def test_full_envelope_holds_without_a_fall() -> None:
    """The acceptance envelope of issue 9: every gait over its grid, 5 starts of 10 s, no fall."""
    data = run_envelope(load_envelope_config(), workers=os.cpu_count() or 1)
    falling = [
        f"{gait} vx {p['vx_m_s']:g} vy {p['vy_m_s']:g} wz {p['yaw_rate_rad_s']:g}: "
        f"{p['aggregate']['falls']} of {p['aggregate']['runs']}"
        for gait, entry in data["gaits"].items()
        for p in entry["points"]
        if p["aggregate"]["falls"]
    ]
    assert data["total"]["falls"] == 0, f"{data['total']['falls']} falls at:\n" + "\n".join(falling)


@pytest.mark.parametrize("lag_s", [0.0, 0.5])
def test_the_speed_error_after_the_ramp_leaves_out_the_start_from_standstill(lag_s: float) -> None:
    """A known answer: a run that ramps at the reference's 2 m/s^2, ``lag_s`` late, to 2.95 m/s
    under a 3 m/s command and holds there. From the settle time on the error holds the ramp;
    from the time the ramp can reach the command (3 / 2 s) it is the held 0.05 m/s only if the
    run followed the ramp, and the lag counts if it did not."""
    from types import SimpleNamespace

    from gait_env.studies.envelope import run_metrics

    time_s = np.arange(0.0, 10.0, 0.01)
    n = time_s.size
    vel = np.zeros((n, 3))
    vel[:, 0] = np.clip(2.0 * (time_s - lag_s), 0.0, 2.95)
    log = SimpleNamespace(
        time_s=time_s, lin_vel_body=vel, rpy=np.zeros((n, 3)), ang_vel_world=np.zeros((n, 3))
    )
    result = SimpleNamespace(
        log=log,
        spec=SimpleNamespace(command=Command(3.0, 0.0, 0.0)),
        settled=lambda: time_s >= 1.0,
        fell=False,
        fall_reason=None,
        sim_time_s=10.0,
        mpc_failures=0,
    )
    metrics = run_metrics(result)
    if lag_s == 0.0:
        assert metrics["mean_abs_vx_error_after_ramp_m_s"] == pytest.approx(0.05, abs=1e-12)
    else:
        # From 1.5 s: the lagging ramp's error falls from 1 to 0.05 m/s by 1.975 s, then 0.05:
        # (0.249375 + 0.05 x 8.025) / 8.5 m/s, plus the 0.01 s samples' bias on the falling part
        # (0.005 s x 2 m/s^2 x 0.475 s / 8.5 s).
        expected = (0.650625 + 0.005 * 2.0 * 0.475) / 8.5
        assert metrics["mean_abs_vx_error_after_ramp_m_s"] == pytest.approx(expected, abs=2e-5)
    settled = time_s >= 1.0
    expected = np.mean(np.abs(vel[settled, 0] - 3.0))
    assert metrics["mean_abs_vx_error_m_s"] == pytest.approx(expected, rel=1e-12)
    assert metrics["mean_abs_vx_error_m_s"] > 0.07  # the ramp from 1 s to 1.5 s counts there (0.0756)
