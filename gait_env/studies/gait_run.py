"""The closed-loop runner: one gait at one commanded velocity in MuJoCo, logged and summarised.

:func:`run_gait` builds the robot and the :class:`LocomotionController`, ticks
the loop for the spec's duration (or until the robot falls) and returns a
:class:`RunResult` with the logs (one row per MPC step by default), the MPC timing
and a JSON-ready :meth:`RunResult.summary`.

Logged quantities (n rows; world frame unless named ``body``):
    time_s (n,) s; rpy (n, 3) rad (yaw unwrapped); pos (n, 3) m; ang_vel_world (n, 3)
    rad/s; lin_vel_world, lin_vel_body (n, 3) m/s; and the reference at the same
    step: rpy_ref, pos_ref, ang_vel_ref, lin_vel_ref (n, 3); planned contacts (n, 4)
    from the scheduler, actual foot contacts (n, 4) from MuJoCo, and the stance forces
    the MPC commanded (n, 4, 3) N (the ground's force on each foot).

A fall ends the run (see :mod:`gait_env.control.closed_loop`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from gait_env._moved import renamed
from gait_env.config_loader import check_range, check_seed
from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import get_gait
from gait_env.core.legs import NUM_LEGS
from gait_env.core.planning.reference import Command
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.errors import ConfigError
from gait_env.io import json_ready

MAX_DURATION_S = 3600.0
MAX_SPEED_X_M_S = 4.0
MAX_SPEED_Y_M_S = 2.0
MAX_YAW_RATE_RAD_S = 4.0
# Tracking statistics leave out the start (the reference ramps up, the gait settles).
SETTLE_S = 1.0
# Below this mean forward speed the cost of transport is not reported.
MIN_COT_SPEED_M_S = 0.05


def check_start_count(name: str, starts: int, most: int) -> None:
    """A study's perturbed starts per point: an integer in [1, ``most``] (a ConfigError names it)."""
    if isinstance(starts, bool) or not isinstance(starts, int) or not 1 <= starts <= most:
        raise ConfigError(f"{name} = {starts!r} must be an integer in [1, {most}]")


def check_run_duration(name: str, duration_s: float, note: str = "") -> None:
    """A study's simulated time per run: in (SETTLE_S, MAX_DURATION_S] s (a ConfigError names it,
    with ``note`` after the range)."""
    try:
        ok = SETTLE_S < duration_s <= MAX_DURATION_S
    except TypeError:
        ok = False
    if not ok:
        raise ConfigError(
            f"{name} = {duration_s!r} must be a number of seconds in ({SETTLE_S:g}, {MAX_DURATION_S:g}]{note}"
        )


@dataclass(frozen=True)
class RunSpec:
    """What to run.

    Attributes:
        gait: name of a gait in the library (``configs/gaits.yaml``).
        command: the velocity command (a :class:`Command`, or a tuple (vx, vy, yaw_rate)).
        duration_s: simulated time, s, in (0, 3600].
        seed: 0 starts at the exact home pose; any other seed perturbs the initial joint
            angles (+-0.02 rad) and base velocity (+-0.05 m/s) with ``default_rng(seed)``.
    """

    gait: str
    command: Command = field(default_factory=Command)
    duration_s: float = 10.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.command, Command):
            try:
                object.__setattr__(self, "command", Command(*map(float, self.command)))
            except (TypeError, ValueError):
                raise ConfigError(
                    f"command must be a Command or (vx, vy, yaw_rate), got {self.command!r}"
                ) from None
        get_gait(self.gait)
        if not self.duration_s > 0:
            raise ConfigError(f"duration_s = {self.duration_s!r} must be positive")
        check_range("duration_s", self.duration_s, 0.0, MAX_DURATION_S)
        check_range("speed (vx)", self.command.vx, -MAX_SPEED_X_M_S, MAX_SPEED_X_M_S)
        check_range("lateral speed (vy)", self.command.vy, -MAX_SPEED_Y_M_S, MAX_SPEED_Y_M_S)
        check_range("yaw_rate", self.command.yaw_rate, -MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S)
        check_seed("seed", self.seed)


@dataclass
class RunLog:
    """Per-step logs of a run (see the module docstring for shapes, frames and units)."""

    time_s: np.ndarray
    rpy: np.ndarray
    pos: np.ndarray
    ang_vel_world: np.ndarray
    lin_vel_world: np.ndarray
    lin_vel_body: np.ndarray
    rpy_ref: np.ndarray
    pos_ref: np.ndarray
    ang_vel_ref: np.ndarray
    lin_vel_ref: np.ndarray
    contacts_planned: np.ndarray
    contacts_actual: np.ndarray
    stance_forces: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    def arrays(self) -> dict[str, np.ndarray]:
        """The logs by name."""
        return dict(vars(self))


