"""``gait-env switches``: the switch table (issue 9, item 4).

Fast: the rank correlation against known answers, the shipped cases, bad input (exit 2, nothing
written), and ``--quick`` with one and two workers giving the same table. Slow: the full table,
whose argmin phase must fall in no case (the acceptance test of the item).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gait_env.cli import main
from gait_env.envs.env_config import EnvConfig
from gait_env.errors import ConfigError
from gait_env.studies.switch_cases import (
    SWITCHES_FILE,
    SwitchCase,
    check_schedule,
    expand_cases,
    load_switch_config,
    select_cases,
)
from gait_env.studies.switch_run import switch_tick
from gait_env.studies.switch_table import average_ranks, plan_table, spearman, summarize_case, summarize_table

ENV_GAITS = ("trot", "bound", "gallop")
CASE_KEYS = {
    "name", "switch", "switch_step", "from", "to", "speed_from", "speed_to", "yaw_rate", "switch_time_s",
    "fell_before_switch", "predicted_costs", "predicted_status", "predicted_consistent", "argmin_index",
    "argmin_phase", "argmin_run", "argmin_fell", "argmin_realized_cost", "phases_run", "phases_switched",
    "falls", "fall_share", "spearman", "spearman_points", "realized_min", "realized_max", "phases",
}  # fmt: skip
PHASE_KEYS = {
    "index", "switched", "phase", "predicted_cost", "fell", "fall_reason", "fall_after_switch_s",
    "realized_cost", "realized_steps", "mpc_failures",
}  # fmt: skip
SUMMARY_KEYS = {
    "cases", "argmin_run", "argmin_falls", "argmin_fall_cases", "phases_run", "phases_switched",
    "phases_fell", "fall_share", "cases_with_a_fall", "fell_before_switch", "spearman_mean",
    "spearman_median", "spearman_cases", "spearman_positive", "by_switch",
}  # fmt: skip


# ---- the rank correlation ----------------------------------------------------------------------------
def test_average_ranks_share_ties() -> None:
    np.testing.assert_array_equal(average_ranks([3.0, 1.0, 4.0, 1.0, 5.0]), [3.0, 1.5, 4.0, 1.5, 5.0])
    np.testing.assert_array_equal(average_ranks([2.0, 2.0, 2.0]), [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(average_ranks([0.5, -1.0, 0.5, 0.5, 7.0]), [3.0, 1.0, 3.0, 3.0, 5.0])


@pytest.mark.parametrize(
    ("x", "y", "expected"),
    [
        ([1, 2, 3, 4, 5], [2, 4, 6, 8, 10], 1.0),  # monotone: +1 whatever the scale
        ([1, 2, 3, 4, 5], [1, 8, 27, 64, 125], 1.0),
        ([1, 2, 3, 4, 5], [5, 4, 3, 2, 1], -1.0),
        ([10, 20, 30, 40], [1, 3, 2, 4], 0.8),  # 1 - 6 * 2 / (4 * 15)
        ([1, 2, 3, 4, 5], [5, 6, 7, 8, 7], 0.8207826816681233),  # a tie in y (scipy's docstring example)
        ([1, 1, 2, 2], [1, 2, 1, 2], 0.0),  # ties on both sides, no association
        # ranks [1, 2.5, 2.5, 4] and [1, 3.5, 3.5, 2]: deviations [-1.5, 0, 0, 1.5] and
        # [-1.5, 1, 1, -0.5]; products 1.5 over sqrt(4.5 * 4.5)
        ([1, 2, 2, 3], [1, 3, 3, 2], 1.0 / 3.0),
    ],
)
def test_spearman_known_answers(x: list[float], y: list[float], expected: float) -> None:
    assert spearman(x, y) == pytest.approx(expected, abs=1e-12)
    assert spearman(y, x) == pytest.approx(expected, abs=1e-12)


def test_spearman_undefined_and_bad_input() -> None:
    assert math.isnan(spearman([1.0, 2.0], [2.0, 1.0]))  # too few points to mean anything
    assert math.isnan(spearman([1.0, 2.0, 3.0], [4.0, 4.0, 4.0]))  # all ties
    assert math.isnan(spearman([], []))
    with pytest.raises(ValueError, match="length"):
        spearman([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="non-finite"):
        spearman([1.0, math.nan, 3.0], [1.0, 2.0, 3.0])


def test_spearman_matches_scipy_with_ties() -> None:
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(3)
    for n in (3, 5, 10, 40):
        x, y = rng.integers(0, 4, n).astype(float), rng.normal(size=n).round(1)
        expected = stats.spearmanr(x, y).statistic
        got = spearman(x, y)
        assert (math.isnan(got) and math.isnan(expected)) or got == pytest.approx(expected, abs=1e-12)


# ---- the cases ---------------------------------------------------------------------------------------
def test_shipped_cases_cover_every_switch_the_env_asks_for() -> None:
    config = load_switch_config()
    cases = expand_cases(config.switches)
    names = [c.name for c in cases]
    assert len(names) == len(set(names)) == 24
    for a in ENV_GAITS:
        for b in ENV_GAITS:
            if a != b:
                turning = {c.yaw_rate for c in cases if (c.from_gait, c.to_gait) == (a, b)}
                assert turning == {0.0, 0.5, -0.5}, (a, b)
    for other, speeds in (("pace", (0.5, 0.5)), ("pronk", (0.5, 0.5)), ("walk", (0.5, 0.3))):
        there = [c for c in cases if (c.from_gait, c.to_gait) == ("trot", other)]
        back = [c for c in cases if (c.from_gait, c.to_gait) == (other, "trot")]
        assert [(c.speed_from, c.speed_to, c.yaw_rate) for c in there] == [(*speeds, 0.0)]
        assert [(c.speed_from, c.speed_to, c.yaw_rate) for c in back] == [(*speeds[::-1], 0.0)]
    check_schedule(cases, EnvConfig().schedule)  # every env-gait case is a switch the env asks for
    assert config.switch_time_s == 3.0
    assert {"trot-bound", "trot-bound-yaw+0.5", "trot-bound-yaw-0.5", "walk-trot"} <= set(names)


def test_plan_runs_every_phase_and_the_whole_window() -> None:
    env = EnvConfig()
    plan = plan_table(load_switch_config(), env.transition, env.controller, env.schedule)
    assert plan.phase_indices == tuple(range(env.transition.grid_size))
    assert len(plan.tasks) == 24 * env.transition.grid_size
    for task in plan.tasks:
        assert task.spec.seed == 0 and task.spec.switch_time_s == 3.0
        assert task.spec.duration_s >= 3.0 + env.controller.mpc.dt_s + 1.0  # the switch moves <= 1 step
    quick = plan_table(load_switch_config(), env.transition, env.controller, env.schedule, quick=True)
    assert [c.name for c in quick.cases] == ["trot-bound", "trot-pace"] and quick.phase_indices == (0, 3, 7)
    picked = select_cases(expand_cases(load_switch_config().switches), ["gallop-*", "walk-trot"])
    assert [c.name for c in picked][-1] == "walk-trot" and len(picked) == 7


def test_switch_steps_decide_each_switch_at_successive_mpc_steps() -> None:
    """With 3 switch steps every switch is a case at the table's MPC step and the 2 after it
    (names @+1, @+2), each run long enough for its window; step 0 is the default table's."""
    env = EnvConfig()
    config = load_switch_config()
    default = plan_table(config, env.transition, env.controller, env.schedule)
    plan = plan_table(config, env.transition, env.controller, env.schedule, switch_steps=3)
    assert len(plan.cases) == 3 * len(default.cases) and len(plan.tasks) == 3 * len(default.tasks)
    assert [c.name for c in plan.cases[:3]] == ["trot-bound", "trot-bound@+1", "trot-bound@+2"]
    assert {c.switch_name for c in plan.cases} == {c.name for c in default.cases}
    ctl = env.controller
    first = switch_tick(config.switch_time_s, ctl)
    for task in plan.tasks:
        step = plan.cases[task.case_index].switch_step
        assert switch_tick(task.spec.switch_time_s, ctl) == first + step * ctl.mpc_every_ticks
        assert task.spec.duration_s >= (first * ctl.leg_dt_s + step * ctl.mpc.dt_s) + 1.0
    assert [t.spec for t in plan.tasks if plan.cases[t.case_index].switch_step == 0] == [
        t.spec for t in default.tasks
    ]
    quick = plan_table(config, env.transition, env.controller, env.schedule, quick=True, switch_steps=2)
    assert [c.name for c in quick.cases] == ["trot-bound", "trot-bound@+1", "trot-pace", "trot-pace@+1"]
    for bad in (0, 101, 2.5, True):
        with pytest.raises(ConfigError, match="--switch-steps"):
            plan_table(config, env.transition, env.controller, env.schedule, switch_steps=bad)


