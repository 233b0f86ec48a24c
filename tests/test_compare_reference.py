"""``gait-env compare --reference`` and GaitChoice's per-switch rows: known answers on made-up
evaluations."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fake_evaluations import GAITS
from fake_evaluations import episode as _episode
from fake_evaluations import evaluation as _evaluation

from baselines.analysis.choice_decisions import GAIT_KEPT, decisions_of
from baselines.analysis.comparison import combine_evaluations, compare
from baselines.analysis.comparison_report import markdown_report
from gait_env.cli import main

RESAMPLES = 300


# ---- compare --reference --------------------------------------------------------------------------
REF = [-60.0, -70.0, -65.0, -80.0]
# b beats the reference by 2 on every seed; a loses 1 on three seeds and wins 1 on one.
MADE_UP = {
    "argmin": [_episode(s, r - 300.0) for s, r in enumerate(REF)],
    "ref": [_episode(s, r) for s, r in enumerate(REF)],
    "a": [_episode(s, r + (1.0 if s == 2 else -1.0)) for s, r in enumerate(REF)],
    "b": [_episode(s, r + 2.0) for s, r in enumerate(REF)],
}


def test_the_reference_is_what_every_policy_is_paired_with() -> None:
    result = compare(
        combine_evaluations([("e", _evaluation(MADE_UP))]), n_resamples=RESAMPLES, reference="ref"
    )
    assert result["settings"]["reference"] == "ref"
    p = result["policies"]
    assert p["b"]["difference_to_reference"]["mean"] == pytest.approx(2.0)
    assert p["b"]["probability_of_improvement"]["mean"] == 1.0
    assert p["a"]["difference_to_reference"]["mean"] == pytest.approx(-0.5)
    assert p["a"]["probability_of_improvement"]["mean"] == 0.25
    assert p["ref"]["difference_to_reference"]["mean"] == 0.0
    assert p["argmin"]["difference_to_reference"]["mean"] == pytest.approx(-300.0)
    assert "difference_to_argmin" not in p["a"]  # the old key only when argmin is the reference
    report = markdown_report(result)
    assert "Policies against ref on" in report and "| return − ref | P(beats ref) |" in report
    default = compare(combine_evaluations([("e", _evaluation(MADE_UP))]), n_resamples=RESAMPLES)
    assert default["settings"]["reference"] == "argmin"
    assert default["policies"]["ref"]["difference_to_argmin"]["mean"] == pytest.approx(300.0)
    assert (
        default["policies"]["ref"]["difference_to_reference"]
        == default["policies"]["ref"]["difference_to_argmin"]
    )
    no_argmin = {k: v for k, v in MADE_UP.items() if k != "argmin"}
    assert compare(combine_evaluations([("e", _evaluation(no_argmin))]), n_resamples=RESAMPLES, reference="b")


def test_the_command_takes_the_reference_and_refuses_an_unknown_one(tmp_path: Path, capsys) -> None:
    path = tmp_path / "evaluation.json"
    path.write_text(json.dumps(_evaluation(MADE_UP)))
    out = tmp_path / "cmp"
    argv = ["compare", "--evaluations", str(path), "--resamples", "200"]
    assert main([*argv, "--reference", "ref", "--out", str(out)]) == 0
    written = json.loads((out / "comparison.json").read_text())
    assert written["settings"]["reference"] == "ref"
    assert written["policies"]["b"]["difference_to_reference"]["mean"] == pytest.approx(2.0)
    assert (out / "paired_differences.png").stat().st_size > 5000
    capsys.readouterr()
    bad = tmp_path / "bad"
    assert main([*argv, "--reference", "speed", "--out", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "the reference 'speed' is not among the evaluated policies: argmin, ref, a, b" in err
    assert err.count("\n") == 1 and not bad.exists()


# ---- the per-switch rows of GaitChoice ------------------------------------------------------------
def test_gaitchoice_decisions_are_rows_by_the_gait_switched_to() -> None:
    # Actions: keep; switch to gallop (1 + 2); switch to the running gait (gallop: a keep); to trot.
    # Eq. 16's picks: keep (trot), gallop, walk, keep (gallop).
    episode = _episode(
        0,
        -50.0,
        actions=[0, 3, 3, 2],
        predicted_argmin=[0, 3, 1, 0],
        transitions=["trot->trot", "trot->trot", "gallop->gallop", "gallop->gallop"],
        falls=1.0,
    )
    rows = [(d.row, d.takes_argmin) for d in decisions_of(episode, GAITS)]
    assert rows == [(GAIT_KEPT, True), ("to gallop", True), (GAIT_KEPT, False), ("to trot", False)]
    recorded = dict(episode, gaits=["trot", "gallop", "gallop", "trot"])
    assert decisions_of(recorded, GAITS) == decisions_of(episode, GAITS)
    result = compare(
        combine_evaluations([("e", _evaluation({"argmin": [episode], "x": [episode]}))]),
        n_resamples=RESAMPLES,
    )
    switches = result["switches"]
    assert list(switches) == [GAIT_KEPT, "to gallop", "to trot"]
    assert switches[GAIT_KEPT]["policies"]["x"] == {"decisions": 2, "falls": 0, "departs_share": 0.5}
    assert switches["to trot"]["policies"]["x"]["falls"] == 1  # the fall ends the last decision's interval
    assert not any("->" in name for name in switches)
    assert result["policies"]["x"]["picks_argmin"]["share"] == 0.5
    # A GaitTransition record keeps its rows: the switch asked for, eq. 16's candidate by index.
    transition = _episode(
        0, -1.0, actions=[2, 1], predicted_argmin=[2, 0], transitions=["trot->bound", "bound->gallop"]
    )
    assert [(d.row, d.takes_argmin) for d in decisions_of(transition)] == [
        ("trot->bound", True),
        ("bound->gallop", False),
    ]
