"""Learning curves from runs' validation.json: the seed mean, its band, the time to the reference
(argmin, or the speed schedule on GaitChoice), the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from baselines.analysis.learning_curves import curve_summary, oracle_mean, read_curve, zoom_limits
from gait_env.cli import main

SEEDS = [20_000_000, 20_000_001]


def fake_run(
    root: Path, name: str, means: list[float], argmin: float, seeds=SEEDS, reference: str | None = None
) -> Path:
    """A run dir whose curve reaches ``argmin`` (the reference's mean return); ``reference`` None: a
    file of before the GaitChoice envs, naming no reference (argmin's)."""
    run = root / name
    run.mkdir(parents=True)
    points = [
        {"decisions": 1000 * i, "train_wall_s": 10.0 * i, "wall_s": 11.0 * i, "mean_return": m}
        for i, m in enumerate(means)
    ]
    first = next((p for p in points if p["mean_return"] >= argmin), None)
    ref = reference or "argmin"
    curve = {
        "seeds": seeds,
        ref: {"mean_return": argmin},
        "points": points,
        "best": max(points, key=lambda p: p["mean_return"]),
        f"first_at_{ref}": first,
    }
    if reference is not None:
        curve["reference"] = reference
    (run / "validation.json").write_text(json.dumps(curve))
    (run / "summary.json").write_text(json.dumps({"seed": int(name[-1]), "wall_s": 30.0}))
    return run


def test_seed_mean_band_and_time_to_argmin(tmp_path: Path):
    runs = [
        fake_run(tmp_path, "s0", [-140, -130, -120], -125),
        fake_run(tmp_path, "s1", [-150, -126, -110], -125),
    ]
    summary = curve_summary({"ppo": [read_curve(r) for r in runs]})["ppo"]
    np.testing.assert_allclose(summary["mean_return"], [-145, -128, -115])
    assert all(
        lo <= m <= hi
        for lo, m, hi in zip(summary["ci_low"], summary["mean_return"], summary["ci_high"], strict=True)
    )
    assert summary["ci_low"][1] >= -130 and summary["ci_high"][1] <= -126  # within the seeds' range
    assert [r["first_at_argmin"]["decisions"] for r in summary["runs"]] == [2000, 2000]


def test_runs_validated_at_other_decisions_are_not_averaged(tmp_path: Path):
    import pytest

    from gait_env.errors import UsageError

    runs = [read_curve(fake_run(tmp_path, "s0", [-140, -130, -120], -125))]
    other = fake_run(tmp_path, "s1", [-150, -126, -110], -125)
    curve = json.loads((other / "validation.json").read_text())
    curve["points"][1]["decisions"] = 1500  # validated every 1500 decisions, not 1000
    (other / "validation.json").write_text(json.dumps(curve))
    with pytest.raises(UsageError, match=r"learner 'ppo': .*s1 was validated at other decisions than .*s0"):
        curve_summary({"ppo": [*runs, read_curve(other)]})
    shorter = read_curve(fake_run(tmp_path, "s2", [-150, -126], -125))  # stopped early: the mean ends with it
    assert curve_summary({"ppo": [*runs, shorter]})["ppo"]["decisions"] == [0, 1000]


def test_oracle_line_needs_every_episode():
    evaluation = {"policies": {"oracle": {"episodes": [{"seed": SEEDS[0], "return": -100.0}]}}}
    assert oracle_mean(evaluation, SEEDS) is None
    evaluation["policies"]["oracle"]["episodes"].append({"seed": SEEDS[1], "return": -110.0})
    assert oracle_mean(evaluation, SEEDS) == -105.0


def test_cli_writes_figure_and_refuses_mixed_episodes(tmp_path: Path, capsys):
    a = fake_run(tmp_path, "a0", [-140, -120], -125)
    b = fake_run(tmp_path, "b1", [-140, -120], -125, seeds=[1, 2])
    out = tmp_path / "curves"
    assert main(["curves", "--runs", f"ppo={a}", "--out", str(out)]) == 0
    assert (out / "curves.png").stat().st_size > 0 and json.loads((out / "curves.json").read_text())[
        "learners"
    ]
    bad = tmp_path / "bad"
    assert main(["curves", "--runs", f"ppo={a};dqn={b}", "--out", str(bad)]) == 2
    assert "different episodes" in capsys.readouterr().err and not bad.exists()


def test_a_gaitchoice_curve_is_measured_against_the_speed_schedule(tmp_path: Path, capsys):
    run = fake_run(tmp_path, "c0", [-90, -60], -67, reference="speed")
    summary = curve_summary({"ppo": [read_curve(run)]})["ppo"]
    assert summary["reference"] == "speed" and summary["speed_mean_return"] == -67
    assert summary["runs"][0]["first_at_speed"]["decisions"] == 1000
    out = tmp_path / "curves"
    assert main(["curves", "--runs", f"ppo={run}", "--out", str(out)]) == 0
    assert "speed's validation return reached at 1000 decisions" in capsys.readouterr().out
    # Runs measured against different references do not share a figure.
    old = fake_run(tmp_path, "t0", [-140, -120], -125)
    bad = tmp_path / "bad"
    assert main(["curves", "--runs", f"ppo={old};choice={run}", "--out", str(bad)]) == 2
    assert "different references" in capsys.readouterr().err and not bad.exists()


def test_the_zoomed_panel_frames_the_reference_and_the_oracle():
    # A gap of 8 between argmin (-126) and the oracle (-118): from -126 - 16 to -118 + 4.
    assert zoom_limits(-126.0, -118.0, [[-300.0, -125.0, -121.0]]) == (-142.0, -114.0)
    # A learner above the oracle raises the top; without an oracle the scale is 5% of the reference.
    assert zoom_limits(-100.0, None, [[-300.0, -90.0]]) == (-110.0, -87.5)