def test_a_case_the_env_would_not_ask_for_is_an_error() -> None:
    schedule = EnvConfig().schedule
    with pytest.raises(ConfigError, match="asks for trot, not bound"):
        check_schedule([SwitchCase("trot", "bound", 1.4, 1.65)], schedule)  # inside the hysteresis
    with pytest.raises(ConfigError, match="does not run bound"):
        check_schedule([SwitchCase("bound", "trot", 1.2, 1.0)], schedule)
    check_schedule([SwitchCase("trot", "pace", 0.5, 0.5)], schedule)  # not the env's: not checked


def _record(k: int, predicted: list[float], fell: bool, realized: float, switched: bool = True) -> dict:
    return {
        "case_index": 0, "phase_index": k, "switched": switched, "switch_time_s": 3.016,
        "predicted": predicted if switched else [], "predicted_status": ["optimal"] * len(predicted),
        "argmin": int(np.argmin(predicted)) if switched else None, "fell": fell,
        "fall_reason": "tilt" if fell else None, "fall_time_s": 3.5 if fell else None,
        "realized_cost": math.nan if fell else realized, "realized_steps": 19 if fell else 39,
        "mpc_failures": 0, "wall_time_s": 1.0,
    }  # fmt: skip


def test_case_summary_of_known_runs() -> None:
    """Falls, the argmin's fall and the correlation over the survivors, from made-up runs."""
    predicted = [4.0, 1.0, 3.0, 2.0, 5.0]
    realized = [35.0, math.nan, 40.0, 20.0, 50.0]  # phase 1, the argmin, fell
    phases = [k / 5 for k in range(5)]
    runs = [_record(k, predicted, math.isnan(r), r) for k, r in enumerate(realized)]
    case = summarize_case(SwitchCase("gallop", "bound", 2.5, 2.1, 0.5), runs, phases)
    assert case["name"] == "gallop-bound-yaw+0.5"
    assert (case["argmin_index"], case["argmin_phase"], case["argmin_fell"]) == (1, 0.2, True)
    assert (case["falls"], case["phases_switched"], case["fall_share"]) == (1, 5, 0.2)
    assert case["spearman_points"] == 4 and case["spearman"] == pytest.approx(0.8)  # 1 - 6 * 2 / 60
    assert (case["realized_min"], case["realized_max"]) == (20.0, 50.0)
    assert case["phases"][1]["fall_after_switch_s"] == pytest.approx(3.5 - 3.016)
    steady_fell = summarize_case(
        SwitchCase("gallop", "trot", 2.5, 1.4, -0.5),
        [_record(k, predicted, True, math.nan, switched=False) for k in range(5)],
        phases,
    )
    assert steady_fell["fell_before_switch"] and steady_fell["argmin_index"] is None
    assert steady_fell["falls"] == 0 and steady_fell["phases_switched"] == 0
    total = summarize_table([case, steady_fell])
    assert total["argmin_falls"] == 1 and total["argmin_fall_cases"] == ["gallop-bound-yaw+0.5"]
    assert total["argmin_run"] == 1 and total["fell_before_switch"] == ["gallop-trot-yaw-0.5"]
    assert (total["phases_run"], total["phases_switched"], total["phases_fell"]) == (10, 5, 1)
    assert total["fall_share"] == pytest.approx(0.2) and total["spearman_cases"] == 1
    assert [row["switch"] for row in total["by_switch"]] == ["gallop-bound-yaw+0.5", "gallop-trot-yaw-0.5"]


