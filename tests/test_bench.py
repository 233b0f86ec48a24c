"""Smoke test of the benchmark on a tiny budget: keys, positive figures, merging (no timing thresholds)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from gait_env import bench
from gait_env.bench import closed_loop_timing, leg_tick_timing
from gait_env.cli import main
from gait_env.commands.bench import format_table

REQUIRED_KEYS = (
    "mpc_h10_ms",
    "mpc_h16_ms",
    "mpc_h10_build_ms",
    "mpc_h10_solve_ms",
    "mpc_h16_build_ms",
    "mpc_h16_solve_ms",
    "mpc_h10_build_ms_2threads",
    "mpc_h10_piqp_ms",
    "mpc_h16_piqp_ms",
    "mpc_h10_qpsolvers_ms",
    "trot_real_time_factor",
    "trot_real_time_factor_piqp",
)


def _positive(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("bench") / "bench.json"
    path.write_text(json.dumps({"transition_full_ms": 12.5, "sections": {"transition": {"quick": True}}}))
    ctx = bench.BenchContext(quick=True, record_s=0.3, repeats=1, closed_loop_s=0.3, closed_loop_runs=1)
    # The locomotion sections only: the file already holds a transition figure that must survive.
    results = bench.run_benchmark(path, context=ctx, sections=["mpc", "solvers", "closed_loop"])
    return path, results


def test_bench_writes_every_figure(tiny_run: tuple[Path, dict]) -> None:
    path, results = tiny_run
    written = json.loads(path.read_text())
    for key in REQUIRED_KEYS:
        assert _positive(written[key]), key
        assert written[key] == results[key]
    assert written["mpc_h10_ms"] == pytest.approx(
        written["mpc_h10_build_ms"] + written["mpc_h10_solve_ms"], rel=0.5
    )
    machine = written["machine"]
    assert (
        machine["cpu_count"] >= 1
        and machine["numpy"]
        and machine["mujoco"]
        and machine["piqp"]
        and machine["daqp"]
    )
    assert written["threads"]["blas_threads"] == 1
    assert written["mpc"]["h10"]["problems"] > 0 and written["mpc"]["h16"]["problems"] > 0
    assert written["mpc"]["h16"]["mean_stance_forces"] > written["mpc"]["h10"]["mean_stance_forces"]
    # The trot is timed on the default solver and on piqp's dense path.
    assert written["closed_loop"]["solver"] == "daqp"
    assert written["closed_loop"]["solver_of_piqp_runs"] == "piqp"
    assert len(written["closed_loop"]["real_time_factors_piqp"]) == written["closed_loop"]["runs"]


def test_bench_compares_the_solvers(tiny_run: tuple[Path, dict]) -> None:
    solvers = json.loads(tiny_run[0].read_text())["solvers"]
    for name in ("piqp", "piqp_direct", "piqp_pinned", "daqp_dense_path", "piqp_dense_path"):
        row = solvers[name]
        assert _positive(row["solve_ms"]["median"]) and _positive(row["solve_ms"]["p95"])
        assert row["failures"] == 0
        assert row["max_violation_n"] <= 1e-6
        assert row["max_objective_rel_diff"] <= 1e-6
    assert solvers["piqp_pinned"]["variables"] == 120
    assert 0 < solvers["dropped_mean_variables"] < 120


def test_bench_merges_into_an_existing_file(tiny_run: tuple[Path, dict]) -> None:
    written = json.loads(tiny_run[0].read_text())
    assert written["transition_full_ms"] == 12.5
    assert set(written["sections"]) == {"transition", "mpc", "solvers", "closed_loop"}
    assert not list(tiny_run[0].parent.glob("*.tmp"))


def test_registered_section_runs_alone_and_merges(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(bench.SECTIONS, "dummy", lambda ctx: {"dummy_ms": 1.5, "dummy": {"quick": ctx.quick}})
    path = tmp_path / "out" / "b.json"
    assert main(["bench", "--quick", "--sections", "dummy", "--out", str(path)]) == 0
    first = json.loads(path.read_text())
    assert first["dummy_ms"] == 1.5 and first["dummy"] == {"quick": True}
    assert "mpc_h10_ms" not in first
    bench.register_section("other", lambda ctx: {"other_ms": 2.0})
    try:
        assert main(["bench", "--sections", "other", "--out", str(path)]) == 0
    finally:
        bench.SECTIONS.pop("other")
    second = json.loads(path.read_text())
    assert second["dummy_ms"] == 1.5 and second["other_ms"] == 2.0
    assert set(second["sections"]) == {"dummy", "other"}


def test_unknown_section_and_broken_file_are_errors(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "b.json"
    assert main(["bench", "--sections", "nope", "--out", str(path)]) == 2
    assert "nope" in capsys.readouterr().err
    assert not path.exists()
    path.write_text("{not json")
    assert main(["bench", "--sections", "mpc", "--out", str(path)]) == 2
    assert str(path) in capsys.readouterr().err
    assert path.read_text() == "{not json"


def test_format_table_is_aligned() -> None:
    table = format_table(
        {
            "mpc_h10_ms": 0.5,
            "solvers": {
                "piqp": {"solve_ms": {"median": 0.4, "p95": 0.6}, "failures": 0},
                "daqp": {"failures": 1},
            },
        }
    )
    lines = table.splitlines()
    assert lines[0].split() == ["mpc_h10_ms", "0.500"]
    rows = [line for line in lines if line.startswith(("solvers ", "piqp", "daqp"))]
    assert len(rows) == 3 and len({len(r) for r in rows}) == 1


class _FakeClock:
    """``time.perf_counter`` for the bench's timers: it moves only by what a test charges."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.now_s = 100.0
        for module in (closed_loop_timing, leg_tick_timing):
            monkeypatch.setattr(module, "time", SimpleNamespace(perf_counter=lambda: self.now_s))