class Recorder:
    """Lists of log rows, turned into a :class:`RunLog` at the end."""

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray | float]] = {name: [] for name in RunLog.__dataclass_fields__}

    def add(self, **values: np.ndarray | float) -> None:
        for name, value in values.items():
            self.rows[name].append(value)

    def add_state(self, loop: ClosedLoop) -> None:
        """The measured half of a row (call at an MPC-step boundary, after the fall check)."""
        robot, controller = loop.robot, loop.controller
        rpy = robot.base_rpy()
        rpy[2] = controller.reference.unwrap_yaw(rpy[2])
        self.add(
            time_s=robot.time,
            rpy=rpy,
            pos=robot.base_pos_world(),
            ang_vel_world=robot.base_ang_vel_world(),
            lin_vel_world=robot.base_lin_vel_world(),
            lin_vel_body=robot.base_lin_vel_body(),
            contacts_planned=controller.scheduler.contacts().copy(),
            contacts_actual=robot.feet_in_contact(),
        )

    def add_reference(self, loop: ClosedLoop) -> None:
        """The reference half of a row: the reference and forces of the MPC step just taken."""
        controller = loop.controller
        ref = controller.reference
        self.add(
            rpy_ref=np.array([0.0, 0.0, ref.yaw]),
            pos_ref=np.array([ref.pos_xy[0], ref.pos_xy[1], controller.nominal_height_m]),
            ang_vel_ref=np.array([0.0, 0.0, ref.yaw_rate]),
            lin_vel_ref=ref.vel_world(),
            stance_forces=controller.stance_forces.copy(),
        )

    def finish(self) -> RunLog:
        n = min(len(v) for v in self.rows.values())
        shapes = {
            "contacts_planned": (NUM_LEGS,),
            "contacts_actual": (NUM_LEGS,),
            "stance_forces": (NUM_LEGS, 3),
        }
        arrays = {}
        for name, rows in self.rows.items():
            if n:
                arrays[name] = np.array(rows[:n])
            else:
                shape = (0, *shapes.get(name, () if name == "time_s" else (3,)))
                arrays[name] = np.zeros(shape, dtype=bool if name.startswith("contacts") else float)
        return RunLog(**arrays)


@dataclass
class RunResult:
    """Outcome of :func:`run_gait`.

    Attributes:
        spec: what was run.
        solver: the MPC's QP solver.
        log: the per-step logs.
        fell: whether the run ended in a fall.
        fall_reason: why (``"tilt"``, ``"height"``, ``"trunk contact"``), or None.
        sim_time_s: simulated time, s (up to the fall).
        wall_time_s: wall-clock time of the loop, s.
        mass_kg: robot mass, kg.
        nominal_height_m: trunk height the controller holds, m.
        mean_positive_power_w: mean over the run of sum_joints max(tau * qdot, 0), W.
        mpc_ms, mpc_build_ms, mpc_qp_ms: (k,) per-MPC-step times, ms (build + solve, build, solve).
        mpc_failures, mpc_solves: QP solves that failed, and all of them.
    """

    spec: RunSpec
    solver: str
    log: RunLog
    fell: bool
    fall_reason: str | None
    sim_time_s: float
    wall_time_s: float
    mass_kg: float
    nominal_height_m: float
    mean_positive_power_w: float
    mpc_ms: np.ndarray
    mpc_build_ms: np.ndarray
    mpc_qp_ms: np.ndarray
    mpc_failures: int
    mpc_solves: int

    def settled(self) -> np.ndarray:
        """(n,) bool: log rows after the first :data:`SETTLE_S` s."""
        return self.log.time_s >= SETTLE_S

    def mean_forward_speed_m_s(self) -> float:
        """Mean body-frame forward speed over the whole run, m/s (nan without logs)."""
        v = self.log.lin_vel_body[:, 0]
        return float(np.mean(v)) if len(v) else math.nan

    def cost_of_transport(self) -> float | None:
        """Mean positive mechanical power / (m g |v_mean|); None after a fall or when
        |v_mean| < 0.05 m/s."""
        v = self.mean_forward_speed_m_s()
        if self.fell or not abs(v) >= MIN_COT_SPEED_M_S:
            return None
        return self.mean_positive_power_w / (self.mass_kg * GRAVITY_M_S2 * abs(v))

    def summary(self) -> dict[str, Any]:
        """JSON-ready statistics of the run (nan becomes None)."""
        log, cmd = self.log, self.spec.command
        settled = self.settled()

        def settled_mean(values: np.ndarray) -> float:
            return float(np.mean(values[settled])) if settled.any() else math.nan

        tilt_deg = np.degrees(np.arccos(np.clip(np.cos(log.rpy[:, 0]) * np.cos(log.rpy[:, 1]), -1.0, 1.0)))
        summary = {
            "gait": self.spec.gait,
            "speed_cmd": cmd.vx,
            "lateral_cmd": cmd.vy,
            "yaw_rate_cmd": cmd.yaw_rate,
            "duration_s": self.sim_time_s,
            "duration_cmd_s": self.spec.duration_s,
            "fell": self.fell,
            "fall_reason": self.fall_reason,
            "mean_speed": settled_mean(log.lin_vel_body[:, 0]),
            "mean_speed_error": settled_mean(np.abs(log.lin_vel_body[:, 0] - cmd.vx)),
            "mean_lateral_error": settled_mean(np.abs(log.lin_vel_body[:, 1] - cmd.vy)),
            "mean_yaw_rate_error": settled_mean(np.abs(log.ang_vel_world[:, 2] - cmd.yaw_rate)),
            "mean_height_m": settled_mean(log.pos[:, 2]),
            "nominal_height_m": self.nominal_height_m,
            "max_tilt_deg": float(np.max(tilt_deg)) if len(tilt_deg) else math.nan,
            "mpc_solve_ms": {"median": _percentile(self.mpc_ms, 50), "p95": _percentile(self.mpc_ms, 95)},
            "mpc_build_ms": _percentile(self.mpc_build_ms, 50),
            "mpc_qp_ms": _percentile(self.mpc_qp_ms, 50),
            "mpc_failures": self.mpc_failures,
            "mpc_solves": self.mpc_solves,
            "real_time_factor": self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.nan,
            "wall_time_s": self.wall_time_s,
            "mean_positive_power_w": self.mean_positive_power_w,
            "cost_of_transport": self.cost_of_transport(),
            "mass_kg": self.mass_kg,
            "seed": int(self.spec.seed),
            "solver": self.solver,
        }
        return json_ready(summary)


