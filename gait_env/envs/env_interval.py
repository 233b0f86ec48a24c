"""What the env accounts between two stops of the simulation, and the reward and info made of it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gait_env.control.closed_loop import LoopSnapshot
from gait_env.core.gait.gaits import Gait
from gait_env.core.planning.candidates import CandidateResult
from gait_env.envs.env_config import RewardConfig
from gait_env.envs.episodes import CommandProfile

# Below this travelled distance an interval's cost of transport is computed over this, m.
MIN_COT_DISTANCE_M = 1e-3


@dataclass
class Interval:
    """What happened between two stops of the simulation (sums over MPC steps and ticks)."""

    cost_tracking: float = 0.0
    cost_force: float = 0.0
    mpc_steps: int = 0
    energy_j: float = 0.0
    distance_m: float = 0.0
    fell: bool = False
    fall_reason: str | None = None
    profile_end: bool = False
    decision: bool = False
    mpc_failures: int = 0
    mpc_ms: list[float] = field(default_factory=list)

    @property
    def stopped(self) -> bool:
        """Whether the simulation stopped here: a fall, the profile's end or a decision point."""
        return self.fell or self.profile_end or self.decision


@dataclass
class EnvSnapshot:
    """Everything needed to put the env back where it was (see :meth:`GaitTransitionEnv.snapshot`)."""

    loop: LoopSnapshot
    last_switch_s: float
    prev_pos_xy: np.ndarray
    pending: Decision | None
    # The episode's command profile (never changed in place, so held, not copied); None keeps
    # the env's. Carried so that an env of the same config can take the snapshot up mid-episode
    # (the oracle's workers: :mod:`gait_env.envs.portable_snapshot`).
    profile: CommandProfile | None = None


@dataclass
class Decision:
    """A decision point: switch from ``current`` to ``target`` at one of the candidate phases."""

    current: Gait
    target: Gait
    phases: np.ndarray
    results: list[CandidateResult] | None = None
    eval_ms: float = 0.0


def reward_terms(interval: Interval, cfg: RewardConfig, time_left_s: float) -> tuple[float, dict[str, float]]:
    """The reward of an interval and its terms (the env card's Reward); ``time_left_s`` is the
    command profile's simulated time left, s."""
    terms = {
        "reward_tracking": -cfg.tracking_weight * interval.cost_tracking,
        "reward_force": -cfg.force_weight * interval.cost_force,
        "reward_fall": -(cfg.fall_penalty + cfg.fall_penalty_per_s * time_left_s) if interval.fell else 0.0,
    }
    return float(sum(terms.values())), terms


def interval_info(interval: Interval, mpc_dt_s: float, weight_n: float) -> dict[str, Any]:
    """The interval's ``info`` keys; ``weight_n`` is the robot's weight m g, N."""
    return {
        "cost_tracking": interval.cost_tracking,
        "cost_force": interval.cost_force,
        "interval_s": interval.mpc_steps * mpc_dt_s,
        "mpc_steps": interval.mpc_steps,
        "energy_j": interval.energy_j,
        "distance_m": interval.distance_m,
        "cost_of_transport": interval.energy_j / (weight_n * max(interval.distance_m, MIN_COT_DISTANCE_M)),
        "mpc_failures": interval.mpc_failures,
        "mpc_solves": len(interval.mpc_ms),
        "fell": interval.fell,
        "fall_reason": interval.fall_reason or "",
        "profile_end": interval.profile_end,
    }
