"""The command envelope of every gait: a grid of commands, each from several perturbed starts.

For each gait of ``configs/envelope.yaml`` the grid is the product of forward speeds, lateral
speeds and yaw rates (body frame; m/s, m/s, rad/s), less the turns whose centripetal
acceleration |vx * yaw rate| exceeds the gait's limit. Every point runs from the perturbed starts
``RunSpec`` seeds 1..seeds, each for ``duration_s``, under the default controller, in a process
pool. :func:`run_envelope` returns JSON-ready data (the settings, every run, and per grid point
the falls and the means over its runs); it prints nothing. Results are ordered by gait, grid point
and seed, so they do not depend on the number of workers.

Per run, after the first :data:`~gait_env.studies.gait_run.SETTLE_S` s (see :func:`run_metrics`): the
mean |vx error|, the mean body-frame lateral drift (body vy minus the commanded vy, signed), the
mean |roll|, RMS roll and pitch, peak |pitch| (deg, about level: the reference's roll and pitch
are 0) and the mean |yaw-rate error| (world z). The mean |vx error| is also given from the time
the command can be reached (``mean_abs_vx_error_after_ramp_m_s``: from |vx| / the reference's
acceleration limit, the time its ramp from standstill reaches the command, or the settle time if
that is later): before it no controller that keeps to the ramp can hold the command (a 3.5 m/s
command, ramped at 2 m/s^2 and followed exactly, leaves 0.0625 m/s of mean error from 1 s to
10 s), and a robot that follows the ramp late has the lag counted.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from gait_env.config_loader import check_range, from_dict, packaged_config, read_yaml, to_dict
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import get_gait
from gait_env.core.planning.reference import Command
from gait_env.errors import ConfigError
from gait_env.io import json_ready
from gait_env.studies.gait_run import (
    MAX_SPEED_X_M_S,
    MAX_SPEED_Y_M_S,
    MAX_YAW_RATE_RAD_S,
    SETTLE_S,
    RunResult,
    RunSpec,
    check_run_duration,
    check_start_count,
    run_gait,
)
from gait_env.studies.process_pool import run_in_order

ENVELOPE_FILE = packaged_config("envelope.yaml")
MAX_SEEDS = 1000
# Slack on the centripetal limit, so that a point exactly on it (2.0 * 1.0) is kept.
CENTRIPETAL_TOL_M_S2 = 1e-9

# The per-run statistics that are averaged over a grid point's runs (units in the names).
METRICS: tuple[str, ...] = (
    "mean_abs_vx_error_m_s",
    "mean_abs_vx_error_after_ramp_m_s",
    "mean_lateral_drift_m_s",
    "mean_abs_roll_deg",
    "rms_roll_deg",
    "rms_pitch_deg",
    "peak_abs_pitch_deg",
    "mean_abs_yaw_rate_error_rad_s",
)


def _check_axis(name: str, values: tuple[float, ...], limit: float) -> None:
    if not values:
        raise ConfigError(f"{name}: needs at least one value")
    if len(set(values)) != len(values):
        raise ConfigError(f"{name}: repeated values in {list(values)}")
    for i, value in enumerate(values):
        check_range(f"{name}[{i}]", value, -limit, limit)


@dataclass(frozen=True)
class GaitGrid:
    """The commands one gait is run at (the axes in any order; points are sorted).

    Attributes:
        vx_m_s: forward speeds, m/s (body frame).
        yaw_rate_rad_s: yaw rates, rad/s (CCW +).
        vy_m_s: lateral speeds, m/s (body frame, left +).
        max_centripetal_m_s2: leave out points with |vx * yaw rate| above this, m/s^2 (None: keep all).
    """

    vx_m_s: tuple[float, ...]
    yaw_rate_rad_s: tuple[float, ...]
    vy_m_s: tuple[float, ...] = (0.0,)
    max_centripetal_m_s2: float | None = None

    def __post_init__(self) -> None:
        _check_axis("vx_m_s", self.vx_m_s, MAX_SPEED_X_M_S)
        _check_axis("yaw_rate_rad_s", self.yaw_rate_rad_s, MAX_YAW_RATE_RAD_S)
        _check_axis("vy_m_s", self.vy_m_s, MAX_SPEED_Y_M_S)
        if self.max_centripetal_m_s2 is not None:
            check_range("max_centripetal_m_s2", self.max_centripetal_m_s2, 0.0, 100.0)
        if not self.points():
            raise ConfigError("max_centripetal_m_s2 leaves no point of the grid")

    def points(self) -> list[Command]:
        """The grid's commands, sorted by lateral speed, then yaw rate, then forward speed."""
        limit = math.inf if self.max_centripetal_m_s2 is None else self.max_centripetal_m_s2
        return [
            Command(vx, vy, wz)
            for vy, wz, vx in itertools.product(
                sorted(self.vy_m_s), sorted(self.yaw_rate_rad_s), sorted(self.vx_m_s)
            )
            if abs(vx * wz) <= limit + CENTRIPETAL_TOL_M_S2
        ]

    def thinned(self) -> GaitGrid:
        """The grid with only the two end values and the value nearest zero of each axis
        (for ``--quick``)."""

        def thin(values: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(sorted({min(values), max(values), min(values, key=abs)}))

        return dataclasses.replace(
            self, vx_m_s=thin(self.vx_m_s), yaw_rate_rad_s=thin(self.yaw_rate_rad_s), vy_m_s=thin(self.vy_m_s)
        )


def _check_duration(name: str, duration_s: float) -> None:
    """In (SETTLE_S, MAX_DURATION_S]: the statistics leave out the first SETTLE_S s."""
    check_run_duration(name, duration_s, f" (the statistics leave out the first {SETTLE_S:g} s)")


@dataclass(frozen=True)
class QuickSettings:
    """``--quick``: each axis keeps its ends and its value nearest zero; ``seeds`` starts of
    ``duration_s`` each."""

    seeds: int = 2
    duration_s: float = 2.0

    def __post_init__(self) -> None:
        check_start_count("seeds", self.seeds, MAX_SEEDS)
        _check_duration("duration_s", self.duration_s)


@dataclass(frozen=True)
class EnvelopeConfig:
    """The contents of ``configs/envelope.yaml``.

    Attributes:
        gaits: the grid of each gait, by gait name (in the file's order).
        seeds: perturbed starts per grid point, RunSpec seeds 1..seeds.
        duration_s: simulated time of each run, s (more than the 1 s settle time).
        quick: the settings of ``--quick``.
    """

    gaits: Mapping[str, GaitGrid] = field(default_factory=dict)
    seeds: int = 5
    duration_s: float = 10.0
    quick: QuickSettings = field(default_factory=QuickSettings)

    def __post_init__(self) -> None:
        if not self.gaits:
            raise ConfigError("gaits: needs at least one gait")
        for name, grid in self.gaits.items():
            get_gait(name)
            if not isinstance(grid, GaitGrid):
                raise ConfigError(f"gaits.{name}: expected a GaitGrid, got {grid!r}")
        check_start_count("seeds", self.seeds, MAX_SEEDS)
        _check_duration("duration_s", self.duration_s)

    def select(self, gaits: list[str]) -> EnvelopeConfig:
        """Only ``gaits`` (in this config's order); a gait without a grid here is a ConfigError."""
        missing = [g for g in gaits if g not in self.gaits]
        if missing:
            raise ConfigError(
                f"no envelope grid for gait {', '.join(map(repr, missing))}; "
                f"gaits with one: {', '.join(self.gaits)}"
            )
        return dataclasses.replace(self, gaits={g: grid for g, grid in self.gaits.items() if g in gaits})

    def quick_version(self) -> EnvelopeConfig:
        """The ``--quick`` envelope: each axis thinned (see :meth:`GaitGrid.thinned`), the quick
        seeds and duration."""
        return dataclasses.replace(
            self,
            gaits={g: grid.thinned() for g, grid in self.gaits.items()},
            seeds=self.quick.seeds,
            duration_s=self.quick.duration_s,
        )


def load_envelope_config(path: str | Path | None = None) -> EnvelopeConfig:
    """The envelope of a YAML file (default: the packaged ``configs/envelope.yaml``).

    An unknown key, an unknown gait or a value out of range is a ConfigError naming the key
    and the file.
    """
    path = ENVELOPE_FILE if path is None else Path(path)
    raw = read_yaml(path)
    gaits_raw = raw.pop("gaits", None)
    if not isinstance(gaits_raw, Mapping) or not gaits_raw:
        raise ConfigError(f"{path}: gaits: expected a mapping of gait names to grids")
    gaits = {}
    for name, values in gaits_raw.items():
        try:
            get_gait(str(name))
        except ConfigError as exc:
            raise ConfigError(f"{path}: gaits.{name}: {exc}") from None
        if not isinstance(values, Mapping):
            raise ConfigError(f"{path}: gaits.{name}: expected a mapping of grid axes, got {values!r}")
        try:
            gaits[str(name)] = from_dict(GaitGrid, values)
        except ConfigError as exc:
            raise ConfigError(f"{path}: gaits.{name}: {exc}") from None
    raw["gaits"] = gaits
    return from_dict(EnvelopeConfig, raw, source=str(path))


@dataclass(frozen=True)
class EnvelopeJob:
    """One run of the envelope: the ``point``-th command of ``gait``'s grid from start ``seed``."""

    gait: str
    point: int
    command: Command
    seed: int
    duration_s: float


def jobs(config: EnvelopeConfig) -> list[EnvelopeJob]:
    """Every run of the envelope, ordered by gait, grid point and seed."""
    return [
        EnvelopeJob(gait, i, command, seed, config.duration_s)
        for gait, grid in config.gaits.items()
        for i, command in enumerate(grid.points())
        for seed in range(1, config.seeds + 1)
    ]


def run_metrics(result: RunResult) -> dict[str, Any]:
    """The envelope's statistics of one run (after the settle time; nan where there is nothing)."""
    log, cmd = result.log, result.spec.command
    settled = result.settled()
    roll, pitch = log.rpy[settled, 0], log.rpy[settled, 1]
    # The runs use the default controller: its reference, from standstill, can reach the command
    # |vx| / a_max after the start at the earliest.
    ramp_end_s = max(SETTLE_S, abs(cmd.vx) / ControllerConfig().reference.max_accel_m_s2)
    ramped = log.time_s >= ramp_end_s

    def mean(values: np.ndarray) -> float:
        return float(np.mean(values)) if len(values) else math.nan

    return {
        "fell": result.fell,
        "fall_reason": result.fall_reason,
        "fall_time_s": result.sim_time_s if result.fell else None,
        "sim_time_s": result.sim_time_s,
        "mean_abs_vx_error_m_s": mean(np.abs(log.lin_vel_body[settled, 0] - cmd.vx)),
        "mean_abs_vx_error_after_ramp_m_s": mean(np.abs(log.lin_vel_body[ramped, 0] - cmd.vx)),
        "mean_lateral_drift_m_s": mean(log.lin_vel_body[settled, 1] - cmd.vy),
        "mean_abs_roll_deg": math.degrees(mean(np.abs(roll))),
        "rms_roll_deg": math.degrees(math.sqrt(mean(roll**2))),
        "rms_pitch_deg": math.degrees(math.sqrt(mean(pitch**2))),
        "peak_abs_pitch_deg": math.degrees(float(np.max(np.abs(pitch)))) if len(pitch) else math.nan,
        "mean_abs_yaw_rate_error_rad_s": mean(np.abs(log.ang_vel_world[settled, 2] - cmd.yaw_rate)),
        "mpc_failures": result.mpc_failures,
    }


def run_job(job: EnvelopeJob) -> dict[str, Any]:
    """Run one job (BLAS at one thread); its JSON-ready record. A top-level function, so that
    a spawned worker process can run it."""
    with threadpool_limits(1):
        result = run_gait(RunSpec(job.gait, job.command, job.duration_s, job.seed))
    record = {
        "gait": job.gait,
        "vx_m_s": job.command.vx,
        "vy_m_s": job.command.vy,
        "yaw_rate_rad_s": job.command.yaw_rate,
        "seed": job.seed,
        **run_metrics(result),
    }
    return json_ready(record)


def aggregate(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """A grid point's runs in one record: the falls, the mean fall time of the runs that fell,
    and the mean of each of :data:`METRICS` over the runs that have it (None if none has)."""
    fall_times = [r["fall_time_s"] for r in runs if r["fell"]]
    out: dict[str, Any] = {
        "runs": len(runs),
        "falls": len(fall_times),
        "mean_fall_time_s": float(np.mean(fall_times)) if fall_times else None,
    }
    for name in METRICS:
        values = [r[name] for r in runs if r[name] is not None]
        out[name] = float(np.mean(values)) if values else None
    return out


ProgressCallback = Callable[[dict[str, Any]], None]


def run_envelope(
    config: EnvelopeConfig,
    workers: int = 1,
    on_done: ProgressCallback | None = None,
    source: str | None = None,
) -> dict[str, Any]:
    """Run the envelope of ``config`` in ``workers`` processes.

    Args:
        config: the grids, seeds and duration.
        workers: processes (1 runs in this process).
        on_done: called with each run's record as it finishes (in completion order), e.g. to
            advance a progress bar.
        source: where ``config`` came from, recorded in the settings.

    Returns:
        JSON-ready ``{"settings", "gaits", "total"}``: ``gaits[name]["points"]`` is one entry per
        grid point (its command, ``aggregate`` and ``runs`` by seed). Nothing in it depends on
        ``workers`` (the caller may add timings).
    """
    from gait_env.core.controller_config import ControllerConfig

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers = {workers!r} must be a positive integer")
    todo = jobs(config)
    records = run_in_order(run_job, todo, workers, on_done)
    gaits: dict[str, Any] = {}
    for gait, grid in config.gaits.items():
        mine = [(job, r) for job, r in zip(todo, records, strict=True) if job.gait == gait]
        points = []
        for i, command in enumerate(grid.points()):
            runs = [r for job, r in mine if job.point == i]
            points.append(
                {
                    "vx_m_s": command.vx,
                    "vy_m_s": command.vy,
                    "yaw_rate_rad_s": command.yaw_rate,
                    "aggregate": aggregate(runs),
                    "runs": runs,
                }
            )
        gaits[gait] = {
            "grid": to_dict(grid),
            "points": points,
            "falls": sum(p["aggregate"]["falls"] for p in points),
            "runs": sum(p["aggregate"]["runs"] for p in points),
        }
    total = {
        "runs": len(records),
        "falls": sum(bool(r["fell"]) for r in records),
        "points": sum(len(g["points"]) for g in gaits.values()),
        "points_with_falls": sum(p["aggregate"]["falls"] > 0 for g in gaits.values() for p in g["points"]),
    }
    settings = {
        "source": source,
        "seeds": list(range(1, config.seeds + 1)),
        "duration_s": config.duration_s,
        "settle_s": SETTLE_S,
        "metrics": list(METRICS),
        "controller": to_dict(ControllerConfig()),
    }
    return json_ready({"settings": settings, "gaits": gaits, "total": total})
