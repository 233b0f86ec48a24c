"""The bench's input: a recorded closed-loop trot, the budget of a run, timing helpers."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from gait_env.core.mpc.convex_mpc import MPCConfig

BENCH_GAIT = "trot"
BENCH_SPEED_M_S = 1.0
RECORD_S = 3.0
RECORD_QUICK_S = 1.0
LONG_HORIZON = 16
CLOSED_LOOP_S = 10.0
CLOSED_LOOP_RUNS = 3
CLOSED_LOOP_QUICK_S = 3.0


@dataclass
class RecordedProblem:
    """One MPC step of a closed-loop run: x0 (13,), x_ref (h, 13), feet (h, 4, 3), plan (h, 4)."""

    x0: np.ndarray
    x_ref: np.ndarray
    feet: np.ndarray
    plan: np.ndarray


@dataclass
class Recording:
    """The problems of a closed-loop run at the controller's horizon and at a longer one."""

    mass_kg: float
    inertia_body: np.ndarray
    mpc_config: MPCConfig
    problems: dict[int, list[RecordedProblem]] = field(default_factory=dict)


def trot_loop(config: Any = None):
    """A robot at home and a trot controller commanded to the bench speed (imports MuJoCo);
    ``config``: a ``ControllerConfig`` (None: the defaults)."""
    from gait_env.control.closed_loop import ClosedLoop
    from gait_env.core.planning.reference import Command

    return ClosedLoop(BENCH_GAIT, config, command=Command(vx=BENCH_SPEED_M_S))


def record_trot(duration_s: float, horizons: Sequence[int] = (10, LONG_HORIZON)) -> Recording:
    """Run the trot for ``duration_s`` and record every MPC step's problem at ``horizons``.

    The controller's own horizon is recorded as it is posed (the controller's
    ``problem_hook``); the others are planned at the same instant with ``plan_horizon`` and
    ``reference.trajectory``.
    """
    loop = trot_loop()
    controller = loop.controller
    cfg = controller.config.mpc
    recording = Recording(controller.mass_kg, controller.inertia_body.copy(), cfg, {h: [] for h in horizons})

    def record(x0, x_ref, feet, plan):
        for h in horizons:
            if h == cfg.horizon_steps:
                problem = RecordedProblem(x0.copy(), np.array(x_ref), np.array(feet), np.array(plan))
            else:
                plan_h, feet_h, _ = controller.plan_horizon(controller.scheduler, h)
                problem = RecordedProblem(
                    x0.copy(), controller.reference.trajectory(h, cfg.dt_s), feet_h, plan_h
                )
            recording.problems[h].append(problem)

    controller.problem_hook = record
    for _ in range(round(duration_s / loop.leg_dt_s)):
        loop.tick()
    return recording


def stats_ms(samples_s: Iterable[float]) -> dict[str, float]:
    """Median, p95 and max of durations given in s, in ms."""
    ms = 1e3 * np.asarray(list(samples_s), dtype=float)
    return {"median": float(np.median(ms)), "p95": float(np.percentile(ms, 95)), "max": float(ms.max())}


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


class BenchContext:
    """What the sections share: the budget (``quick``) and the recorded trot (made once, on demand)."""

    def __init__(
        self,
        quick: bool = False,
        record_s: float | None = None,
        repeats: int | None = None,
        closed_loop_s: float | None = None,
        closed_loop_runs: int | None = None,
    ) -> None:
        self.quick = quick
        self.record_s = record_s if record_s is not None else (RECORD_QUICK_S if quick else RECORD_S)
        self.repeats = repeats if repeats is not None else (1 if quick else 5)
        default_s = CLOSED_LOOP_QUICK_S if quick else CLOSED_LOOP_S
        self.closed_loop_s = closed_loop_s if closed_loop_s is not None else default_s
        default_runs = 1 if quick else CLOSED_LOOP_RUNS
        self.closed_loop_runs = closed_loop_runs if closed_loop_runs is not None else default_runs

    @cached_property
    def recording(self) -> Recording:
        return record_trot(self.record_s)
