"""Smoke test of the benchmark on a tiny budget: keys, positive figures, merging (no timing thresholds)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gait_env import bench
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


def test_the_whole_body_section_times_the_bound_with_and_without_its_map() -> None:
    ctx = bench.BenchContext(quick=True, record_s=0.3, repeats=1, closed_loop_s=0.3, closed_loop_runs=1)
    result = bench.SECTIONS["whole_body"](ctx)
    detail = result["whole_body"]
    on, off = detail["real_time_factor_with_map"], detail["real_time_factor_without_map"]
    assert on > 0 and off > 0
    assert result["whole_body_slowdown"] == pytest.approx(off / on)
    # The cost per tick is the difference of the two wall times per simulated tick.
    assert detail["map_ms_per_leg_tick"] == pytest.approx(1e3 * 0.002 * (1 / on - 1 / off))


def test_the_leg_tick_section_times_both_ticks_on_the_same_states() -> None:
    ctx = bench.BenchContext(quick=True, record_s=0.3, repeats=1, closed_loop_s=0.3, closed_loop_runs=1)
    result = bench.SECTIONS["leg_tick"](ctx)
    detail = result["leg_tick"]
    for run in (detail["trot"], detail["bound_whole_body"]):
        assert run["ticks_timed"] == round(0.3 / 0.002) - 50
        assert _positive(run["reference_us_per_tick"]) and _positive(run["compiled_us_per_tick"])
        assert run["speedup"] == pytest.approx(run["reference_us_per_tick"] / run["compiled_us_per_tick"])
    assert result["leg_tick_speedup"] == detail["trot"]["speedup"]
    assert _positive(detail["trot_real_time_factor_reference"])
    assert _positive(detail["trot_real_time_factor_compiled"])
