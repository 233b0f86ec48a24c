"""The GaitChoice env's spaces (observation bounds and vector, the action's check) and its reward."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces

from gait_env.envs.choice.gait_choice_config import ChoiceRewardConfig, EnergyMeasure
from gait_env.envs.env_spaces import (
    _ANGLE_BOUND,
    ANG_VEL_BOUND_RAD_S,
    COMMAND_BOUND,
    HEIGHT_BOUND_M,
    LIN_VEL_BOUND_M_S,
    fill_robot_state,
    normalized_costs,
)

if TYPE_CHECKING:
    from gait_env.core.gait.scheduler import GaitScheduler
    from gait_env.envs.choice.choice_simulator import ChoiceInterval
    from gait_env.sim.robot import MiniCheetah

KEEP = 0  # the gait action that keeps the running gait; 1 + i switches to gait i


def observation_space(num_gaits: int, observe_costs: bool) -> spaces.Box:
    """The Box of the env card's observation table (float32): 18 + G entries, + G with the costs."""
    h, a, v, w, c = HEIGHT_BOUND_M, _ANGLE_BOUND, LIN_VEL_BOUND_M_S, ANG_VEL_BOUND_RAD_S, COMMAND_BOUND
    low = [-h, -a, -a] + [-v] * 3 + [-w] * 3 + [-c] * 3 + [0.0] * num_gaits + [-1.0, -1.0] + [0.0] * 4
    high = [h, a, a] + [v] * 3 + [w] * 3 + [c] * 3 + [1.0] * num_gaits + [1.0, 1.0] + [1.0] * 4
    if observe_costs:
        low += [0.0] * num_gaits
        high += [1.0] * num_gaits
    return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)


def action_space(num_gaits: int, num_candidates: int, choose_phase: bool) -> spaces.Space:
    """Discrete(1 + G): keep, or switch to gait i (1 + i); with ``choose_phase``,
    MultiDiscrete([1 + G, K]): that and the entry phase's grid index."""
    if choose_phase:
        return spaces.MultiDiscrete([1 + num_gaits, num_candidates])
    return spaces.Discrete(1 + num_gaits)


def observe(
    space: spaces.Box,
    robot: MiniCheetah,
    scheduler: GaitScheduler,
    command: np.ndarray,
    current_index: int,
    num_gaits: int,
    costs: np.ndarray | None,
) -> np.ndarray:
    """The observation vector (the env card's table), clipped to ``space``; ``costs`` (G,) the
    predicted cost of each gait (None: not observed, or no decision pending: zeros)."""
    obs = np.zeros(space.shape, dtype=np.float32)
    i = 12 + num_gaits
    fill_robot_state(obs, robot, scheduler, command, i)
    obs[12 + current_index] = 1.0
    if costs is not None:
        obs[i + 6 :] = normalized_costs(costs)
    return np.clip(obs, space.low, space.high)


def _index(value: Any, size: int, what: str, space: str) -> int:
    if isinstance(value, np.ndarray) and value.size == 1 and np.issubdtype(value.dtype, np.integer):
        value = value.reshape(()).item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"invalid {what} {value!r}: expected an integer in [0, {size - 1}] ({space})")
    if not 0 <= int(value) < size:
        raise ValueError(f"invalid {what} {int(value)}: expected an integer in [0, {size - 1}] ({space})")
    return int(value)


def check_action(
    action: Any, num_gaits: int, num_candidates: int, choose_phase: bool
) -> tuple[int, int | None]:
    """(gait action, phase index or None) of ``action``; anything else raises ValueError naming it."""
    if not choose_phase:
        return _index(action, 1 + num_gaits, "action", f"Discrete({1 + num_gaits})"), None
    space = f"MultiDiscrete([{1 + num_gaits}, {num_candidates}])"
    pair = np.asarray(action)
    if pair.shape != (2,) or not np.issubdtype(pair.dtype, np.integer):
        raise ValueError(f"invalid action {action!r}: expected two integers ({space})")
    gait = _index(pair[0].item(), 1 + num_gaits, "gait action", space)
    return gait, _index(pair[1].item(), num_candidates, "phase action", space)


def reward_terms(
    interval: ChoiceInterval, cfg: ChoiceRewardConfig, time_left_s: float
) -> tuple[float, dict[str, float]]:
    """The reward of an interval and its terms (the env card's Reward); ``time_left_s`` is the
    command profile's simulated time left, s."""
    energy_j = interval.energy_j
    if cfg.energy_measure is EnergyMeasure.ELECTRICAL:
        energy_j += interval.joule_j
    terms = {
        "reward_tracking": -cfg.tracking_weight * interval.cost_tracking,
        "reward_energy": -cfg.effective_energy_weight * energy_j,
        "reward_fall": -(cfg.fall_penalty + cfg.fall_penalty_per_s * time_left_s) if interval.fell else 0.0,
    }
    return float(sum(terms.values())), terms
