"""The golden episodes' recorder and replay check, shared by the GaitTransition and GaitChoice ids.

Not a test module: ``tests/golden_episodes.py`` and ``tests/gait_choice_golden.py`` record their
ids' episodes with :func:`record_episode` and write them with :func:`write_golden`;
``tests/test_golden_episodes.py`` and ``tests/test_gait_choice_golden.py`` replay them and check
them with :func:`assert_replays_as_recorded` (to :data:`TOLERANCE`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

# Episode seeds outside every split of configs/evaluation.yaml: the golden episodes pin the env,
# they are not results.
GOLDEN_SEEDS: tuple[int, ...] = (424_242, 424_243, 424_244)
POLICIES: tuple[str, ...] = ("argmin", "random")
# A replayed episode's rewards, return and final observation equal the recorded ones to this.
TOLERANCE = 1e-9


def record_episode(
    env_id: str, seed: int, policy: str, argmin_selector: Callable[[Any], Any]
) -> dict[str, Any]:
    """One whole episode of ``env_id`` from ``reset(seed=seed)`` under ``policy`` (argmin: the
    selector ``argmin_selector(env)``, or random actions from ``numpy.random.default_rng(seed)``):
    its actions, rewards, return, ending and final observation, as JSON-ready lists."""
    env = gymnasium.make(env_id)
    try:
        obs, _ = env.reset(seed=seed)
        argmin = argmin_selector(env)
        rng = np.random.default_rng(seed)
        actions: list[int] = []
        rewards: list[float] = []
        done = False
        while not done:
            if policy == "argmin":
                action = int(argmin.predict(obs)[0])
            else:
                action = int(rng.integers(env.action_space.n))
            obs, reward, terminated, truncated, _ = env.step(action)
            actions.append(action)
            rewards.append(float(reward))
            done = terminated or truncated
        return {
            "env_id": env_id,
            "seed": seed,
            "policy": policy,
            "actions": actions,
            "rewards": rewards,
            "return": float(np.sum(rewards)),
            "terminated": bool(terminated),
            "final_observation": [float(x) for x in obs],
        }
    finally:
        env.close()


def record_all(
    env_ids: Iterable[str], record: Callable[[str, int, str], dict[str, Any]]
) -> list[dict[str, Any]]:
    """Every golden episode: each of ``env_ids`` x ``POLICIES`` x ``GOLDEN_SEEDS``, by ``record``."""
    from gait_env.envs import register_envs

    register_envs()
    return [
        record(env_id, seed, policy) for env_id in env_ids for policy in POLICIES for seed in GOLDEN_SEEDS
    ]


def write_golden(golden_file: Path, records: Callable[[], list[dict[str, Any]]]) -> int:
    """Write ``records()`` (recorded on one BLAS thread) to ``golden_file``, atomically; 0."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    episodes = records()
    golden_file.parent.mkdir(parents=True, exist_ok=True)
    tmp = golden_file.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(episodes, indent=1) + "\n")
    tmp.replace(golden_file)
    print(f"wrote {len(episodes)} episodes to {golden_file}")
    return 0


def assert_golden_covers(golden: list[dict[str, Any]], env_ids: Iterable[str]) -> None:
    """``golden`` holds exactly ``env_ids`` x ``POLICIES`` x ``GOLDEN_SEEDS``, and is not trivial:
    several decisions an episode, and argmin's and random actions differ somewhere."""
    pinned = {(r["env_id"], r["policy"], r["seed"]) for r in golden}
    assert pinned == {(e, p, s) for e in env_ids for p in POLICIES for s in GOLDEN_SEEDS}
    assert all(len(r["actions"]) >= 3 for r in golden)
    argmin = {(r["env_id"], r["seed"]): r["actions"] for r in golden if r["policy"] == "argmin"}
    rand = {(r["env_id"], r["seed"]): r["actions"] for r in golden if r["policy"] == "random"}
    assert any(argmin[k] != rand[k] for k in argmin)


def assert_replays_as_recorded(replay: dict[str, Any], golden: dict[str, Any], bump: str) -> None:
    """``replay`` equals the recorded ``golden`` episode: the same actions and ending, rewards,
    return and final observation to :data:`TOLERANCE`; each failure says ``bump`` (formatted with
    the env id and what changed)."""
    env_id = golden["env_id"]
    assert replay["actions"] == golden["actions"], bump.format(env_id=env_id, what="the actions")
    assert replay["terminated"] == golden["terminated"], bump.format(env_id=env_id, what="the ending")
    for key, what in (("rewards", "the rewards"), ("final_observation", "the final observation")):
        np.testing.assert_allclose(
            replay[key], golden[key], rtol=0, atol=TOLERANCE, err_msg=bump.format(env_id=env_id, what=what)
        )
    assert abs(replay["return"] - golden["return"]) <= TOLERANCE, bump.format(
        env_id=env_id, what="the return"
    )
