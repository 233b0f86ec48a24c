r"""Cost of transport against commanded speed for every gait: mechanical, and an electrical estimate.

Every gait of ``configs/cot.yaml`` runs straight (or turning at ``yaw_rate_rad_s``) at each
commanded forward speed of the grid, from the perturbed starts RunSpec seeds 1..starts, for
``duration_s`` each, under the default controller, in the project's process pool
(:func:`gait_env.studies.process_pool.run_in_order`). :func:`run_cot` returns JSON-ready data; it prints
nothing. Nothing in it depends on the number of workers.

**The two measures** (per run, over the whole run, start-up ramp included; None after a fall):

- mechanical: ``CoT_mech = P_mech / (m g v)``, P_mech the mean positive joint power
  sum_j max(tau_j qdot_j, 0) of :meth:`gait_env.control.closed_loop.ClosedLoop.tick` (the project's one
  definition of energy, which the envs and ``gait-env run`` report) and the formula of
  :meth:`gait_env.studies.gait_run.RunResult.cost_of_transport`, which is called for it;
- electrical estimate: ``CoT_elec = (P_mech + P_joule) / (m g v)``: the same positive joint work
  plus the motors' Joule losses. Per motor, from the joint torque tau (N m, MuJoCo's
  ``actuator_force``: the torque applied after the torque limits) and the published actuator
  constants (Cheetah-Software ``MiniCheetah.h`` / ``ActuatorModel.h``): motor torque
  ``tau_m = tau / gear`` (gear 6, 6, 9.33 for ab/ad, hip, knee), current
  ``i = tau_m / (1.5 KT)`` (KT = 0.05 N m/A, the q-axis current of that code's convention),
  loss ``i^2 R`` (R = 0.173 ohm). This is the loss of the single equivalent circuit the same
  code's actuator model uses (``v = i R + back EMF``). A three-phase reading with R as the
  phase resistance and ``i`` an amplitude-invariant q-axis current would give 1.5 times it
  (:data:`THREE_PHASE_LOSS_FACTOR`, recorded, not applied). Negative joint work earns nothing
  back (no regeneration), as in the mechanical measure.

Both divide by ``m g v`` with ``v`` the mean *measured* body-frame forward speed over the whole
run (:meth:`~gait_env.studies.gait_run.RunResult.mean_forward_speed_m_s`, as ``gait-env run``), not the
command: a gait that lags its command is charged for the distance it covers.

**A grid point** (gait, commanded speed) aggregates its starts: the falls and their share; over
the starts that did not fall, the mean, sample standard deviation, least and greatest of each
measure. A point where every start fell is ``fallen``; falls are never averaged in. A point
*counts* for the least-CoT gait only if at most ``max_fall_share`` of its starts fell and its
gait held the command: the mean |v_x error| after the ramp
(:func:`gait_env.studies.envelope.run_metrics`) at most ``max(max_speed_error_m_s,
max_speed_error_fraction * speed)``.

**Crossovers** (:func:`find_crossovers`): along the speeds at which some gait counts, wherever the
least-CoT gait changes from A to B between two speeds, the speed at which A's and B's CoT are
equal on the straight lines between the two speeds (``interpolated``), or the midpoint where one
of them does not count at both (``midpoint``).

**Froude number** ``Fr = v^2 / (g L)``, L the hip height: the trunk height of the MJCF's ``home``
keyframe (0.29 m; the hip joints sit at the trunk's centre height), which the controller holds
(:attr:`gait_env.studies.gait_run.RunResult.nominal_height_m`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from gait_env.config_loader import check_range, from_dict, packaged_config, read_yaml, to_dict
from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import get_gait
from gait_env.core.planning.reference import Command
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.errors import ConfigError
from gait_env.io import json_ready, source_commit
from gait_env.sim.motors import (  # noqa: F401  (the actuator model, re-exported for cot's readers)
    CURRENT_FACTOR,
    GEAR_RATIOS,
    JOULE_COEFF_W_PER_NM2,
    MOTOR_KT_NM_PER_A,
    MOTOR_RESISTANCE_OHM,
    THREE_PHASE_LOSS_FACTOR,
    joule_power_w,
    motor_currents_a,
)
from gait_env.studies.gait_run import (
    MAX_SPEED_X_M_S,
    MAX_YAW_RATE_RAD_S,
    Recorder,
    RunResult,
    RunSpec,
    check_run_duration,
    check_start_count,
    finish_run,
)

COT_FILE = packaged_config("cot.yaml")

MIN_SPEED_M_S = 0.1
MAX_STARTS = 100
# A pure stance has no swing and cannot travel: no cost of transport.
NOT_LOCOMOTION = ("stand",)
MEASURES = ("mechanical", "electrical")
ELECTRICAL_CONVENTION = (
    "per motor: tau_m = tau / gear (gear 6, 6, 9.33 for ab/ad, hip, knee), i = tau_m / (1.5 KT), "
    "loss i^2 R (KT 0.05 N m/A, R 0.173 ohm: Cheetah-Software's equivalent circuit v = i R + back EMF); "
    "electrical = positive joint work + sum of the losses (no regeneration); a three-phase reading "
    "(R per phase, amplitude-invariant i) would give 1.5 times the loss"
)
MECHANICAL_DEFINITION = (
    "mean positive joint power sum_j max(tau_j qdot_j, 0) / (m g v) (RunResult.cost_of_transport)"
)
HIP_HEIGHT_SOURCE = "the MJCF's home keyframe trunk height (MiniCheetah.nominal_height); hips at trunk height"
SPEED_FOR_COT = "mean measured body-frame forward speed over the whole run (RunResult.mean_forward_speed_m_s)"


def froude_number(speed_m_s: float | np.ndarray, hip_height_m: float) -> float | np.ndarray:
    """``v^2 / (g L)`` with L the hip height, m."""
    return np.asarray(speed_m_s) ** 2 / (GRAVITY_M_S2 * hip_height_m)


@dataclass(frozen=True)
class QuickSettings:
    """``--quick``: a couple of gaits and speeds, few short runs."""

    gaits: tuple[str, ...] = ("trot", "gallop")
    speeds_m_s: tuple[float, ...] = (1.0, 2.0)
    starts: int = 1
    duration_s: float = 2.0


@dataclass(frozen=True)
class CotConfig:
    """The contents of ``configs/cot.yaml`` (the file gives every field; these are the same).

    Attributes:
        gaits: the gaits to run (library names; not ``stand``).
        speeds_m_s: commanded forward speeds, m/s, in [0.1, 4].
        yaw_rate_rad_s: commanded yaw rate, rad/s (0: straight).
        starts: perturbed starts per point, RunSpec seeds 1..starts.
        duration_s: simulated time per run, s (more than the 1 s settle time).
        max_fall_share: a point counts for the least CoT only if at most this share of its starts fell.
        max_speed_error_m_s, max_speed_error_fraction: ... and if its mean |v_x error| after the
            ramp is at most max(this, this fraction times the speed).
        quick: the settings of ``--quick``.
    """

    gaits: tuple[str, ...] = ("walk", "trot", "pace", "bound", "gallop", "pronk")
    speeds_m_s: tuple[float, ...] = (
        0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5,
    )  # fmt: skip
    yaw_rate_rad_s: float = 0.0
    starts: int = 3
    duration_s: float = 8.0
    max_fall_share: float = 0.0
    max_speed_error_m_s: float = 0.1
    max_speed_error_fraction: float = 0.2
    quick: QuickSettings = field(default_factory=QuickSettings)

    def __post_init__(self) -> None:
        check_gaits("gaits", self.gaits)
        check_speeds("speeds_m_s", self.speeds_m_s)
        check_range("yaw_rate_rad_s", self.yaw_rate_rad_s, -MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S)
        check_start_count("starts", self.starts, MAX_STARTS)
        check_run_duration("duration_s", self.duration_s)
        check_range("max_fall_share", self.max_fall_share, 0.0, 1.0)
        check_range("max_speed_error_m_s", self.max_speed_error_m_s, 0.0, 10.0)
        check_range("max_speed_error_fraction", self.max_speed_error_fraction, 0.0, 10.0)
        q = self.quick
        check_gaits("quick.gaits", q.gaits)
        check_speeds("quick.speeds_m_s", q.speeds_m_s)
        check_start_count("quick.starts", q.starts, MAX_STARTS)
        check_run_duration("quick.duration_s", q.duration_s)

    def quick_version(self) -> CotConfig:
        """The ``--quick`` sweep: the quick gaits, speeds, starts and duration."""
        q = self.quick
        return dataclasses.replace(
            self, gaits=q.gaits, speeds_m_s=q.speeds_m_s, starts=q.starts, duration_s=q.duration_s
        )

    def speed_error_limit_m_s(self, speed_m_s: float) -> float:
        """The largest mean |v_x error| after the ramp at which a point counts, m/s."""
        return max(self.max_speed_error_m_s, self.max_speed_error_fraction * abs(speed_m_s))


def check_gaits(name: str, gaits: Sequence[str]) -> None:
    """At least one gait, no repeats, each a library gait that travels (a ConfigError names it)."""
    if not gaits:
        raise ConfigError(f"{name}: needs at least one gait")
    if len(set(gaits)) != len(gaits):
        raise ConfigError(f"{name}: repeated gaits in {list(gaits)}")
    for gait in gaits:
        if gait in NOT_LOCOMOTION:
            raise ConfigError(f"{name}: gait '{gait}' stands still (no swing): it has no cost of transport")
        try:
            get_gait(gait)
        except ConfigError as exc:
            raise ConfigError(f"{name}: {exc}") from None


def check_speeds(name: str, speeds: Sequence[float]) -> None:
    """At least one speed, no repeats, each in [MIN_SPEED_M_S, MAX_SPEED_X_M_S] m/s."""
    if not speeds:
        raise ConfigError(f"{name}: needs at least one speed")
    if len(set(speeds)) != len(speeds):
        raise ConfigError(f"{name}: repeated speeds in {list(speeds)}")
    for i, speed in enumerate(speeds):
        check_range(f"{name}[{i}] (m/s)", speed, MIN_SPEED_M_S, MAX_SPEED_X_M_S)


def load_cot_config(path: str | Path | None = None) -> CotConfig:
    """The sweep of a YAML file (default: the packaged ``configs/cot.yaml``); an unknown key or a
    value out of range is a ConfigError naming the key and the file."""
    path = COT_FILE if path is None else Path(path)
    return from_dict(CotConfig, read_yaml(path), source=str(path))


# ---- one run ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CotJob:
    """One run: ``gait`` at forward speed ``speed_m_s`` (the ``point``-th) from start ``seed``."""

    gait: str
    point: int
    speed_m_s: float
    yaw_rate_rad_s: float
    seed: int
    duration_s: float


def run_with_joule(spec: RunSpec) -> tuple[RunResult, float]:
    """``run_gait(spec)`` under the default controller, and the run's Joule energy, J.

    The same loop, tick for tick (the fall check and the log rows at MPC steps), with the motors'
    losses (:func:`joule_power_w` of the applied torques) summed over the ticks it runs:
    :func:`gait_env.studies.gait_run.run_gait` offers no per-tick hook. tests/test_cot.py checks
    that the RunResult equals run_gait's.
    """
    config = ControllerConfig()
    loop = ClosedLoop(spec.gait, config, spec.seed, spec.command)
    robot = loop.robot
    n_ticks = round(spec.duration_s / config.leg_dt_s)
    recorder = Recorder()
    reason = None
    energy_j = joule_j = 0.0
    start = time.perf_counter()
    with threadpool_limits(1):
        for tick in range(n_ticks):
            logging = tick % config.mpc_every_ticks == 0
            if logging:
                reason = loop.fall_check()
                if reason is not None:
                    break
                recorder.add_state(loop)
            energy_j += loop.tick()
            joule_j += joule_power_w(robot.data.actuator_force) * config.leg_dt_s
            if logging:
                recorder.add_reference(loop)
        if reason is None:
            reason = loop.fall_check()
    result = finish_run(spec, config, loop, recorder, reason, energy_j, time.perf_counter() - start)
    return result, joule_j


def run_job(job: CotJob) -> dict[str, Any]:
    """Run one job; its JSON-ready record (a top-level function, for spawned workers)."""
    from gait_env.studies.envelope import run_metrics

    spec = RunSpec(job.gait, Command(job.speed_m_s, 0.0, job.yaw_rate_rad_s), job.duration_s, job.seed)
    result, joule_j = run_with_joule(spec)
    cot_mech = result.cost_of_transport()
    joule_w = joule_j / result.sim_time_s if result.sim_time_s > 0 else math.nan
    cot_elec = None
    if cot_mech is not None:  # the denominator of RunResult.cost_of_transport, m g |v_mean|
        weight_speed = result.mass_kg * GRAVITY_M_S2 * abs(result.mean_forward_speed_m_s())
        cot_elec = (result.mean_positive_power_w + joule_w) / weight_speed
    metrics = run_metrics(result)
    return json_ready(
        {
            "gait": job.gait,
            "speed_cmd_m_s": job.speed_m_s,
            "yaw_rate_rad_s": job.yaw_rate_rad_s,
            "seed": job.seed,
            "fell": result.fell,
            "fall_reason": result.fall_reason,
            "sim_time_s": result.sim_time_s,
            "mean_speed_m_s": result.mean_forward_speed_m_s(),
            "mean_abs_vx_error_after_ramp_m_s": metrics["mean_abs_vx_error_after_ramp_m_s"],
            "mean_positive_power_w": result.mean_positive_power_w,
            "mean_joule_power_w": joule_w,
            "cot_mechanical": cot_mech,
            "cot_electrical": cot_elec,
            "mpc_failures": result.mpc_failures,
            "mass_kg": result.mass_kg,
            "hip_height_m": result.nominal_height_m,
        }
    )


def jobs(config: CotConfig) -> list[CotJob]:
    """Every run, ordered by gait, speed and start."""
    return [
        CotJob(gait, i, speed, config.yaw_rate_rad_s, seed, config.duration_s)
        for gait in config.gaits
        for i, speed in enumerate(config.speeds_m_s)
        for seed in range(1, config.starts + 1)
    ]


# ---- aggregation ---------------------------------------------------------------------------------


def _spread(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"mean": None, "std": None, "min": None, "max": None}
    return {
        "mean": float(np.mean(values)),
        "std": float(np.std(values, ddof=1)) if len(values) > 1 else None,
        "min": float(np.min(values)),
        "max": float(np.max(values)),
    }


def aggregate(runs: list[dict[str, Any]], speed_m_s: float, config: CotConfig) -> dict[str, Any]:
    """A point's starts in one record: falls, their share and ``status`` (``held``, ``some
    fell``, ``fallen``); per measure the mean, spread (sample std), least and greatest over the
    starts that held; whether the point ``counts`` for the least CoT (see the module docstring)."""
    held = [r for r in runs if not r["fell"] and r["cot_mechanical"] is not None]
    falls = sum(bool(r["fell"]) for r in runs)
    share = falls / len(runs)
    status = "held" if falls == 0 else ("fallen" if not held else "some fell")
    errors = [
        r["mean_abs_vx_error_after_ramp_m_s"]
        for r in held
        if r["mean_abs_vx_error_after_ramp_m_s"] is not None
    ]
    error = float(np.mean(errors)) if errors else None
    tracks = error is not None and error <= config.speed_error_limit_m_s(speed_m_s)
    out: dict[str, Any] = {
        "starts": len(runs),
        "falls": falls,
        "fall_share": share,
        "status": status,
        "mean_speed_m_s": _spread([r["mean_speed_m_s"] for r in held])["mean"],
        "mean_abs_vx_error_after_ramp_m_s": error,
        "tracks_command": tracks,
        "counts": bool(held) and share <= config.max_fall_share + 1e-12 and tracks,
        "joule_share_of_electrical": _spread(
            [r["mean_joule_power_w"] / (r["mean_joule_power_w"] + r["mean_positive_power_w"]) for r in held]
        )["mean"],
    }
    for measure in MEASURES:
        out[measure] = _spread([r[f"cot_{measure}"] for r in held])
    return out


def least_gaits(speeds: Sequence[float], cot: Mapping[str, Sequence[float | None]]) -> list[str | None]:
    """At each speed the gait of least CoT among those with a value there (None: no gait has one).
    ``cot[gait][i]`` is the gait's CoT at ``speeds[i]`` or None where it does not count."""
    out: list[str | None] = []
    for i in range(len(speeds)):
        have = {g: v[i] for g, v in cot.items() if v[i] is not None}
        out.append(min(have, key=have.__getitem__) if have else None)
    return out


