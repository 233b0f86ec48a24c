"""Seeded episodes of the registered GaitChoice ids, recorded for the golden test.

Not a test module: ``tests/test_gait_choice_golden.py`` replays these episodes and compares them
with ``tests/golden/gait_choice_episodes.json``; running this file writes that JSON anew::

    python tests/gait_choice_golden.py

Regenerate it only together with a new env version (the env card's "Version History",
:class:`gait_env.envs.choice.gait_choice.GaitChoiceEnv`): a golden file rewritten under the same id
breaks the id's promise.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

GOLDEN_FILE = Path(__file__).parent / "golden" / "gait_choice_episodes.json"
# Episode seeds outside every split of configs/evaluation.yaml (the test checks it): the golden
# episodes pin the env, they are not results.
GOLDEN_SEEDS: tuple[int, ...] = (424_242, 424_243, 424_244)
POLICIES: tuple[str, ...] = ("argmin", "random")


def record_episode(env_id: str, seed: int, policy: str) -> dict[str, Any]:
    """One whole episode of ``env_id`` from ``reset(seed=seed)`` under ``policy`` (the GaitChoice
    argmin selector, or random gait actions from ``numpy.random.default_rng(seed)``): its
    actions, rewards, return, ending and final observation, as JSON-ready lists."""
    from baselines.selection.choice_selectors import ArgminSelector

    env = gymnasium.make(env_id)
    try:
        obs, _ = env.reset(seed=seed)
        argmin = ArgminSelector(env)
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


def record_all() -> list[dict[str, Any]]:
    """Every golden episode: each GaitChoice id x ``POLICIES`` x ``GOLDEN_SEEDS``."""
    from gait_env.envs import CHOICE_ENV_IDS, register_envs

    register_envs()
    return [
        record_episode(env_id, seed, policy)
        for env_id in CHOICE_ENV_IDS
        for policy in POLICIES
        for seed in GOLDEN_SEEDS
    ]


def main() -> int:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    records = record_all()
    GOLDEN_FILE.parent.mkdir(parents=True, exist_ok=True)
    tmp = GOLDEN_FILE.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(records, indent=1) + "\n")
    tmp.replace(GOLDEN_FILE)
    print(f"wrote {len(records)} episodes to {GOLDEN_FILE}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.exit(main())
