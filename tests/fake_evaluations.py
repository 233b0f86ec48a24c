"""Made-up GaitChoice evaluations (``gait-env evaluate``'s JSON, as the analyses read it), for the
tests of ``gait-env compare`` and ``gait-env gaitmap`` (not a test module)."""

from __future__ import annotations

from typing import Any

GAITS = ["walk", "trot", "gallop"]
CHOICE_CONFIG = {"gaits": GAITS, "decision_period_s": 0.26, "reward": {"energy_measure": "mechanical"}}


def episode(seed: int, ret: float, **extra: Any) -> dict[str, Any]:
    """One episode's record: one decision that keeps trotting, no fall; ``extra`` overrides fields
    (``decisions`` follows ``actions``)."""
    record = {
        "seed": seed,
        "return": ret,
        "tracking_cost": 10.0,
        "falls": 0.0,
        "cost_of_transport": 0.6,
        "actions": [0],
        "predicted_argmin": [0],
        "transitions": ["trot->trot"],
        "fall_transition": None,
    }
    record.update(extra)
    record["decisions"] = len(record["actions"])
    return record


def evaluation(policies: dict[str, list[dict[str, Any]]], env_config: dict | None = None) -> dict[str, Any]:
    """A GaitChoice-v1 evaluation of ``policies`` (label: episodes, all on the first one's seeds),
    with ``env_config`` (default :data:`CHOICE_CONFIG`)."""
    seeds = [e["seed"] for e in next(iter(policies.values()))]
    return {
        "env_id": "GaitChoice-v1",
        "env_config": CHOICE_CONFIG if env_config is None else env_config,
        "seeds": seeds,
        "policies": {label: {"summary": {}, "episodes": eps} for label, eps in policies.items()},
    }
