"""The registered env ids are frozen: seeded episodes replay as recorded, to 1e-9.

``tests/golden/episodes.json`` holds argmin's and random actions' episodes of every registered
id (written by ``python tests/golden_episodes.py``). A failure here means a change altered a
seeded episode: that is a new env version. Bump the ids in ``gait_env/envs/__init__.py``, add
the version to the env card's "Version History", regenerate the golden file, and re-evaluate
(or retrain) the shipped models under the new id. Do not regenerate the file under the old id.
"""

from __future__ import annotations

import json

import pytest
from golden_episodes import GOLDEN_FILE, record_episode
from golden_recording import assert_golden_covers, assert_replays_as_recorded

from gait_env.envs import ENV_IDS

BUMP = (
    "a seeded episode of {env_id} changed ({what}): this change needs a new env version "
    "(bump the id in gait_env/envs/__init__.py, add it to the env card's Version History, "
    "regenerate tests/golden/episodes.json, re-evaluate the shipped models)"
)

GOLDEN = json.loads(GOLDEN_FILE.read_text())


def test_golden_file_covers_every_registered_id():
    assert_golden_covers(GOLDEN, ENV_IDS)


@pytest.mark.parametrize("golden", GOLDEN, ids=lambda r: f"{r['env_id']}-{r['policy']}-{r['seed']}")
def test_seeded_episode_replays_as_recorded(golden):
    replay = record_episode(golden["env_id"], golden["seed"], golden["policy"])
    assert_replays_as_recorded(replay, golden, BUMP)
