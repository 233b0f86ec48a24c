"""``gait-env gaitmap`` (:mod:`baselines.analysis.gait_map`): known shares on a made-up GaitChoice
evaluation, and evaluate's per-decision records of GaitChoice (the commanded speed and the gait;
GaitTransition's records unchanged), which the rebuild from the seeds' command profiles equals."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fake_evaluations import GAITS
from fake_evaluations import episode as _episode
from fake_evaluations import evaluation as _evaluation

from baselines.analysis.gait_map import (
    SPEED_REBUILT,
    SPEED_RECORDED,
    gait_map,
    rebuilt_speeds,
    switching_speeds,
)
from baselines.evaluation.episode_runner import EpisodeResult
from baselines.evaluation.evaluate import evaluate, parse_policies
from baselines.evaluation.evaluation_report import episode_record
from gait_env.cli import main
from gait_env.errors import UsageError


# ---- the gait map ---------------------------------------------------------------------------------
def _mapped() -> dict[str, Any]:
    one = _episode(
        0,
        -1.0,
        actions=[0, 3, 0, 2],
        transitions=["trot->trot", "trot->trot", "gallop->gallop", "gallop->gallop"],
        commanded_speeds_m_s=[0.4, 0.6, 2.1, 2.4],
        gaits=["trot", "gallop", "gallop", "trot"],
    )
    two = _episode(
        1, -1.0, actions=[1], transitions=["trot->trot"], commanded_speeds_m_s=[0.45], gaits=["walk"]
    )
    return _evaluation({"sel": [one, two]})


def test_the_gait_map_counts_each_bins_decisions() -> None:
    result = gait_map(_mapped(), bin_width_m_s=0.5)
    assert result["settings"]["bin_edges_m_s"] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert result["settings"]["speed_source"] == SPEED_RECORDED and result["gaits"] == GAITS
    bins = result["policies"]["sel"]["bins"]
    assert [b["decisions"] for b in bins] == [2, 1, 0, 0, 2]
    assert bins[0]["shares"] == {"walk": 0.5, "trot": 0.5, "gallop": 0.0}
    assert bins[1]["shares"]["gallop"] == 1.0 and bins[4]["shares"] == {
        "walk": 0.0,
        "trot": 0.5,
        "gallop": 0.5,
    }
    assert result["policies"]["sel"]["most_run"] == ["walk", "gallop", None, None, "trot"]
    assert [m["speed_m_s"] for m in result["markers"]["speed schedule"]] == [1.6, 2.3]
    assert result["markers"]["least CoT (mechanical)"][0]["from"] == "trot"
    json.dumps(result, allow_nan=False)


def _bin(low: float, shares: dict[str, float], decisions: int = 10) -> dict[str, Any]:
    return {"low_m_s": low, "high_m_s": low + 0.5, "decisions": decisions, "shares": shares}


def test_switching_speeds_are_where_the_next_gait_overtakes() -> None:
    bins = [
        _bin(0.0, {"trot": 1.0, "gallop": 0.0}),
        _bin(0.5, {"trot": 0.8, "gallop": 0.2}),  # centre 0.75: gallop - trot = -0.6
        _bin(1.0, {"trot": 0.0, "gallop": 0.0}, decisions=0),  # empty: skipped
        _bin(1.5, {"trot": 0.4, "gallop": 0.6}),  # centre 1.75: +0.2
    ]
    (mark,) = switching_speeds(bins, ["trot", "trot", None, "gallop"], hip_height=0.29)
    assert (mark["from"], mark["to"]) == ("trot", "gallop")
    # Linear between 0.75 (-0.6) and 1.75 (+0.2): zero at 0.75 + 1.0 * 0.6 / 0.8 = 1.5 m/s.
    assert mark["speed_m_s"] == pytest.approx(1.5)
    assert mark["froude"] == pytest.approx(1.5**2 / (9.81 * 0.29), rel=1e-3)
    assert switching_speeds(bins[:2], ["trot", "trot"], hip_height=0.29) == []


def test_the_gaitmap_command(tmp_path: Path, capsys) -> None:
    path = tmp_path / "evaluation.json"
    path.write_text(json.dumps(_mapped()))
    out = tmp_path / "maps"
    assert main(["gaitmap", "--evaluation", str(path), "--bin-width", "0.5", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["gait_map.json", "gait_map.md", "gait_map.png"]
    assert "| 0.00-0.50 | walk 50% (2) |" in (out / "gait_map.md").read_text()
    assert (out / "gait_map.png").stat().st_size > 5000
    capsys.readouterr()
    transition = dict(_mapped(), env_id="GaitTransition-v1", env_config={"gaits": GAITS})
    path.write_text(json.dumps(transition))
    for extra, message in (([], "needs a GaitChoice evaluation"), (["--bin-width", "0"], "--bin-width")):
        bad = tmp_path / "bad"
        assert main(["gaitmap", "--evaluation", str(path), *extra, "--out", str(bad)]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and not bad.exists()
    with pytest.raises(UsageError, match="GaitChoice"):
        gait_map(transition)


def test_the_gaitmap_command_merges_evaluations_of_the_same_episodes(tmp_path: Path, capsys) -> None:
    first, second = _mapped(), _mapped()
    second["policies"] = {"other": second["policies"]["sel"]}
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(first))
    b.write_text(json.dumps(second))
    out = tmp_path / "maps"
    assert main(["gaitmap", "--evaluation", f"{a},{b}", "--bin-width", "0.5", "--out", str(out)]) == 0
    merged = json.loads((out / "gait_map.json").read_text())
    assert list(merged["policies"]) == ["sel", "other"]
    assert merged["policies"]["other"]["bins"] == merged["policies"]["sel"]["bins"]
    capsys.readouterr()
    second["env_config"] = dict(second["env_config"], decision_period_s=0.52)
    b.write_text(json.dumps(second))
    bad = tmp_path / "bad"
    assert main(["gaitmap", "--evaluation", f"{a},{b}", "--out", str(bad)]) == 2
    assert "do not compare" in capsys.readouterr().err and not bad.exists()


# ---- what evaluate records ------------------------------------------------------------------------
def test_evaluate_records_gaitchoices_speed_and_gait_and_the_rebuild_agrees() -> None:
    result = evaluate(
        parse_policies("speed,random"),
        "GaitChoice-v1",
        episodes=2,
        seed=7,
        env_kwargs={"episode_s": 2.0},
        progress=False,
    )
    gaits = result["env_config"]["gaits"]
    for entry in result["policies"].values():
        for e in entry["episodes"]:
            n = e["decisions"]
            assert len(e["commanded_speeds_m_s"]) == len(e["gaits"]) == n >= 1
            running = [t.partition("->")[0] for t in e["transitions"]]
            for j, action in enumerate(e["actions"]):
                assert e["gaits"][j] == (running[j] if action == 0 else gaits[action - 1])
            rebuilt = rebuilt_speeds(result, {e["seed"]: n})[e["seed"]]
            np.testing.assert_allclose(rebuilt, e["commanded_speeds_m_s"], rtol=0, atol=1e-9)
    stripped = json.loads(json.dumps(result))
    for entry in stripped["policies"].values():
        for e in entry["episodes"]:
            del e["commanded_speeds_m_s"], e["gaits"]
    assert gait_map(stripped)["settings"]["speed_source"] == SPEED_REBUILT
    assert gait_map(stripped)["policies"] == gait_map(result)["policies"]
    # A GaitTransition episode's record has the keys it had.
    record = episode_record(EpisodeResult(3), 87.4)
    assert "commanded_speeds_m_s" not in record and "gaits" not in record
