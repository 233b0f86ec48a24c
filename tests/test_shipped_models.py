"""Every shipped model (``models/*/card.json``) loads from the checkout and reproduces its card.

The card's ``reproduce`` block holds the returns of the model's first three test episodes as
the test evaluation measured them; replaying those episodes here must give the same returns
(the env is deterministic per seed, and the policies act deterministically).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("sklearn")

from baselines.evaluate import evaluate, parse_policies
from baselines.model_card import REPRODUCE_EPISODES, policy_name, shipped_models

MODELS = Path(__file__).resolve().parents[1] / "models"
SHIPPED = shipped_models(MODELS)
CARD_KEYS = ("env_id", "policy", "validation", "test", "reproduce", "name")
SB3_CARD_KEYS = ("algorithm", "hyperparams", "budget_decisions", "seed", "wall_s", "decisions_per_s")


def test_models_are_shipped_and_small():
    assert SHIPPED, f"no shipped model under {MODELS}"
    for model_dir in SHIPPED:
        size = sum(f.stat().st_size for f in model_dir.iterdir())
        assert size < 5e6, f"{model_dir.name} holds {size / 1e6:.1f} MB"


@pytest.mark.parametrize("model_dir", SHIPPED, ids=lambda p: p.name)
def test_shipped_model_reproduces_its_card(model_dir: Path):
    card = json.loads((model_dir / "card.json").read_text())
    for key in CARD_KEYS + (SB3_CARD_KEYS if card["policy"] in ("ppo", "dqn") else ()):
        assert key in card, f"{model_dir.name}'s card lacks {key}"
    replay = card["reproduce"]
    assert len(replay["seeds"]) == REPRODUCE_EPISODES
    result = evaluate(
        parse_policies(policy_name(model_dir)),
        replay["env_id"],
        episodes=REPRODUCE_EPISODES,
        seed=replay["seeds"][0],
        progress=False,
    )
    (entry,) = result["policies"].values()
    returns = [e["return"] for e in entry["episodes"]]
    np.testing.assert_allclose(returns, replay["returns"], rtol=0, atol=1e-6)
