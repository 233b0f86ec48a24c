"""One env episode recorded leg tick by leg tick: what it takes to see why a robot fell.

``gait-env trace`` replays an episode of a ``GaitTransition`` env under a policy and samples,
at every leg tick (the env's frame callback at ``render.fps`` = 500 per simulated second), the
trunk's attitude against its reference, the planned and the measured foot contacts, the MPC's
foot forces against its friction pyramid, the joint torques against their limits and the
forward speed against the command. :mod:`gait_env.plots.trace_plot` draws the last seconds.

Frames and units: forces in the world frame, N; angles in degrees; speeds in the body frame,
m/s. The oracle's tries (closed-loop rollouts in a copy of the simulation) are not sampled:
the env calls no frame callback inside them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gait_env.core.legs import NUM_LEGS

# Samples per simulated second: every leg tick of the default 2 ms (the env's most).
TRACE_FPS = 500.0


@dataclass
class TraceDecision:
    """One decision of the episode: when, from which gait to which, and the phase entered."""

    time_s: float
    current_gait: str
    target_gait: str
    phase: float


@dataclass
class EpisodeTrace:
    """The samples of one episode, n of them, one per leg tick.

    Attributes:
        time_s: (n,) simulated time, s.
        gait: (n,) index into ``gait_names`` of the gait in force.
        gait_names: the gaits seen, in order of first appearance.
        phase: (n,) the gait clock's phase in [0, 1).
        planned: (n, 4) bool, stance in the scheduler's plan (legs FR, FL, HR, HL).
        touching: (n, 4) bool, foot in contact with the ground (MuJoCo).
        rpy_deg: (n, 3) roll, pitch, yaw of the trunk, degrees (the MPC's roll and pitch
            references are 0).
        yaw_error_deg: (n,) yaw less the body reference's yaw, degrees.
        speed_m_s: (n, 3) body-frame linear velocity, m/s.
        command: (n, 3) the episode's command: forward and lateral speed, m/s, yaw rate, rad/s.
        forces_n: (n, 4, 3) the MPC's foot forces the legs apply, world frame, N.
        torque_use: (n, 3) the largest |torque| / limit over the four legs, per joint (ab/ad,
            hip, knee); 1 is saturation.
        decisions: every decision of the episode.
        fell: whether the episode ended in a fall; fall_reason: the env's reason, or "".
        mu: the MPC's friction coefficient.
    """

    time_s: np.ndarray
    gait: np.ndarray
    gait_names: list[str]
    phase: np.ndarray
    planned: np.ndarray
    touching: np.ndarray
    rpy_deg: np.ndarray
    yaw_error_deg: np.ndarray
    speed_m_s: np.ndarray
    command: np.ndarray
    forces_n: np.ndarray
    torque_use: np.ndarray
    decisions: list[TraceDecision] = field(default_factory=list)
    fell: bool = False
    fall_reason: str = ""
    mu: float = 0.0

    @property
    def friction_use(self) -> np.ndarray:
        """(n, 4) each foot's share of the MPC's friction pyramid (:func:`friction_use`)."""
        return friction_use(self.forces_n, self.mu)

    def window(self, start_s: float, end_s: float) -> EpisodeTrace:
        """The samples with ``start_s <= time_s <= end_s`` (decisions in that span too)."""
        keep = (self.time_s >= start_s) & (self.time_s <= end_s)
        arrays = {name: getattr(self, name)[keep] for name in _ARRAY_FIELDS}
        decisions = [d for d in self.decisions if start_s <= d.time_s <= end_s]
        return EpisodeTrace(
            **arrays,
            gait_names=self.gait_names,
            decisions=decisions,
            fell=self.fell,
            fall_reason=self.fall_reason,
            mu=self.mu,
        )

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of everything (arrays as nested lists, NaN as None by the writer)."""
        data: dict[str, Any] = {name: getattr(self, name) for name in _ARRAY_FIELDS}
        data.update(
            friction_use=self.friction_use,
            gait_names=self.gait_names,
            decisions=[vars(d) for d in self.decisions],
            fell=self.fell,
            fall_reason=self.fall_reason,
            mu=self.mu,
        )
        return data