def test_per_switch_summary_over_its_steps() -> None:
    """A switch at two steps, its argmin falling at the second: the roll-up counts it once, at +1."""
    predicted = [4.0, 1.0, 3.0, 2.0, 5.0]
    phases = [k / 5 for k in range(5)]
    held = [_record(k, predicted, False, 10.0 + k) for k in range(5)]
    later = [_record(k, predicted, k == 1, math.nan if k == 1 else 10.0 + k) for k in range(5)]
    cases = [
        summarize_case(SwitchCase("bound", "gallop", 2.1, 2.5, 0.0, step), runs, phases)
        for step, runs in ((0, held), (1, later))
    ]
    assert [c["name"] for c in cases] == ["bound-gallop", "bound-gallop@+1"]
    (row,) = summarize_table(cases)["by_switch"]
    assert row["switch"] == "bound-gallop" and row["steps"] == 2
    assert (row["argmin_runs"], row["argmin_falls"], row["argmin_fall_steps"]) == (2, 1, [1])
    assert (row["phases_fell"], row["phases_switched"]) == (1, 10)


# ---- bad input: one line, exit 2, nothing written -----------------------------------------------------
def _write_config(tmp_path: Path, change: dict[str, Any]) -> Path:
    data = yaml.safe_load(SWITCHES_FILE.read_text())
    data.update(change)
    path = tmp_path / "switches.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _entry(**change: Any) -> list[dict[str, Any]]:
    entry = {"from_gait": "trot", "to_gait": "pace", "speed_from": 0.5, "speed_to": 0.5}
    return [{**entry, **change}]


