"""The learned cost model ("learned eq. 16"): a regressor of each candidate's realized cost.

Eq. 16 takes the candidate of least *predicted* MPC cost. This model is fitted to the
*realized* cost the oracle measured for every candidate (:mod:`baselines.selection.decision_data`), from
what a selector sees at the decision: the state part of the observation and the candidates'
predicted costs. The selector takes the candidate of least predicted realized cost. The
decision is close to a contextual bandit, and the oracle's tries give full-information labels,
so this is plain supervised regression.

One row per (decision, candidate k), features (:func:`candidate_features`):

- the observation's state part (18 + 2G entries: height, attitude, velocities, command, gaits,
  phase, contacts);
- sin, cos of 2 pi x the candidate's phase k / K, and of its offset from the current phase;
- the candidate's predicted cost: log1p of it, log1p of its excess over the decision's least,
  its normalized value (as in the observation) and its rank / (K - 1); a failed evaluation is
  NaN (the regressor handles missing values);
- the decision's normalized predicted costs of all K candidates (the context).

The target is the candidate's *regret*, its realized cost less the decision's least (>= 0),
optionally through log1p (falls cost 100 and more, a held candidate 0 to 20). The regressor is
scikit-learn's ``HistGradientBoostingRegressor``: tabular features of mixed scales, NaN for
failed candidates, tens of thousands of rows fitted in seconds on one core.
"""

from __future__ import annotations

import enum
import json
import math
import pickle
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.selection.decision_data import DecisionData, state_width
from baselines.selection.selectors import Selector
from gait_env.errors import UsageError

MODEL_FILE = "costmodel.pkl"
CARD_FILE = "card.json"
FEATURES_VERSION = 1
TARGETS: tuple[str, ...] = ("regret", "log1p_regret")


def _phase_index(num_gaits: int) -> int:
    """Index of sin(2 pi phase) in the observation (cos follows): 12 + 2G."""
    return 12 + 2 * num_gaits


def candidate_features(state: np.ndarray, predicted: np.ndarray, num_gaits: int) -> np.ndarray:
    """(N K, F) features of every candidate of N decisions.

    Args:
        state: (N, 18 + 2G) the observations' state part.
        predicted: (N, K) the predicted MPC costs (inf where failed).
        num_gaits: G, the number of gaits of the schedule.
    """
    state = np.atleast_2d(np.asarray(state, dtype=float))
    predicted = np.atleast_2d(np.asarray(predicted, dtype=float))
    n, k = predicted.shape
    if state.shape != (n, state_width(num_gaits)):
        raise ValueError(f"state of shape {state.shape}, expected ({n}, {state_width(num_gaits)})")
    finite = np.isfinite(predicted)
    masked = np.where(finite, predicted, np.nan)
    with np.errstate(invalid="ignore"):
        low = np.nanmin(np.where(finite.any(axis=1, keepdims=True), masked, 0.0), axis=1, keepdims=True)
        high = np.nanmax(np.where(finite.any(axis=1, keepdims=True), masked, 0.0), axis=1, keepdims=True)
    normalized = np.where(finite, (masked - low) / (high - low + 1e-9), 1.0)  # as the env's observation
    ranks = np.argsort(np.argsort(np.where(finite, predicted, np.inf), axis=1, kind="stable"), axis=1)
    i = _phase_index(num_gaits)
    current = np.arctan2(state[:, i], state[:, i + 1]) / (2 * math.pi)  # (N,) phase in (-0.5, 0.5]
    phase = np.broadcast_to(np.arange(k) / k, (n, k))
    offset = phase - current[:, None]
    per_candidate = np.stack(
        [
            np.sin(2 * math.pi * phase),
            np.cos(2 * math.pi * phase),
            np.sin(2 * math.pi * offset),
            np.cos(2 * math.pi * offset),
            np.log1p(np.maximum(masked, 0.0)),
            np.log1p(np.maximum(masked - low, 0.0)),
            normalized,
            ranks / max(k - 1, 1),
        ],
        axis=2,
    )  # (N, K, 8)
    context = np.concatenate([state, normalized], axis=1)  # (N, S + K)
    rows = np.concatenate([np.repeat(context[:, None, :], k, axis=1), per_candidate], axis=2)
    return rows.reshape(n * k, -1)


