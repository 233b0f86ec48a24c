"""One episode of an env under a fixed, cycled sequence of actions, for the env tests (not a test module)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def fixed_rollout(
    env: Any, seed: int, actions: Sequence[Any], to_action: Callable[[Any, int], Any] | None = None
) -> tuple[list[Any], list[float], list[dict[str, Any]]]:
    """(observations, rewards, infos) of one episode from ``reset(seed=seed)``, at most 64 steps,
    step k taking ``actions[k % len(actions)]`` (made into the env's action by
    ``to_action(action, k)`` if given)."""
    obs, info = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info]
    for k in range(64):
        action = actions[k % len(actions)]
        if to_action is not None:
            action = to_action(action, k)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            break
    return observations, rewards, infos


def assert_same_rollouts(first: tuple[list, list, list], second: tuple[list, list, list]) -> None:
    """Two :func:`fixed_rollout` results are equal bit for bit: observations, rewards and infos."""
    for a, b in zip(first[0], second[0], strict=True):
        np.testing.assert_array_equal(a, b)
    assert first[1] == second[1]
    for a, b in zip(first[2], second[2], strict=True):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