def _percentile(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else math.nan


def run_gait(
    spec: RunSpec,
    config: ControllerConfig | None = None,
    progress: Callable[[float], None] | None = None,
    log_every_ticks: int | None = None,
) -> RunResult:
    """Run ``spec`` under the locomotion controller and log it.

    Args:
        spec: gait, command, duration and seed.
        config: controller settings (defaults if None).
        progress: called with the simulated time so far, s, at every logged row and once at the
            end (the command draws a bar with it; the library prints nothing).
        log_every_ticks: log every this many leg-control ticks (default: every MPC step).

    Returns:
        The logs and statistics; a fall ends the run early with ``fell=True``.
    """
    config = config or ControllerConfig()
    log_every = config.mpc_every_ticks if log_every_ticks is None else int(log_every_ticks)
    if log_every < 1:
        raise ConfigError(f"log_every_ticks = {log_every_ticks!r} must be at least 1")
    loop = ClosedLoop(spec.gait, config, spec.seed, spec.command)
    robot = loop.robot
    n_ticks = round(spec.duration_s / config.leg_dt_s)
    recorder = Recorder()
    reason = None
    energy_j = 0.0
    start = time.perf_counter()
    with threadpool_limits(1):
        for tick in range(n_ticks):
            logging = tick % log_every == 0
            if logging:
                # The row and the fall check describe one instant.
                reason = loop.fall_check()
                if reason is not None:
                    break
                recorder.add_state(loop)
            energy_j += loop.tick()
            if logging:
                # The reference and the forces of the MPC step taken in this tick (at the row's time).
                recorder.add_reference(loop)
                if progress is not None:
                    progress(robot.time)
        if reason is None:
            reason = loop.fall_check()
    wall_s = time.perf_counter() - start
    sim_time_s = loop.ticks * config.leg_dt_s
    if progress is not None:
        progress(sim_time_s)
    return finish_run(spec, config, loop, recorder, reason, energy_j, wall_s)


def finish_run(
    spec: RunSpec,
    config: ControllerConfig,
    loop: ClosedLoop,
    recorder: Recorder,
    reason: str | None,
    energy_j: float,
    wall_s: float,
) -> RunResult:
    """The RunResult of a finished run loop: its log, fall, times, mean positive power and the
    controller's MPC statistics (shared with loops that add their own per-tick sums, such as
    :func:`gait_env.studies.cost_of_transport.run_with_joule`)."""
    controller = loop.controller
    sim_time_s = loop.ticks * config.leg_dt_s
    stats = controller.stats
    return RunResult(
        spec=spec,
        solver=config.mpc.solver,
        log=recorder.finish(),
        fell=reason is not None,
        fall_reason=reason,
        sim_time_s=sim_time_s,
        wall_time_s=wall_s,
        mass_kg=controller.mass_kg,
        nominal_height_m=controller.nominal_height_m,
        mean_positive_power_w=energy_j / sim_time_s if sim_time_s > 0 else math.nan,
        mpc_ms=np.asarray(stats.mpc_ms),
        mpc_build_ms=np.asarray(stats.mpc_build_ms),
        mpc_qp_ms=np.asarray(stats.mpc_solve_ms),
        mpc_failures=stats.mpc_failures,
        mpc_solves=stats.mpc_solves,
    )


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