_ARRAY_FIELDS = (
    "time_s",
    "gait",
    "phase",
    "planned",
    "touching",
    "rpy_deg",
    "yaw_error_deg",
    "speed_m_s",
    "command",
    "forces_n",
    "torque_use",
)


# Below this normal force, N, a foot carries nothing: the solver's zeros are 1e-13 N, whose ratio
# means nothing.
MIN_NORMAL_FORCE_N = 1.0


def friction_use(forces_n: np.ndarray, mu: float) -> np.ndarray:
    """(..., 4) max(|f_x|, |f_y|) / (mu f_z) of forces (..., 4, 3), world frame (the MPC's
    pyramid: at most 1 inside it); NaN where f_z < :data:`MIN_NORMAL_FORCE_N`."""
    fz = forces_n[..., 2]
    tangential = np.maximum(np.abs(forces_n[..., 0]), np.abs(forces_n[..., 1]))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(fz >= MIN_NORMAL_FORCE_N, tangential / (mu * fz), np.nan)


class _Recorder:
    """The env's frame callback: appends one row per call."""

    def __init__(self, torque_limits: np.ndarray) -> None:
        self.rows: dict[str, list[Any]] = {name: [] for name in _ARRAY_FIELDS}
        self.gait_names: list[str] = []
        self._limits = torque_limits.reshape(NUM_LEGS, 3)

    def __call__(self, env: Any) -> None:
        robot, controller = env.robot, env.controller
        scheduler = controller.scheduler
        name = scheduler.gait.name
        if name not in self.gait_names:
            self.gait_names.append(name)
        rpy = np.degrees(robot.base_rpy())
        yaw_ref = np.degrees(controller.reference.yaw)
        torque = np.abs(robot.data.actuator_force[: 3 * NUM_LEGS]).reshape(NUM_LEGS, 3)
        row = self.rows
        row["time_s"].append(robot.time)
        row["gait"].append(self.gait_names.index(name))
        row["phase"].append(scheduler.phase)
        row["planned"].append(scheduler.contacts().copy())
        row["touching"].append(robot.feet_in_contact().copy())
        row["rpy_deg"].append(rpy)
        # Wrapped to (-180, 180]: the reference's yaw is unwrapped, the trunk's is not.
        row["yaw_error_deg"].append((rpy[2] - yaw_ref + 180.0) % 360.0 - 180.0)
        row["speed_m_s"].append(robot.base_lin_vel_body().copy())
        row["command"].append(np.asarray(env.command_now(), dtype=float).copy())
        row["forces_n"].append(controller.stance_forces.copy())
        row["torque_use"].append((torque / self._limits).max(axis=0))


def record_episode(env: Any, policy: Any, seed: int) -> EpisodeTrace:
    """Run one episode of ``env`` (a ``gymnasium.make``'d GaitTransition env built with
    ``render.fps`` = :data:`TRACE_FPS`) under ``policy`` (``baselines.selection.policies``: reset(seed),
    predict(obs)) and return its trace. The env is left open."""
    base = env.unwrapped
    recorder = _Recorder(base.robot.torque_limits())
    decisions: list[TraceDecision] = []
    base.set_frame_callback(recorder)
    try:
        policy.reset(seed)
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            decision = _decision(info, int(action))
            obs, _, terminated, truncated, info = env.step(action)
            if decision is not None:
                decisions.append(decision)
            done = terminated or truncated
    finally:
        base.set_frame_callback(None)
    rows = recorder.rows
    arrays = {name: np.asarray(values) for name, values in rows.items()}
    return EpisodeTrace(
        **arrays,
        gait_names=recorder.gait_names,
        decisions=decisions,
        fell=bool(info["fell"]),
        fall_reason=str(info.get("fall_reason") or ""),
        mu=float(base.controller.config.mpc.mu),
    )


def _decision(info: dict[str, Any], action: int) -> TraceDecision | None:
    """The decision ``action`` answers, from the info of the step before it (None: no
    decision pending, as after the last one)."""
    if not info.get("decision"):
        return None
    phases = info["candidate_phases"]
    return TraceDecision(
        float(info["time_s"]), str(info["current_gait"]), str(info["target_gait"]), float(phases[action])
    )
