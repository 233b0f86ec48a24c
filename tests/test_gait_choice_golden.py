"""The GaitChoice ids are frozen: seeded episodes replay as recorded, to 1e-9.

``tests/golden/gait_choice_episodes.json`` holds argmin's and random actions' whole episodes of
both GaitChoice ids (written by ``python tests/gait_choice_golden.py``). A failure here means a
change altered a seeded episode: that is a new env version. Bump the ids in
``gait_env/envs/__init__.py``, add the version to the env card's "Version History", regenerate
the golden file, and re-evaluate the baselines under the new id. Do not regenerate the file
under the old id.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from gait_choice_golden import GOLDEN_FILE, GOLDEN_SEEDS, POLICIES, record_episode

from gait_env.envs import CHOICE_ENV_IDS
from gait_env.envs.seed_splits import SeedRange, load_splits

TOLERANCE = 1e-9
BUMP = (
    "a seeded episode of {env_id} changed ({what}): this change needs a new env version "
    "(bump the id in gait_env/envs/__init__.py, add it to the env card's Version History, "
    "regenerate tests/golden/gait_choice_episodes.json, re-evaluate the baselines)"
)

GOLDEN = json.loads(GOLDEN_FILE.read_text())


def test_golden_file_covers_both_ids_on_seeds_outside_every_split():
    pinned = {(r["env_id"], r["policy"], r["seed"]) for r in GOLDEN}
    assert pinned == {(e, p, s) for e in CHOICE_ENV_IDS for p in POLICIES for s in GOLDEN_SEEDS}
    splits = load_splits()
    for seed in GOLDEN_SEEDS:
        for name in ("train", "validation", "test", "controller_tuning"):
            assert not getattr(splits, name).overlaps(SeedRange(seed, 1)), (seed, name)
    # The episodes are not trivial: several decisions, switches, falls and whole episodes, and
    # argmin and random differ.
    assert all(len(r["actions"]) >= 3 for r in GOLDEN)
    assert any(a != 0 for r in GOLDEN for a in r["actions"])
    assert {r["terminated"] for r in GOLDEN} == {True, False}
    argmin = {(r["env_id"], r["seed"]): r["actions"] for r in GOLDEN if r["policy"] == "argmin"}
    rand = {(r["env_id"], r["seed"]): r["actions"] for r in GOLDEN if r["policy"] == "random"}
    assert any(argmin[k] != rand[k] for k in argmin)


@pytest.mark.parametrize("golden", GOLDEN, ids=lambda r: f"{r['env_id']}-{r['policy']}-{r['seed']}")
def test_seeded_episode_replays_as_recorded(golden):
    replay = record_episode(golden["env_id"], golden["seed"], golden["policy"])
    env_id = golden["env_id"]
    assert replay["actions"] == golden["actions"], BUMP.format(env_id=env_id, what="the actions")
    assert replay["terminated"] == golden["terminated"], BUMP.format(env_id=env_id, what="the ending")
    np.testing.assert_allclose(
        replay["rewards"],
        golden["rewards"],
        rtol=0,
        atol=TOLERANCE,
        err_msg=BUMP.format(env_id=env_id, what="the rewards"),
    )
    assert abs(replay["return"] - golden["return"]) <= TOLERANCE, BUMP.format(
        env_id=env_id, what="the return"
    )
    np.testing.assert_allclose(
        replay["final_observation"],
        golden["final_observation"],
        rtol=0,
        atol=TOLERANCE,
        err_msg=BUMP.format(env_id=env_id, what="the final observation"),
    )