def find_crossovers(
    speeds: Sequence[float], cot: Mapping[str, Sequence[float | None]]
) -> list[dict[str, Any]]:
    """Where the least-CoT gait changes along increasing ``speeds`` (see :func:`least_gaits`).

    Between consecutive speeds at which some gait counts, with A least at the lower and B at the
    higher: if both have a CoT at both speeds, the speed where their straight lines meet
    (``method`` ``interpolated``), else the midpoint (``midpoint``). Each entry: ``from``, ``to``,
    ``speed_m_s``, ``bracket_m_s`` (the two speeds) and ``method``.
    """
    order = np.argsort(speeds)
    speeds = [float(speeds[i]) for i in order]
    cot = {g: [v[i] for i in order] for g, v in cot.items()}
    least = least_gaits(speeds, cot)
    present = [i for i, g in enumerate(least) if g is not None]
    crossings = []
    for i, j in itertools.pairwise(present):
        a, b = least[i], least[j]
        if a == b:
            continue
        lo, hi = speeds[i], speeds[j]
        ai, aj, bi, bj = cot[a][i], cot[a][j], cot[b][i], cot[b][j]
        if None not in (ai, aj, bi, bj):
            d_lo, d_hi = ai - bi, aj - bj  # <= 0 and >= 0
            t = 0.5 if d_hi == d_lo else -d_lo / (d_hi - d_lo)
            speed, method = lo + min(max(t, 0.0), 1.0) * (hi - lo), "interpolated"
        else:
            speed, method = 0.5 * (lo + hi), "midpoint"
        crossings.append({"from": a, "to": b, "speed_m_s": speed, "bracket_m_s": [lo, hi], "method": method})
    return crossings


