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

import pytest
from gait_choice_golden import GOLDEN_FILE, GOLDEN_SEEDS, record_episode
from golden_recording import assert_golden_covers, assert_replays_as_recorded

from gait_env.envs import CHOICE_ENV_IDS
from gait_env.envs.seed_splits import SeedRange, load_splits

BUMP = (
    "a seeded episode of {env_id} changed ({what}): this change needs a new env version "
    "(bump the id in gait_env/envs/__init__.py, add it to the env card's Version History, "
    "regenerate tests/golden/gait_choice_episodes.json, re-evaluate the baselines)"
)

GOLDEN = json.loads(GOLDEN_FILE.read_text())


def test_golden_file_covers_both_ids_on_seeds_outside_every_split():
    assert_golden_covers(GOLDEN, CHOICE_ENV_IDS)
    splits = load_splits()
    for seed in GOLDEN_SEEDS:
        for name in ("train", "validation", "test", "controller_tuning"):
            assert not getattr(splits, name).overlaps(SeedRange(seed, 1)), (seed, name)
    # Besides several decisions an episode and argmin and random differing (above): switches,
    # falls and whole episodes.
    assert any(a != 0 for r in GOLDEN for a in r["actions"])
    assert {r["terminated"] for r in GOLDEN} == {True, False}


@pytest.mark.parametrize("golden", GOLDEN, ids=lambda r: f"{r['env_id']}-{r['policy']}-{r['seed']}")
def test_seeded_episode_replays_as_recorded(golden):
    replay = record_episode(golden["env_id"], golden["seed"], golden["policy"])
    assert_replays_as_recorded(replay, golden, BUMP)
