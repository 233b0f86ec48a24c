"""The env's spaces: the observation's bounds and vector, and the action's check."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces

if TYPE_CHECKING:
    from gait_env.core.gait.scheduler import GaitScheduler
    from gait_env.sim.robot import MiniCheetah

# Observation bounds (the observation is clipped to them; only a robot in a wild fall reaches them).
_ANGLE_BOUND = np.pi
HEIGHT_BOUND_M = 2.0
LIN_VEL_BOUND_M_S = 20.0
ANG_VEL_BOUND_RAD_S = 50.0
COMMAND_BOUND = 10.0


def observation_space(num_gaits: int, num_candidates: int, observe_costs: bool) -> spaces.Box:
    """The Box of the env card's observation table (float32)."""
    h, a, v, w, c = HEIGHT_BOUND_M, _ANGLE_BOUND, LIN_VEL_BOUND_M_S, ANG_VEL_BOUND_RAD_S, COMMAND_BOUND
    low = [-h, -a, -a] + [-v] * 3 + [-w] * 3 + [-c] * 3 + [0.0] * (2 * num_gaits) + [-1.0, -1.0] + [0.0] * 4
    high = [h, a, a] + [v] * 3 + [w] * 3 + [c] * 3 + [1.0] * (2 * num_gaits) + [1.0, 1.0] + [1.0] * 4
    if observe_costs:
        low += [0.0] * num_candidates
        high += [1.0] * num_candidates
    return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)


def fill_robot_state(
    obs: np.ndarray, robot: MiniCheetah, scheduler: GaitScheduler, command: np.ndarray, tail: int
) -> None:
    """Write the robot's entries into ``obs`` (shared by the GaitTransition and GaitChoice envs):
    0-11 the trunk height, roll and pitch, body velocities and ``command`` (3,); from ``tail``
    (after the gait one-hots) the gait clock's sin and cos and the four feet's contacts."""
    obs[0] = robot.base_pos_world()[2]
    obs[1:3] = robot.base_rpy()[:2]
    obs[3:6] = robot.base_lin_vel_body()
    obs[6:9] = robot.base_ang_vel_body()
    obs[9:12] = command
    angle = 2.0 * np.pi * scheduler.phase
    obs[tail : tail + 2] = np.sin(angle), np.cos(angle)
    obs[tail + 2 : tail + 6] = robot.feet_in_contact()


def observe(
    space: spaces.Box,
    robot: MiniCheetah,
    scheduler: GaitScheduler,
    command: np.ndarray,
    current_index: int,
    target_index: int,
    num_gaits: int,
    costs: Callable[[], np.ndarray] | None,
) -> np.ndarray:
    """The observation vector (the env card's table), clipped to ``space``.

    ``command`` is (3,) the command now; ``costs`` gives the (K,) predicted candidate costs when
    the observation carries them (None: it does not, or there is no decision pending).
    """
    obs = np.zeros(space.shape, dtype=np.float32)
    i = 12 + 2 * num_gaits
    fill_robot_state(obs, robot, scheduler, command, i)
    obs[12 + current_index] = 1.0
    obs[12 + num_gaits + target_index] = 1.0
    if costs is not None:
        obs[i + 6 :] = normalized_costs(costs())
    # Bounded entries stay in the space even in a wild fall.
    return np.clip(obs, space.low, space.high)


def check_action(action: Any, num_candidates: int) -> int:
    """``action`` as an int in [0, num_candidates); anything else raises ValueError naming it."""
    value = action
    if isinstance(value, np.ndarray) and value.size == 1 and np.issubdtype(value.dtype, np.integer):
        value = value.reshape(()).item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(
            f"invalid action {action!r}: expected an integer in [0, {num_candidates - 1}] "
            f"(Discrete({num_candidates}))"
        )
    if not 0 <= int(value) < num_candidates:
        raise ValueError(
            f"invalid action {int(value)}: expected an integer in [0, {num_candidates - 1}] "
            f"(Discrete({num_candidates}))"
        )
    return int(value)


def normalized_costs(costs: np.ndarray) -> np.ndarray:
    """(K,) costs mapped to [0, 1]: (c - min) / (max - min + 1e-9) over the finite ones; non-finite -> 1."""
    costs = np.asarray(costs, dtype=float)
    finite = np.isfinite(costs)
    out = np.ones_like(costs)
    if finite.any():
        low, high = costs[finite].min(), costs[finite].max()
        out[finite] = (costs[finite] - low) / (high - low + 1e-9)
    return out
