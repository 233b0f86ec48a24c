"""The cot selector's packaged schedule (configs/cot_schedule.yaml) against gait-env cot's sweep."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from baselines.selection.cot_schedule import (
    COT_SCHEDULE_FILE,
    CotSchedule,
    load_schedule,
    load_schedules,
    main,
    schedules_from_cot,
    write_schedules,
)
from gait_env.config_loader import PACKAGE_CONFIG_DIR
from gait_env.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]
COT_JSON = REPO / "docs" / "cot" / "cot.json"
needs_sweep = pytest.mark.skipif(not COT_JSON.is_file(), reason="needs docs/cot/cot.json (the checkout)")


def test_the_schedule_is_packaged() -> None:
    assert COT_SCHEDULE_FILE.parent == PACKAGE_CONFIG_DIR and COT_SCHEDULE_FILE.is_file()


@needs_sweep
def test_the_packaged_schedule_is_what_docs_cot_gives() -> None:
    """Regenerate with: python -m baselines.selection.cot_schedule docs/cot/cot.json"""
    packaged = load_schedules()
    assert packaged.source == "docs/cot/cot.json"
    from_sweep = schedules_from_cot(COT_JSON)
    assert (packaged.mechanical, packaged.electrical) == (from_sweep.mechanical, from_sweep.electrical)
    data = json.loads(COT_JSON.read_text())
    assert packaged.sweep_commit == data["settings"]["commit"]
    for measure in ("mechanical", "electrical"):
        crossings = data["crossovers"][measure]
        schedule = getattr(packaged, measure)
        assert schedule.switch_speeds_m_s == tuple(c["speed_m_s"] for c in crossings)  # exact
        assert schedule.gaits[1:] == tuple(c["to"] for c in crossings)
        assert load_schedule(COT_JSON, measure) == schedule  # the selector's JSON path agrees


def _sweep(tmp_path: Path, crossings: list[dict]) -> Path:
    data = {
        "settings": {"commit": "abc"},
        "least": [{"mechanical": {"gait": "walk"}, "electrical": None}, {"mechanical": {"gait": "trot"}}],
        "crossovers": {"mechanical": crossings, "electrical": []},
    }
    data["least"][1]["electrical"] = {"gait": "trot"}
    path = tmp_path / "cot.json"
    path.write_text(json.dumps(data))
    return path


def test_a_made_up_sweep_round_trips(tmp_path: Path) -> None:
    path = _sweep(tmp_path, [{"from": "walk", "to": "trot", "speed_m_s": 0.61}])
    out = tmp_path / "schedule.yaml"
    assert main([str(path), "--out", str(out)]) == 0
    written = load_schedules(out)
    assert written.mechanical == CotSchedule(("walk", "trot"), (0.61,))
    assert written.electrical == CotSchedule(("trot",), ())  # the first row without one is skipped
    assert written.sweep_commit == "abc" and load_schedule(out, "mechanical") == written.mechanical


def test_a_bad_sweep_is_an_error_naming_it(tmp_path: Path) -> None:
    path = _sweep(tmp_path, [{"from": "pace", "to": "trot", "speed_m_s": 0.61}])
    with pytest.raises(ConfigError, match="do not chain"):
        write_schedules(path, tmp_path / "x.yaml")
    assert main([str(tmp_path / "none.json"), "--out", str(tmp_path / "x.yaml")]) == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text("source: a\nsweep_commit: b\nmechanical: {gaits: [trot], switch_speeds_m_s: [1.0]}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml.*one more gait"):
        load_schedules(bad)
    with pytest.raises(ConfigError, match="unknown energy measure"):
        load_schedule(None, "thermal")
