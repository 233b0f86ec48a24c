"""Decisions with every candidate's realized cost: the cost model's data (``gait-env collect``).

At each decision the oracle tries every candidate in a copy of the simulation (1 s window, the
realized cost is minus the reward over it, a fall's penalty included), so an oracle evaluation
already holds full-information labels. :func:`decisions_from_evaluation` turns the oracle's
episodes of an ``evaluation.json`` into arrays (:func:`baselines.evaluation.collect.collect` runs that
evaluation first), and :class:`DecisionData` is what ``decisions.npz`` holds:

- ``observations`` (N, 18 + 2G): the state part of each decision's observation (the env card's
  first 18 + 2G entries: everything but the normalized costs, so both env ids give the same);
- ``predicted`` (N, K): the candidates' predicted MPC costs (eq. 14; inf where the solver failed);
- ``realized`` (N, K): the candidates' realized costs over the oracle's window;
- ``seeds`` (N,): the episode of each decision; ``transitions`` (N,): its switch, "bound->gallop".
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gait_env.errors import UsageError

DECISIONS_FILE = "decisions.npz"
STATE_ENTRIES_PER_GAIT = 2  # the current and the target gait's one-hots
STATE_ENTRIES_FIXED = 18  # height, roll, pitch, v (3), omega (3), command (3), phase (2), contacts (4)


def state_width(num_gaits: int) -> int:
    """Entries of the observation before the normalized costs: 18 + 2 G."""
    return STATE_ENTRIES_FIXED + STATE_ENTRIES_PER_GAIT * num_gaits


@dataclass(frozen=True)
class DecisionData:
    """Recorded decisions (see the module docstring for the arrays' shapes)."""

    observations: np.ndarray
    predicted: np.ndarray
    realized: np.ndarray
    seeds: np.ndarray
    transitions: np.ndarray

    def __len__(self) -> int:
        return len(self.seeds)

    def save(self, path: Path) -> None:
        """Write ``path`` (.npz) through a temporary file and a rename."""
        tmp = path.with_name(f".{path.stem}.tmp.npz")
        np.savez_compressed(
            tmp,
            observations=self.observations,
            predicted=self.predicted,
            realized=self.realized,
            seeds=self.seeds,
            transitions=self.transitions.astype(str),
        )
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> DecisionData:
        """Read a ``decisions.npz`` (a directory holding one is accepted too)."""
        path = Path(path)
        if path.is_dir():
            path = path / DECISIONS_FILE
        if not path.is_file():
            raise UsageError(f"no decisions file at {path} (write one with gait-env collect)")
        with np.load(path, allow_pickle=False) as z:
            return cls(z["observations"], z["predicted"], z["realized"], z["seeds"], z["transitions"])


def _costs(values: list[Any]) -> list[float]:
    """JSON costs (None where inf) as floats."""
    return [np.inf if v is None else float(v) for v in values]


def decisions_from_evaluation(evaluation: dict[str, Any], label: str = "oracle") -> DecisionData:
    """The decisions of policy ``label`` (one that tried every candidate) in an evaluation."""
    if label not in evaluation["policies"]:
        raise UsageError(
            f"the evaluation has no {label!r} policy (it has {', '.join(evaluation['policies'])})"
        )
    num_gaits = len(evaluation["env_config"]["schedule"]["gaits"])
    width = state_width(num_gaits)
    rows: dict[str, list[Any]] = {
        k: [] for k in ("observations", "predicted", "realized", "seeds", "transitions")
    }
    for episode in evaluation["policies"][label]["episodes"]:
        realized = episode.get("realized_candidate_costs") or []
        if episode["decisions"] and not realized:
            raise UsageError(f"policy {label!r} recorded no realized candidate costs: use the oracle")
        for j, costs in enumerate(realized):
            obs = episode["observations"][j]
            predicted = episode["predicted_candidate_costs"][j]
            rows["observations"].append(obs[:width])
            rows["predicted"].append(_costs(predicted) if predicted else [np.inf] * len(costs))
            rows["realized"].append(_costs(costs))
            rows["seeds"].append(episode["seed"])
            rows["transitions"].append(episode["transitions"][j])
    return DecisionData(
        observations=np.array(rows["observations"], dtype=float).reshape(-1, width),
        predicted=np.array(rows["predicted"], dtype=float),
        realized=np.array(rows["realized"], dtype=float),
        seeds=np.array(rows["seeds"], dtype=np.int64),
        transitions=np.array(rows["transitions"], dtype=str),
    )


def read_evaluation(path: str | Path) -> dict[str, Any]:
    """An ``evaluation.json`` (a directory holding one is accepted too)."""
    path = Path(path)
    if path.is_dir():
        path = path / "evaluation.json"
    if not path.is_file():
        raise UsageError(f"no evaluation at {path}")
    return json.loads(path.read_text())
