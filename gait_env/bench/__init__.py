"""Benchmarks: the MPC, the QP solvers and the closed loop, on one BLAS thread.

The MPC figures are measured on QPs recorded from a real closed-loop trot: the
controller trots at 1.0 m/s and every MPC step's inputs (x0, x_ref, feet, contact
plan) are stored at horizon 10 (what the controller solves) and at horizon 16 (the
same instant planned further ahead by the scheduler and the reference). The
problems are then replayed:

- ``mpc``: build and solve time of :class:`ConvexMPC` per iteration, ms (median, p95),
  at horizons 10 and 16, on the controller's path (``mpc_h*_ms``: daqp's dense path since it
  became the default; piqp's before), on piqp's dense path (``mpc_h*_piqp_ms``) and on
  qpsolvers+piqp from ``ConvexMPC.build`` (the baseline), the three alternating problem by
  problem in the same run, with the ratios to the baseline (``mpc_h*_speedup``,
  ``mpc_h*_piqp_speedup``); each dense path's forces against clarabel at 1e-12
  (``h*_accuracy``, ``h*_piqp_accuracy``); plus the build time with 2 BLAS threads, once, to
  show why every loop runs on one.
- ``solvers``: the same horizon-10 QPs through qpsolvers with piqp, daqp, proxqp,
  clarabel and quadprog (time per solve, largest friction-pyramid or bound violation,
  largest objective difference from clarabel at a tight tolerance, failures); piqp's
  dense solver called directly (no qpsolvers conversions, set up per QP); both dense paths on
  the same built QPs (``daqp_dense_path``, the controller's, and ``piqp_dense_path``); and the
  "pinned" form (all 4 feet as variables at every step, swing forces bounded to zero: 120
  variables).
- ``closed_loop``: real-time factor of a 1.0 m/s trot (simulated time / wall time), with the
  default solver and, alternating run by run, with piqp's dense path.
- ``whole_body``: a 1.5 m/s bound with its whole-body stance map and without, alternating in
  the same run: both real-time factors, their ratio and the map's cost per leg tick.
- ``leg_tick``: the leg-control tick's torque step, compiled (:mod:`gait_env.control.leg_tick`) against
  its numpy reference (:mod:`gait_env.control.leg_tick_twin`), timed tick by tick on the same
  states of a trot and a bound, with the ratio; and the trot's real-time factor with each.
- ``env``: decisions per second of ``GaitTransition-v1`` in one process, in SB3's
  ``SubprocVecEnv`` and in gymnasium's ``AsyncVectorEnv`` with 2 workers, on the same episodes,
  alternating; the ratios, the bound uneven steps put on them, and a check that every variant
  saw the same observations (:mod:`gait_env.envs.bench_env`).
- ``oracle``: the oracle's wall seconds per decision trying its candidates here one after
  another and over 2 worker processes, at the same decisions, alternating; the ratio and the
  load average (:mod:`gait_env.bench.oracle_timing`).

Sections are functions ``fn(context) -> dict`` registered by name with
:func:`register_section`; their dicts are merged into the top level of the JSON
file, which keeps every key it already holds from other sections or other tools.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
import time
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import qpsolvers
from threadpoolctl import threadpool_info, threadpool_limits

from gait_env.bench.closed_loop_timing import section_closed_loop, section_whole_body
from gait_env.bench.leg_tick_timing import section_leg_tick
from gait_env.bench.mpc_timing import section_mpc, section_solvers
from gait_env.bench.recording import BenchContext
from gait_env.errors import ConfigError
from gait_env.io import write_json

__all__ = ["SECTIONS", "BenchContext", "check_sections", "register_section", "run_benchmark"]


SECTIONS: dict[str, Callable[[BenchContext], dict[str, Any]]] = {}


def register_section(name: str, fn: Callable[[BenchContext], dict[str, Any]]) -> None:
    """Add (or replace) a named section; ``fn(context)`` returns top-level JSON keys."""
    SECTIONS[name] = fn


def section_transition(context: BenchContext) -> dict[str, Any]:
    """Time to evaluate every switch candidate (see :mod:`gait_env.bench.candidate_timing`)."""
    from gait_env.bench.candidate_timing import section_transition as run

    return run(context)


def section_env(context: BenchContext) -> dict[str, Any]:
    """Decisions per second of the Gymnasium env: one process, SubprocVecEnv 2 and AsyncVectorEnv 2
    on the same work, alternating (see :mod:`gait_env.envs.bench_env`)."""
    from gait_env.envs.bench_env import env_bench

    return env_bench(decisions=8 if context.quick else 40, rounds=1 if context.quick else 3)


def section_oracle(context: BenchContext) -> dict[str, Any]:
    """The oracle's seconds per decision, serial and over 2 workers, at the same decisions (see
    :mod:`gait_env.bench.oracle_timing`)."""
    from gait_env.bench.oracle_timing import section_oracle as run

    return run(context)


register_section("mpc", section_mpc)
register_section("solvers", section_solvers)
register_section("closed_loop", section_closed_loop)
register_section("whole_body", section_whole_body)
register_section("leg_tick", section_leg_tick)
register_section("transition", section_transition)
register_section("env", section_env)
register_section("oracle", section_oracle)


def machine_info() -> dict[str, Any]:
    """CPU count and the versions the figures depend on."""
    import mujoco
    import piqp

    return {
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "piqp": piqp.__version__,
        "daqp": importlib.metadata.version("daqp"),
        "qpsolvers": qpsolvers.__version__,
    }


def read_existing(path: Path) -> dict[str, Any]:
    """The JSON object already at ``path`` ({} if there is none); anything else is a ConfigError."""
    if not path.exists():
        return {}
    try:
        content = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON ({exc}); move it away or choose another --out") from None
    if not isinstance(content, dict):
        raise ConfigError(f"{path}: expected a JSON object at the top level")
    return content


def merge_results(existing: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """``existing`` updated by ``new``; the per-section ``sections`` record is merged by name."""
    merged = dict(existing)
    for key, value in new.items():
        if key == "sections" and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def check_sections(names: Sequence[str] | None) -> list[str]:
    """The section names to run (all when None); an unknown one is a ConfigError."""
    if names is None:
        return list(SECTIONS)
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        raise ConfigError(f"unknown bench section(s) {', '.join(unknown)}; known: {', '.join(SECTIONS)}")
    return list(names)


def run_benchmark(
    out_path: str | Path,
    quick: bool = False,
    sections: Sequence[str] | None = None,
    context: BenchContext | None = None,
) -> dict[str, Any]:
    """Run the chosen sections on one BLAS thread and merge their figures into the JSON file.

    Returns the figures of this run (the file may hold more keys from earlier runs).
    """
    out_path = Path(out_path)
    names = check_sections(sections)
    existing = read_existing(out_path)  # fail on a broken file before spending minutes
    ctx = context or BenchContext(quick=quick)
    results: dict[str, Any] = {}
    record: dict[str, Any] = {}
    with threadpool_limits(1):
        for name in names:
            start = time.perf_counter()
            results.update(SECTIONS[name](ctx))
            record[name] = {
                "quick": ctx.quick,
                "seconds": round(time.perf_counter() - start, 2),
                "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            }
    results["machine"] = machine_info()
    results["threads"] = {
        "blas_threads": 1,
        "comparison_blas_threads": 2,
        "libraries": [
            {k: lib.get(k) for k in ("internal_api", "num_threads", "version")} for lib in threadpool_info()
        ],
    }
    results["sections"] = record
    out_path.parent.mkdir(parents=True, exist_ok=True)
    write_json(merge_results(existing, results), out_path)
    return results