@pytest.mark.parametrize(
    ("extra", "config_change", "message"),
    [
        (["--workers", "0"], None, "--workers must be >= 1"),
        (["--workers", "two"], None, "invalid int value"),
        (["--cases", "trot-nowhere"], None, "'trot-nowhere' matches no case"),
        (["--cases", "trot-pace,"], None, "an empty name"),
        (["--switch-steps", "0"], None, "--switch-steps 0: must be a whole number from 1 to 100"),
        ([], {"switch_tme_s": 3.0}, "unknown key 'switch_tme_s'"),
        ([], {"switch_time_s": 0.2}, "switch_time_s = 0.2 is out of range"),
        ([], {"switches": _entry(speed_to=9.0)}, "speed_to = 9.0 is out of range"),
        ([], {"switches": _entry(to_gait="canter")}, "unknown gait 'canter'"),
        ([], {"switches": _entry(yaw_rates_rad_s=[0.5, 0.5])}, "yaw_rates_rad_s has duplicates"),
        ([], {"switches": _entry(yaw_rate=0.5)}, "unknown key 'yaw_rate'"),
        ([], {"switches": [{"from_gait": "trot", "to_gait": "pace", "speed_from": 0.5}]}, "missing key"),
        (
            [],
            {"switches": _entry(to_gait="bound", speed_to=1.65), "quick": {"cases": ["trot-bound"]}},
            "asks for trot, not bound, at speed_to 1.65",
        ),
        ([], {"switches": _entry() * 2}, "cases listed twice: trot-pace"),
        (["--quick"], {"quick": {"cases": ["trot-pace"], "phases": [0, 12]}}, "index 12 is out of range"),
        ([], {"quick": {"cases": ["pace-gallop"], "phases": [0]}}, "quick.cases: unknown case"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    config_change: dict[str, Any] | None,
    message: str,
) -> None:
    out = tmp_path / "out"
    argv = ["switches", "--no-progress", "--out", str(out), *extra]
    if config_change is not None:
        argv += ["--config", str(_write_config(tmp_path, config_change))]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("gait-env: error: "), err
    assert message in err
    if config_change is not None:
        assert str(tmp_path / "switches.yaml") in err  # the file is named
    assert not out.exists()


# ---- a quick table, one worker and two ------------------------------------------------------------------
@pytest.fixture(scope="module")
def quick_tables(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    outs = {}
    for workers in (1, 2):
        out = tmp_path_factory.mktemp(f"switches_{workers}")
        argv = ["switches", "--quick", "--workers", str(workers), "--no-progress", "--out", str(out)]
        assert main(argv) == 0
        outs[workers] = out
    return outs


def test_quick_table_does_not_depend_on_the_workers(quick_tables: dict[int, Path]) -> None:
    one, two = (json.loads((quick_tables[w] / "switches.json").read_text()) for w in (1, 2))
    assert one["cases"] == two["cases"]
    assert one["summary"] == two["summary"]
    assert one["settings"] == two["settings"]
    assert (one["timing"]["workers"], two["timing"]["workers"]) == (1, 2)


def test_quick_table_json_and_figure(quick_tables: dict[int, Path]) -> None:
    out = quick_tables[2]
    assert sorted(p.name for p in out.iterdir()) == ["switches.json", "switches.png"]
    assert (out / "switches.png").read_bytes()[:4] == b"\x89PNG"
    table = json.loads((out / "switches.json").read_text())
    assert set(table) == {"settings", "cases", "summary", "timing"}
    assert SUMMARY_KEYS <= table["summary"].keys()
    assert table["settings"]["phase_indices"] == [0, 3, 7] and len(table["settings"]["phases"]) == 10
    assert [c["name"] for c in table["cases"]] == ["trot-bound", "trot-pace"]
    for case in table["cases"]:
        assert CASE_KEYS <= case.keys()
        assert len(case["predicted_costs"]) == 10 and case["predicted_consistent"] is True
        assert case["switch_time_s"] == pytest.approx(3.016)  # the first MPC step at or after 3 s
        assert [p["index"] for p in case["phases"]] == [0, 3, 7]
        assert case["falls"] == sum(p["fell"] for p in case["phases"])
        assert case["phases_switched"] == 3 and case["fell_before_switch"] is False
        assert case["fall_share"] == pytest.approx(case["falls"] / 3)
        assert all(p["switched"] for p in case["phases"])
        assert 0 <= case["argmin_index"] < 10
        assert case["argmin_phase"] == pytest.approx(case["argmin_index"] / 10)
        assert case["predicted_costs"][case["argmin_index"]] == min(case["predicted_costs"])
        assert case["argmin_run"] == (case["argmin_index"] in (0, 3, 7))
        kept = []
        for p in case["phases"]:
            assert PHASE_KEYS <= p.keys()
            assert p["phase"] == pytest.approx(p["index"] / 10)
            assert p["predicted_cost"] == case["predicted_costs"][p["index"]]
            if p["fell"]:
                assert p["realized_cost"] is None and p["fall_reason"]
            else:
                assert p["realized_cost"] > 0 and p["realized_steps"] in (38, 39)  # 1 s of 0.026 s steps
                kept.append(p)
        assert case["spearman_points"] == len(kept)
        if len(kept) >= 3:
            expected = spearman([p["predicted_cost"] for p in kept], [p["realized_cost"] for p in kept])
            assert case["spearman"] == pytest.approx(expected)


def test_quick_table_argmin_holds(quick_tables: dict[int, Path]) -> None:
    """The quick table's acceptance (the full table's, slow, below): where eq. 16's phase is
    among the phases run, its run does not fall."""
    table = json.loads((quick_tables[2] / "switches.json").read_text())
    ran = [c["name"] for c in table["cases"] if c["argmin_run"]]
    assert ran, "no quick case ran eq. 16's phase: the check below would hold vacuously"
    assert table["summary"]["argmin_falls"] == 0
    assert not [c["name"] for c in table["cases"] if c["argmin_run"] and c["argmin_fell"]]


def test_quick_table_prints_the_table_and_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "one"
    argv = ["switches", "--quick", "--cases", "trot-pace", "--workers", "1", "--no-progress", "--no-plot"]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| case | speed (m/s) | argmin phase | argmin fell | falls |" in printed
    assert "| trot-pace | 0.5 to 0.5 |" in printed
    assert "phases fell" in printed and "argmin fell in" in printed
    assert sorted(p.name for p in out.iterdir()) == ["switches.json"]


def test_a_quick_table_at_two_switch_steps(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The second step decides one MPC step later, from another state: other predicted costs;
    the per-switch table is printed."""
    argv = ["switches", "--quick", "--cases", "trot-pace", "--switch-steps", "2", "--workers", "2"]
    assert main([*argv, "--no-progress", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "| switch | steps | argmin fell (steps) | phases fell |" in printed
    assert "| trot-pace | 2 |" in printed
    table = json.loads((tmp_path / "switches.json").read_text())
    first, second = table["cases"]
    assert (first["name"], second["name"]) == ("trot-pace", "trot-pace@+1")
    assert (first["switch_step"], second["switch_step"]) == (0, 1)
    assert second["switch_time_s"] == pytest.approx(first["switch_time_s"] + 0.026)
    assert first["predicted_costs"] != second["predicted_costs"]
    assert table["settings"]["switch_steps"] == 2 and len(table["summary"]["by_switch"]) == 1


# ---- the acceptance test ---------------------------------------------------------------------------------
@pytest.mark.slow
def test_full_table_argmin_never_falls(tmp_path: Path) -> None:
    """Issue 9, item 4: at no switch the env can ask for does the seed's selector fall."""
    argv = ["switches", "--workers", str(os.cpu_count() or 1), "--no-progress", "--no-plot"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    table = json.loads((tmp_path / "switches.json").read_text())
    summary = table["summary"]
    assert summary["cases"] == 24 and summary["argmin_run"] == 24
    assert all(c["predicted_consistent"] for c in table["cases"])
    assert not summary["fell_before_switch"], summary["fell_before_switch"]
    assert summary["argmin_falls"] == 0, f"the argmin phase fell in {summary['argmin_fall_cases']}"


@pytest.mark.slow
def test_full_table_at_every_switch_step_argmin_never_falls(tmp_path: Path) -> None:
    """Issue 9, item 4, at every phase of the gait being left: each switch decided at 10
    successive MPC steps (one gait period), and the seed's selector falls at none."""
    workers = str(os.cpu_count() or 1)
    argv = ["switches", "--switch-steps", "10", "--workers", workers, "--no-progress", "--no-plot"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "switches.json").read_text())["summary"]
    assert summary["cases"] == 240 and summary["argmin_run"] == 240
    assert not summary["fell_before_switch"], summary["fell_before_switch"]
    assert summary["argmin_falls"] == 0, f"the argmin phase fell in {summary['argmin_fall_cases']}"