def test_the_whole_body_section_reports_known_costs_of_the_map(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ticks charged on a fake clock, 1.0 ms with the whole-body map and 0.5 ms without (read
    from the gait each loop runs): a leg tick of 2 ms gives real-time factors of 2 and 4 by hand,
    a slowdown of 2 and a map cost of 0.5 ms per leg tick. A swap of the two runs, a loop that
    runs the wrong gait or a wrong formula shows."""
    from gait_env.control.closed_loop import ClosedLoop

    clock = _FakeClock(monkeypatch)

    def charged_tick(loop: ClosedLoop) -> float:
        clock.now_s += 1.0e-3 if loop.controller.scheduler.gait.tuning.whole_body else 0.5e-3
        return 0.0

    monkeypatch.setattr(ClosedLoop, "tick", charged_tick)
    ctx = bench.BenchContext(quick=True, record_s=0.3, repeats=1, closed_loop_s=0.3, closed_loop_runs=2)
    result = bench.SECTIONS["whole_body"](ctx)
    detail = result["whole_body"]
    assert ClosedLoop("bound").leg_dt_s == 0.002  # the hand computation's leg tick
    assert detail["real_time_factors_with_map"] == pytest.approx([2.0, 2.0])
    assert detail["real_time_factors_without_map"] == pytest.approx([4.0, 4.0])
    assert detail["real_time_factor_with_map"] == pytest.approx(2.0)
    assert detail["real_time_factor_without_map"] == pytest.approx(4.0)
    assert result["whole_body_slowdown"] == pytest.approx(2.0)
    assert detail["map_ms_per_leg_tick"] == pytest.approx(0.5)


def test_the_leg_tick_section_times_each_tick_under_its_own_name(monkeypatch: pytest.MonkeyPatch) -> None:
    """The numpy twin's tick charged 30 us on a fake clock, the compiled tick's 10 us (each
    still computed, the compiled one driving the run): 30 and 10 us a tick, a speedup of 3,
    the 50 warm-up ticks of each 0.3 s run left out; with each tick driving the whole trot the
    real-time factors are 2 ms / 30 us and 2 ms / 10 us. A tick timed under the other's name,
    or the compiled tick left out of the loop it is said to drive, shows."""
    from gait_env.control.leg_tick import LegTick

    clock = _FakeClock(monkeypatch)
    twin, compiled = leg_tick_timing.apply_twin, LegTick.apply

    def charged_twin(controller, stance) -> None:
        twin(controller, stance)
        clock.now_s += 30e-6

    def charged_compiled(self, controller, stance) -> None:
        compiled(self, controller, stance)
        clock.now_s += 10e-6

    monkeypatch.setattr(leg_tick_timing, "apply_twin", charged_twin)
    monkeypatch.setattr(LegTick, "apply", charged_compiled)
    ctx = bench.BenchContext(quick=True, record_s=0.3, repeats=1, closed_loop_s=0.3, closed_loop_runs=1)
    result = bench.SECTIONS["leg_tick"](ctx)
    detail = result["leg_tick"]
    for run in (detail["trot"], detail["bound_whole_body"]):
        assert run["ticks_timed"] == round(0.3 / 0.002) - 50
        assert run["reference_us_per_tick"] == pytest.approx(30.0)
        assert run["compiled_us_per_tick"] == pytest.approx(10.0)
        assert run["speedup"] == pytest.approx(3.0)
    assert result["leg_tick_speedup"] == pytest.approx(3.0)
    assert detail["trot_real_time_factor_reference"] == pytest.approx(2e-3 / 30e-6)
    assert detail["trot_real_time_factor_compiled"] == pytest.approx(2e-3 / 10e-6)
