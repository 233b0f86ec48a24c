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

from baselines.analysis.model_card import REPRODUCE_EPISODES, policy_name, shipped_models
from baselines.evaluation.evaluate import evaluate, parse_policies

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


@pytest.mark.parametrize("model_dir", SHIPPED, ids=lambda p: p.name)
def test_a_shipped_learner_carries_its_learning_curve(model_dir: Path):
    card = json.loads((model_dir / "card.json").read_text())
    if card["policy"] not in ("ppo", "dqn"):
        pytest.skip("not a learner with a learning curve")
    from baselines.analysis.learning_curves import read_curve

    curve = read_curve(model_dir)  # validation.json and summary.json beside the card
    assert card["validation_curve"]["file"] == "validation.json"
    assert curve["best"] == card["validation_curve"]["best"]
    assert curve["run"]["seed"] == card["seed"] and curve["env_id"] == card["env_id"]


def _pickled_modules(data: bytes) -> set[str]:
    """The modules a pickle names (its GLOBAL and STACK_GLOBAL operands)."""
    import pickletools

    names: set[str] = set()
    strings: list[str] = []
    for op, arg, _ in pickletools.genops(data):
        if op.name == "GLOBAL":
            names.add(str(arg).split(" ")[0])
        elif op.name == "STACK_GLOBAL" and len(strings) >= 2:
            names.add(strings[-2])
        if isinstance(arg, str):
            strings.append(arg)
    return names


@pytest.mark.parametrize("model_dir", SHIPPED, ids=lambda p: p.name)
def test_shipped_pickles_name_no_module_of_the_project(model_dir: Path):
    # Moving a module of gait_env or baselines cannot break a shipped model: its pickles (the
    # cost model's blob, the VecNormalize statistics, the SB3 zip's serialized entries) name
    # only numpy, scikit-learn, Stable-Baselines3 and torch.
    import base64
    import zipfile

    blobs = [p.read_bytes() for p in model_dir.glob("*.pkl")]
    for zipped in model_dir.glob("*.zip"):
        data = json.loads(zipfile.ZipFile(zipped).read("data"))
        blobs += [
            base64.b64decode(v[":serialized:"])
            for v in data.values()
            if isinstance(v, dict) and ":serialized:" in v
        ]
    assert blobs, f"{model_dir.name} holds no pickle"
    for blob in blobs:
        named = _pickled_modules(blob)
        assert named, model_dir.name
        ours = sorted(m for m in named if m.split(".")[0] in ("gait_env", "baselines", "__main__"))
        assert not ours, f"{model_dir.name} pickles name {ours}: map them in the loader"
