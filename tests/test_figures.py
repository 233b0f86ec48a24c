"""``gait-env figures --quick`` writes every figure, its numbers and the report, honestly."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gait_env.cli import main
from gait_env.studies.figures import make_figures
from gait_env.studies.figures_report import FIGURE_IDS, build_report

CLAIMS = (
    "keeps the stance feet on the ground",
    "Tracking error grows with the gait period",
    "Bound tracks height worse than trot",
    "half-period horizon removes the time spike",
    "predicted-cheapest candidate also does best",
)


@pytest.fixture(scope="module")
def quick_figures(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("figures")
    assert main(["figures", "--quick", "--out", str(out)]) == 0
    return out


def test_every_figure_and_its_numbers_are_written(quick_figures: Path) -> None:
    for n in FIGURE_IDS:
        png, data = quick_figures / f"fig{n}.png", quick_figures / f"fig{n}.json"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert isinstance(json.loads(data.read_text()), dict)
    assert not list(quick_figures.glob(".*tmp"))  # nothing half-written left behind


def test_report_states_every_claim_and_every_fall(quick_figures: Path) -> None:
    report = (quick_figures / "REPORT.md").read_text()
    for claim in CLAIMS:
        assert claim in report
    for n in FIGURE_IDS:
        assert f"(fig{n}.png)" in report
    fig3 = json.loads((quick_figures / "fig3.json").read_text())
    for gait in ("trot", "bound"):
        row = next(line for line in report.splitlines() if line.startswith(f"| {gait} alone |"))
        assert ("**fell**" in row) == fig3[gait]["fell"]
    fig4 = json.loads((quick_figures / "fig4.json").read_text())
    for key, name in (("lowest_cost", "cheapest"), ("highest_cost", "costliest")):
        row = next(line for line in report.splitlines() if line.startswith(f"| trot to gallop, {name} |"))
        assert ("**fell**" in row) == fig4[key]["fell"]


def test_figure_data_uses_leg_names_and_seconds(quick_figures: Path) -> None:
    fig1 = json.loads((quick_figures / "fig1.json").read_text())
    assert fig1["legs"] == ["FR", "FL", "HR", "HL"]
    times = fig1["time_s"]
    assert times == sorted(times) and 0.0 < times[1] - times[0] < 0.1  # seconds, not step indices
    fig7 = json.loads((quick_figures / "fig7.json").read_text())
    assert len(fig7["runs"]) >= 3
    fig10, fig11 = (json.loads((quick_figures / f"fig{n}.json").read_text()) for n in (10, 11))
    assert fig10["eval_horizon_steps"] == 2 * fig11["eval_horizon_steps"]
    assert fig10["candidates"] >= 10


def test_a_subset_without_the_report(tmp_path: Path) -> None:
    data = make_figures(tmp_path, quick=True, only=(6,))
    assert set(data) == {6}
    assert (tmp_path / "fig6.png").exists() and not (tmp_path / "REPORT.md").exists()
    assert len(data[6]["candidates"]) == 10


def test_report_says_a_fall_is_a_fall() -> None:
    """A transition that fell must be called a fall in the report, whatever its cost."""
    rec = {
        "chosen_phase": 0.5,
        "stance_legs_kept": 2,
        "stance_legs_before": 2,
        "flight_planned_s": 0.0,
        "flight_measured_s": 0.0,
        "fell": True,
        "fall_time_s": 3.0,
        "fall_reason": "tilt",
        "realized_cost": None,
        "eval_ms": 5.0,
    }
    ok = {**rec, "fell": False, "realized_cost": 10.0}
    tracking = {"fell": False, "simulated_s": 2.0, "height_err_rms_m": 0.01}
    timing = {"step_ms_at_switch": 5.0, "candidates": 10, "eval_horizon_steps": 10, "step_ms_median": 0.8}
    data = {
        3: {"trot": tracking, "bound": {**tracking, "fell": True}},
        4: {"lowest_cost": rec, "highest_cost": ok},
        7: {
            "runs": [
                {"period_s": p, "pos_err_rms_m": e, "fell": False}
                for p, e in ((0.2, 0.01), (0.3, 0.02), (0.4, 0.03))
            ]
        },
        8: ok,
        10: timing,
        11: {**timing, "eval_horizon_steps": 5, "step_ms_at_switch": 3.0},
        "bound_worst": ok,
    }
    from gait_env.studies.figures import QUICK

    report = build_report(data, QUICK, quick=True)
    assert "no: the cheapest fell, the costliest did not" in report
    assert "grows monotonically" in report
    assert "| bound alone | **fell**" in report