def regrets(realized: np.ndarray) -> np.ndarray:
    """(N, K) realized cost less each decision's least."""
    realized = np.asarray(realized, dtype=float)
    return realized - realized.min(axis=1, keepdims=True)


@dataclass(frozen=True)
class CostModelParams:
    """One setting of the regressor (a point of the validation search)."""

    target: str = "log1p_regret"
    learning_rate: float = 0.1
    max_leaf_nodes: int = 31
    max_iter: int = 300
    l2_regularization: float = 0.0
    min_samples_leaf: int = 20

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise UsageError(f"unknown target {self.target!r}; known: {', '.join(TARGETS)}")


class CostModel:
    """A fitted regressor of the candidates' regret, with what it needs to act.

    Attributes:
        estimator: the fitted ``HistGradientBoostingRegressor``.
        params: its setting.
        num_gaits: G of the env it was fitted on; num_candidates: K.
    """

    def __init__(self, estimator: Any, params: CostModelParams, num_gaits: int, num_candidates: int) -> None:
        self.estimator = estimator
        self.params = params
        self.num_gaits = num_gaits
        self.num_candidates = num_candidates

    @classmethod
    def fit(cls, data: DecisionData, params: CostModelParams, num_gaits: int, seed: int = 0) -> CostModel:
        """Fit on ``data``'s decisions (every candidate a row)."""
        from sklearn.ensemble import HistGradientBoostingRegressor

        x = candidate_features(data.observations, data.predicted, num_gaits)
        y = regrets(data.realized).reshape(-1)
        if params.target == "log1p_regret":
            y = np.log1p(y)
        estimator = HistGradientBoostingRegressor(
            learning_rate=params.learning_rate,
            max_leaf_nodes=params.max_leaf_nodes,
            max_iter=params.max_iter,
            l2_regularization=params.l2_regularization,
            min_samples_leaf=params.min_samples_leaf,
            early_stopping=False,
            random_state=seed,
        )
        estimator.fit(x, y)
        return cls(estimator, params, num_gaits, data.predicted.shape[1])

    def predict_regrets(self, state: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """(N, K) predicted regrets (in the target's units: both transforms keep the order)."""
        predicted = np.atleast_2d(predicted)
        x = candidate_features(state, predicted, self.num_gaits)
        return self.estimator.predict(x).reshape(predicted.shape)

    def choose(self, state: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """(N,) the candidate of least predicted regret at each decision."""
        return np.argmin(self.predict_regrets(state, predicted), axis=1)

    def save(self, out_dir: Path, card: dict[str, Any]) -> None:
        """``out_dir/costmodel.pkl`` and ``out_dir/card.json``, each through a temporary file."""
        import sklearn

        out_dir.mkdir(parents=True, exist_ok=True)
        blob = {
            "estimator": self.estimator,
            "params": asdict(self.params),
            "num_gaits": self.num_gaits,
            "num_candidates": self.num_candidates,
            "features_version": FEATURES_VERSION,
            "sklearn_version": sklearn.__version__,
        }
        tmp = out_dir / f".{MODEL_FILE}.tmp"
        with tmp.open("wb") as stream:
            pickle.dump(blob, stream)
        tmp.replace(out_dir / MODEL_FILE)
        tmp = out_dir / f".{CARD_FILE}.tmp"
        tmp.write_text(json.dumps(card, indent=2))
        tmp.replace(out_dir / CARD_FILE)

    @classmethod
    def load(cls, path: str | Path) -> CostModel:
        """A saved model (``PATH`` a directory holding ``costmodel.pkl``, or the file)."""
        path = Path(path)
        if path.is_dir():
            path = path / MODEL_FILE
        if not path.is_file():
            raise UsageError(f"cost model not found: {path} (fit one with gait-env fit-costmodel)")
        with path.open("rb") as stream:
            blob = pickle.load(stream)
        if blob.get("features_version") != FEATURES_VERSION:
            raise UsageError(f"the cost model {path} has features version {blob.get('features_version')}")
        return cls(
            blob["estimator"], CostModelParams(**blob["params"]), blob["num_gaits"], blob["num_candidates"]
        )


def decision_scores(choices: np.ndarray, data: DecisionData) -> dict[str, float]:
    """How ``choices`` (N,) fare on recorded decisions: mean regret (realized cost of the pick
    less the least), share of picks that are the least, share that fell (regret of a fall's
    penalty or more is not told apart here: see ``falling_pick_share``)."""
    reg = regrets(data.realized)
    picked = reg[np.arange(len(choices)), choices]
    realized = data.realized[np.arange(len(choices)), choices]
    return {
        "mean_regret": float(np.mean(picked)),
        "best_share": float(np.mean(picked == 0.0)),
        "falling_pick_share": float(np.mean(realized >= 100.0)),
        "decisions": len(choices),
    }


def argmin_choices(data: DecisionData) -> np.ndarray:
    """(N,) eq. 16's choices on recorded decisions (a failed candidate never wins unless all fail)."""
    return np.argmin(np.where(np.isfinite(data.predicted), data.predicted, np.inf), axis=1)


def search(
    train: DecisionData,
    validation: DecisionData,
    grid: list[CostModelParams],
    num_gaits: int,
    seed: int = 0,
    progress: bool = True,
) -> tuple[CostModel, list[dict[str, Any]]]:
    """Fit every setting of ``grid`` on ``train``; the one of least mean validation regret, and
    every setting's results (fit seconds, validation scores)."""
    results: list[dict[str, Any]] = []
    best: tuple[float, CostModel] | None = None
    for params in grid:
        start = time.perf_counter()
        model = CostModel.fit(train, params, num_gaits, seed)
        fit_s = time.perf_counter() - start
        scores = decision_scores(model.choose(validation.observations, validation.predicted), validation)
        results.append({"params": asdict(params), "fit_s": fit_s, "validation": scores})
        if progress:
            print(
                f"{asdict(params)}: validation regret {scores['mean_regret']:.3f} ({fit_s:.1f} s)", flush=True
            )
        if best is None or scores["mean_regret"] < best[0]:
            best = (scores["mean_regret"], model)
    assert best is not None
    return best[1], results


class LearnedSelectorName(str, enum.Enum):
    """Selectors built from a fitted model (not among :class:`baselines.selection.selectors.SelectorName`)."""

    COSTMODEL = "costmodel"


class CostModelSelector(Selector):
    """The candidate of least predicted realized cost (``costmodel:PATH`` in ``evaluate``)."""

    name = LearnedSelectorName.COSTMODEL

    def __init__(self, model: CostModel, env: Any = None) -> None:
        self.model = model
        self._obs: np.ndarray | None = None
        super().__init__(env)

    def attach(self, env: Any) -> CostModelSelector:
        super().attach(env)
        base = self.env
        if len(base.gaits) != self.model.num_gaits or base.num_candidates != self.model.num_candidates:
            raise UsageError(
                f"the cost model was fitted for {self.model.num_gaits} gaits and {self.model.num_candidates} "
                f"candidates; the env has {len(base.gaits)} and {base.num_candidates}"
            )
        return self

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self._obs = np.asarray(observation, dtype=float).reshape(-1)
        return super().predict(observation, state, episode_start, deterministic)

    def choose(self) -> int:
        if self.env.pending_decision is None or self._obs is None:
            return 0
        return self.choose_offline(self._obs, self.env.candidate_costs())

    def choose_offline(self, observation: np.ndarray, predicted_costs: np.ndarray) -> int:
        """The pick at a recorded decision: its observation (either env id's) and raw predicted costs."""
        width = state_width(self.model.num_gaits)
        state = np.asarray(observation, dtype=float).reshape(-1)[:width]
        return int(self.model.choose(state[None, :], np.asarray(predicted_costs, dtype=float)[None, :])[0])