def counted_table(data: Mapping[str, Any], measure: str) -> tuple[list[float], dict[str, list[float | None]]]:
    """(speeds, gait -> mean CoT of ``measure`` per speed, None where the point does not count)."""
    speeds = list(data["settings"]["speeds_m_s"])
    table = {
        gait: [p["aggregate"][measure]["mean"] if p["aggregate"]["counts"] else None for p in entry["points"]]
        for gait, entry in data["gaits"].items()
    }
    return speeds, table


ProgressCallback = Callable[[dict[str, Any]], None]


def run_cot(
    config: CotConfig, workers: int = 1, on_done: ProgressCallback | None = None, source: str | None = None
) -> dict[str, Any]:
    """Run the sweep of ``config`` in ``workers`` processes.

    Returns JSON-ready ``{"settings", "gaits", "least", "crossovers", "env_schedule"}``:
    ``gaits[name]["points"]`` one entry per speed (``speed_cmd_m_s``, ``aggregate``, ``runs`` by
    start); ``least`` per speed the least-CoT gait of each measure; ``crossovers`` per measure
    (:func:`find_crossovers`); ``env_schedule`` the speed schedule of ``configs/transitions.yaml``.
    """
    from gait_env.core.planning.candidates import load_switch_settings
    from gait_env.studies.process_pool import run_in_order

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers = {workers!r} must be a positive integer")
    todo = jobs(config)
    records = run_in_order(run_job, todo, workers, on_done)
    gaits: dict[str, Any] = {}
    for gait in config.gaits:
        mine = [(job, r) for job, r in zip(todo, records, strict=True) if job.gait == gait]
        points = []
        for i, speed in enumerate(config.speeds_m_s):
            runs = [r for job, r in mine if job.point == i]
            points.append({"speed_cmd_m_s": speed, "aggregate": aggregate(runs, speed, config), "runs": runs})
        gaits[gait] = {"points": points}
    hip_height_m = records[0]["hip_height_m"]
    mass_kg = records[0]["mass_kg"]
    settings = {
        "source": source,
        "commit": source_commit(),
        **{k: v for k, v in to_dict(config).items() if k != "quick"},
        "seeds": list(range(1, config.starts + 1)),
        "speed_for_cot": SPEED_FOR_COT,
        "mechanical": MECHANICAL_DEFINITION,
        "electrical": ELECTRICAL_CONVENTION,
        "actuator": {
            "motor_kt_nm_per_a": MOTOR_KT_NM_PER_A,
            "motor_resistance_ohm": MOTOR_RESISTANCE_OHM,
            "gear_ratios_abad_hip_knee": list(GEAR_RATIOS),
            "current_factor": CURRENT_FACTOR,
            "three_phase_loss_factor_not_applied": THREE_PHASE_LOSS_FACTOR,
        },
        "mass_kg": mass_kg,
        "gravity_m_s2": GRAVITY_M_S2,
        "hip_height_m": hip_height_m,
        "hip_height_source": HIP_HEIGHT_SOURCE,
        "controller": to_dict(ControllerConfig()),
    }
    data: dict[str, Any] = {"settings": settings, "gaits": gaits}
    least: list[dict[str, Any]] = [{"speed_cmd_m_s": s} for s in config.speeds_m_s]
    crossovers = {}
    for measure in MEASURES:
        speeds, table = counted_table(data, measure)
        for row, gait in zip(least, least_gaits(speeds, table), strict=True):
            row[measure] = {
                "gait": gait,
                "cot": None if gait is None else table[gait][speeds.index(row["speed_cmd_m_s"])],
            }
        crossovers[measure] = [
            {**c, "froude": float(froude_number(c["speed_m_s"], hip_height_m))}
            for c in find_crossovers(speeds, table)
        ]
    for row in least:
        row["froude"] = float(froude_number(row["speed_cmd_m_s"], hip_height_m))
    schedule = load_switch_settings().schedule
    data["least"] = least
    data["crossovers"] = crossovers
    data["env_schedule"] = {"source": "configs/transitions.yaml", **to_dict(schedule)}
    data["total"] = {"runs": len(records), "falls": sum(bool(r["fell"]) for r in records)}
    return json_ready(data)
