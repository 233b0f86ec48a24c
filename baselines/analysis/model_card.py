"""Shipping a trained selector: ``models/<name>/`` with the model and a card (``gait-env ship``).

A shipped model directory holds the model file(s) and ``card.json``:

- SB3 learners (PPO, DQN): ``model.zip`` and ``vecnormalize.pkl``, copied from the run's
  chosen model (``best/`` or the final one: the card says which); the card gives the env id,
  algorithm, hyperparameters, budget, seed, wall time, decisions per second, machine, commit
  of the run (from its ``config.yaml`` and ``summary.json``); the run's learning curve
  (``validation.json``) and ``summary.json`` come along, so that ``gait-env curves --runs
  ppo=models/A+models/B`` draws the shipped runs' curves from a checkout;
- the cost model: ``costmodel.pkl`` with the card ``gait-env fit-costmodel`` wrote.

Every card gets the model's results: ``validation`` and ``test`` (mean return and falls over
that evaluation's episodes, and the episode seeds), and ``reproduce``: the returns of its first
three test episodes, which ``tests/test_shipped_models.py`` replays.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import yaml

from gait_env.errors import UsageError
from gait_env.io import source_commit

CARD_FILE = "card.json"
CURVE_FILE = "validation.json"  # baselines.rl.validation.VALIDATION_FILE (not imported: torch)
REPRODUCE_EPISODES = 3


def evaluation_result(evaluation: dict[str, Any], label: str) -> dict[str, Any]:
    """Mean return, falls and seeds of ``label`` in an evaluation."""
    if label not in evaluation["policies"]:
        raise UsageError(
            f"the evaluation has no policy {label!r} (it has {', '.join(evaluation['policies'])})"
        )
    entry = evaluation["policies"][label]
    episodes = entry["episodes"]
    return {
        "env_id": evaluation["env_id"],
        "episodes": len(episodes),
        "first_seed": episodes[0]["seed"],
        "mean_return": entry["summary"]["return"]["mean"],
        "falls": entry["summary"]["fall_count"],
        "returns": [e["return"] for e in episodes],
    }


def ship(
    source: Path,
    name: str,
    models_root: Path,
    validation: tuple[dict[str, Any], str],
    test: tuple[dict[str, Any], str],
) -> Path:
    """Copy the model at ``source`` (a run directory's chosen model dir, or a cost model dir)
    to ``models_root/name`` with its card; ``validation`` and ``test`` are (evaluation, label)."""
    target = models_root / name
    if target.exists():
        raise UsageError(f"{target} exists: ship under another name, or remove it first")
    val, tst = evaluation_result(*validation), evaluation_result(*test)
    if tst["episodes"] < REPRODUCE_EPISODES:
        raise UsageError(
            f"the test evaluation has {tst['episodes']} episodes, the card needs {REPRODUCE_EPISODES}"
        )
    card: dict[str, Any]
    files: list[Path]
    if (source / "costmodel.pkl").is_file():
        card = json.loads((source / "card.json").read_text())
        # fit-costmodel's validation is the regret on recorded decisions; the card's is the env's.
        card["validation_decisions"] = card.pop("validation", None)
        card.update(policy="costmodel", env_id=tst["env_id"])
        files = [source / "costmodel.pkl"]
    else:
        card, files = _sb3_card(source)
    card.update(
        name=name,
        validation={k: v for k, v in val.items() if k != "returns"},
        test={k: v for k, v in tst.items() if k != "returns"},
        reproduce={
            "env_id": tst["env_id"],
            "seeds": list(range(tst["first_seed"], tst["first_seed"] + REPRODUCE_EPISODES)),
            "returns": tst["returns"][:REPRODUCE_EPISODES],
        },
        shipped_at_commit=source_commit(),
    )
    staging = models_root / f".{name}.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    for f in files:
        shutil.copy2(f, staging / ("model.zip" if f.suffix == ".zip" else f.name))
    (staging / CARD_FILE).write_text(json.dumps(card, indent=2))
    staging.rename(target)
    return target


def _sb3_card(model_dir: Path) -> tuple[dict[str, Any], list[Path]]:
    """The card of an SB3 run's model in ``model_dir`` (the run dir, or its ``best/``)."""
    run = model_dir.parent if model_dir.name == "best" else model_dir
    zips = [model_dir / "best_model.zip", model_dir / "model.zip"]
    model = next((z for z in zips if z.is_file()), None)
    if model is None:
        raise UsageError(f"no model.zip or best_model.zip in {model_dir}")
    config = yaml.safe_load((run / "config.yaml").read_text())
    summary = json.loads((run / "summary.json").read_text())
    extras = [model_dir / "vecnormalize.pkl", run / CURVE_FILE, run / "summary.json"]
    files = [model] + [p for p in extras if p.is_file()]
    curve = summary.get("validation")
    if curve is not None:
        curve = {**curve, "file": CURVE_FILE}  # beside the card, not the run's path on the training machine
    card = {
        "policy": config["algo"],
        "env_id": config["env_id"],
        "algorithm": config["algo"].upper() + " (stable-baselines3)",
        "chosen_model": "best validation checkpoint" if model.name == "best_model.zip" else "final",
        "hyperparams": config["hyperparams"],
        "budget_decisions": summary["timesteps"],
        "seed": summary["seed"],
        "wall_s": summary["wall_s"],
        "decisions_per_s": summary["decisions_per_s"],
        "env_decisions_per_s": summary["env_decisions_per_s"],
        "single_process_decisions_per_s": summary.get("single_process_decisions_per_s"),
        "machine": summary.get("machine"),
        "cores": summary.get("cores"),
        "train_commit": config.get("commit"),
        "validation_curve": curve,
    }
    return card, files


def shipped_models(models_root: Path) -> list[Path]:
    """The directories under ``models_root`` holding a card."""
    return sorted(p.parent for p in Path(models_root).glob(f"*/{CARD_FILE}"))


def policy_name(model_dir: Path) -> str:
    """The ``evaluate`` policy name of a shipped model: ``ppo:DIR``, ``dqn:DIR`` or ``costmodel:DIR``."""
    card = json.loads((model_dir / CARD_FILE).read_text())
    return f"{card['policy']}:{model_dir}"
