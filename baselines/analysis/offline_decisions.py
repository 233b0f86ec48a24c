"""The oracle's recorded decisions, replayed offline: at each, every candidate's predicted and
realized cost is known, so any chooser (eq. 16, a learned model) can be scored on the same
decisions: the share of its picks that are the oracle's best, that are eq. 16's, and its mean
regret (realized cost of its pick minus the least, in the env's realized window cost).

Read by :func:`baselines.analysis.comparison.compare`; the records are those ``gait-env evaluate``
writes for the oracle (``realized_candidate_costs``, ``predicted_candidate_costs``,
``observations``, ``predicted_argmin`` per episode).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from gait_env.errors import UsageError

ARGMIN = "argmin"
ORACLE = "oracle"


class OfflineChooser(Protocol):
    """Picks a candidate for a recorded decision (as
    :meth:`baselines.selection.policies.SB3Policy.choose_offline`)."""

    def choose_offline(self, observation: np.ndarray, predicted_costs: np.ndarray) -> int: ...


@dataclass(frozen=True)
class RecordedDecision:
    """One decision the oracle recorded: where, and every candidate's costs.

    ``observation`` (obs_dim,) as the env gave it (empty in an older evaluation.json);
    ``predicted`` (K,) the predicted MPC costs, inf where the QP failed (empty in the Blind env);
    ``realized`` (K,) each candidate's realized cost over the oracle's window; ``argmin_pick``
    eq. 16's candidate as the evaluator recorded it (-1: unknown).
    """

    seed: int
    index: int
    switch: str
    observation: np.ndarray
    predicted: np.ndarray
    realized: np.ndarray
    argmin_pick: int


def find_oracle(policies: Mapping[str, dict[str, Any]]) -> str | None:
    """The label whose episodes recorded every candidate's realized cost: ``oracle`` if it did,
    else the first such policy; None if none did."""
    recorded = [
        label
        for label, entry in policies.items()
        if any(e.get("realized_candidate_costs") for e in entry["episodes"])
    ]
    return ORACLE if ORACLE in recorded else (recorded[0] if recorded else None)


def recorded_decisions(episodes: list[dict[str, Any]]) -> list[RecordedDecision]:
    """The oracle's decisions, in episode order then decision order."""
    decisions: list[RecordedDecision] = []
    for e in episodes:
        realized = e.get("realized_candidate_costs") or []
        predicted = e.get("predicted_candidate_costs") or []
        observations = e.get("observations") or []
        picks = e.get("predicted_argmin") or []
        switches = e.get("transitions") or []
        for j, costs in enumerate(realized):
            decisions.append(
                RecordedDecision(
                    seed=int(e["seed"]),
                    index=j,
                    switch=switches[j] if j < len(switches) else "?",
                    observation=np.asarray(observations[j] if j < len(observations) else [], dtype=float),
                    predicted=_costs(predicted[j] if j < len(predicted) else []),
                    realized=_costs(costs),
                    argmin_pick=int(picks[j]) if j < len(picks) and picks[j] is not None else -1,
                )
            )
    return decisions


def _costs(values: Sequence[float | None]) -> np.ndarray:
    """(K,) costs with JSON's null (an inf or nan written out) as inf: the worst."""
    return np.array([math.inf if v is None else float(v) for v in values], dtype=float)


def argmin_offline(decision: RecordedDecision) -> int | None:
    """eq. 16 offline: the least predicted cost (inf, a failed QP, the worst; the first on a tie,
    as the env takes it); the recorded pick where no predicted costs were kept; else None."""
    if decision.predicted.size:
        return int(np.argmin(decision.predicted))
    return decision.argmin_pick if decision.argmin_pick >= 0 else None


def observation_width(chooser: Any) -> int | None:
    """The observation width a chooser expects: its ``observation_width``, or its SB3 model's
    observation space; None if it says neither (it is then given the whole observation)."""
    width = getattr(chooser, "observation_width", None)
    if width is None:
        shape = getattr(getattr(getattr(chooser, "model", None), "observation_space", None), "shape", None)
        width = shape[0] if shape else None
    return None if width is None else int(width)


def fit_observation(observation: np.ndarray, width: int | None, label: str) -> np.ndarray:
    """The recorded observation as a chooser of ``width`` expects it: the first ``width`` entries
    of a wider one (the Blind observation is the first 24 of GaitTransition-v1's 34)."""
    if width is None or width == observation.size:
        return observation
    if width < observation.size:
        return observation[:width]
    raise UsageError(
        f"chooser {label!r} expects observations of {width} entries, the oracle recorded {observation.size}"
    )


def offline_picks(
    decisions: list[RecordedDecision], choosers: Mapping[str, OfflineChooser] | None = None
) -> dict[str, list[int | None]]:
    """Per chooser (argmin first, then ``choosers``), its pick at each decision (None: undefined)."""
    choosers = dict(choosers or {})
    if ARGMIN in choosers:
        raise UsageError(f"{ARGMIN!r} is argmin's own offline chooser: give the model another label")
    picks: dict[str, list[int | None]] = {ARGMIN: [argmin_offline(d) for d in decisions]}
    for label, chooser in choosers.items():
        width = observation_width(chooser)
        chosen: list[int | None] = []
        for d in decisions:
            if d.observation.size == 0:
                raise UsageError(
                    f"the oracle's episodes hold no observations (an older evaluation.json): "
                    f"chooser {label!r} cannot be replayed; rerun evaluate"
                )
            obs = fit_observation(d.observation, width, label)
            pick = int(chooser.choose_offline(obs, d.predicted.copy()))
            if not 0 <= pick < d.realized.size:
                raise UsageError(
                    f"chooser {label!r} picked {pick}, not one of the {d.realized.size} candidates"
                )
            chosen.append(pick)
        picks[label] = chosen
    return picks


def offline_agreement(decisions: list[RecordedDecision], picks: list[int | None]) -> dict[str, Any]:
    """How one chooser's ``picks`` (one per decision) fare against the oracle's realized costs.

    Returns a dict: ``decisions`` (those with a pick), ``best_share`` (its pick has the least
    realized cost), ``argmin_share`` (its pick is eq. 16's, of the decisions where that is known),
    ``mean_regret`` (realized cost of its pick minus the least, averaged over the decisions).
    """
    best, same, known, regrets = 0, 0, 0, []
    for d, pick in zip(decisions, picks, strict=True):
        if pick is None:
            continue
        regret = float(d.realized[pick] - d.realized.min())
        regrets.append(regret)
        best += int(regret == 0.0)
        reference = argmin_offline(d)
        if reference is not None:
            known += 1
            same += int(pick == reference)
    n = len(regrets)
    return {
        "decisions": n,
        "best_share": best / n if n else math.nan,
        "argmin_share": same / known if known else math.nan,
        "mean_regret": float(np.mean(regrets)) if n else math.nan,
    }
