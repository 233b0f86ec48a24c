"""Compare evaluated policies with a reference policy (argmin, the paper's eq. 16, by default;
the speed schedule for GaitChoice): bootstrap CIs, paired differences, agreement with argmin and
the oracle, the IQM over training seeds, a per-switch table.

The input is one or more ``evaluation.json`` dicts written by ``gait-env evaluate`` on the SAME
seeds (:func:`load_evaluations` / :func:`combine_evaluations` refuse others); :func:`compare`
returns a JSON-ready dict of everything and :func:`markdown_report` renders it as markdown.

What is estimated, and how:

- Every CI is a 95% bootstrap interval of a mean over episodes (one value per episode seed):
  ``scipy.stats.bootstrap``, BCa, falling back to the percentile interval where BCa is undefined,
  with a fixed generator seed (the same input gives the same numbers). Resampled: the episodes.
  A sample whose values are all equal has the CI [value, value] (no resample can differ; BCa
  itself is undefined there); fewer than 2 values have no CI (None).
- ``difference_to_reference``: the policy's return minus the reference's (``settings.reference``,
  argmin unless :func:`compare` is given another label) on the same seed, episode by episode
  (paired), and the mean of those differences with its CI. With the reference argmin, the same
  dict is also written as ``difference_to_argmin``, its key before the reference could be chosen
  (for one release).
- ``probability_of_improvement``: the share of seeds where the policy's return beats the
  reference's (a tie counts half), with its CI: a paired P(return > reference's return), not
  rliable's all-pairs one, since both ran the same episodes.
- ``picks_argmin``: of the policy's own decisions where eq. 16's pick was recorded
  (``predicted_argmin`` >= 0; -1 in the Blind env), the share where it took that candidate (in a
  GaitChoice env: where it ran the gait of eq. 16's least cost, a keep and a switch to the
  running gait being the same choice).
- ``offline``: at the oracle's recorded decisions (its observation, the K predicted and the K
  realized costs of a 1 s window), what each *offline chooser* would pick: the share of its picks
  that are the oracle's best (a least realized cost; with ties any least counts), the share that
  are argmin's pick, and the mean regret (realized cost of its pick minus the least, cost units of
  the env's realized window cost). argmin's own offline chooser is the argmin of the predicted
  costs (a null or inf cost, a failed QP, is the worst). A chooser whose observation space is
  narrower than the recorded observation (a Blind model, 24 entries, on the 34 of
  GaitTransition-v1) is given the first entries: the Blind observation is the first 24 entries
  of the full one.
- ``groups``: for one learner trained on several seeds, the IQM (interquartile mean, the mean of
  the middle 50%) of the (training seed x episode) return matrix, pooled, with a stratified
  bootstrap CI (rliable's convention; see :func:`stratified_bootstrap_iqm`).
- ``switches``: per switch ("bound->gallop"; in a GaitChoice env, where no switch is asked for,
  per gait switched to, "to gallop", and "gait kept"), see :func:`per_switch`.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import scipy.stats

from baselines.analysis.choice_decisions import GAIT_KEPT, choice_gaits, decisions_of
from baselines.evaluation.evaluation_report import BEFORE_FIRST_DECISION
from gait_env.errors import UsageError
from gait_env.io import json_ready

ARGMIN = "argmin"
ORACLE = "oracle"
CONFIDENCE = 0.95
DEFAULT_RESAMPLES = 10_000
DEFAULT_BOOTSTRAP_SEED = 0
IQM_CUT = 0.25  # trimmed from each end: the interquartile mean
# Env settings that may differ between combined evaluations without changing the episodes.
_SETTINGS_NOT_COMPARED = ("observe_costs", "record_timing", "render")
# Resamples of the stratified bootstrap drawn at a time (bounds the memory: chunk x seeds x episodes).
_IQM_CHUNK = 1000


class OfflineChooser(Protocol):
    """Picks a candidate for a recorded decision (as
    :meth:`baselines.selection.policies.SB3Policy.choose_offline`)."""

    def choose_offline(self, observation: np.ndarray, predicted_costs: np.ndarray) -> int: ...


# ---- reading and combining the evaluations ---------------------------------------------------------
def load_evaluations(paths: Sequence[str | Path]) -> dict[str, Any]:
    """Read ``evaluation.json`` files and combine them (:func:`combine_evaluations`).

    A missing or unreadable file, or one that is not an evaluation, is a UsageError naming it.
    """
    if not paths:
        raise UsageError("no evaluation file given")
    return combine_evaluations([(str(path), read_evaluation(path)) for path in map(Path, paths)])


def read_evaluation(path: str | Path) -> dict[str, Any]:
    """One ``evaluation.json`` (``gait-env evaluate``'s output) as a dict.

    A missing or unreadable file, or one that is not an evaluation, is a UsageError naming it.
    """
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"evaluation file not found: {path}")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"cannot read {path} as JSON: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("policies"), dict) or "seeds" not in data:
        raise UsageError(f"{path} is not an evaluation.json (it needs 'seeds' and 'policies')")
    return data


def combine_evaluations(named: Sequence[tuple[str, dict[str, Any]]]) -> dict[str, Any]:
    """Combine evaluations ``(name, evaluation dict)`` run on the same seeds.

    Returns ``{"seeds": [...], "sources": [names], "notes": [...], "policies": {label: {"env_id",
    "env_kwargs", "env_config", "source", "episodes"}}}``, each policy's episodes in the order of ``seeds``. A
    label in two evaluations is kept once if its returns agree seed for seed (the same policy run
    twice: evaluate is deterministic), else refused. Seeds that differ, or a policy whose
    episodes are not the evaluation's seeds, are a UsageError.
    """
    if not named:
        raise UsageError("no evaluation given")
    first_name, first = named[0]
    seeds = [int(s) for s in first["seeds"]]
    if len(set(seeds)) != len(seeds):
        raise UsageError(f"{first_name} lists a seed twice")
    policies: dict[str, dict[str, Any]] = {}
    notes: list[str] = []
    for name, evaluation in named:
        other = [int(s) for s in evaluation["seeds"]]
        if other != seeds:
            raise UsageError(
                f"the evaluations are not on the same seeds: {first_name} has {_describe_seeds(seeds)}, "
                f"{name} has {_describe_seeds(other)}; compare runs of evaluate on the same seeds"
            )
        differing, one_sided = _differing_settings(first.get("env_config"), evaluation.get("env_config"))
        if differing:
            notes.append(f"{name}'s env settings differ from {first_name}'s at: {', '.join(differing)}")
        if one_sided:
            notes.append(
                f"settings only one of {first_name} and {name} records (a file written before the setting "
                f"was moved into the YAML has none; the golden episodes decide whether it changed): "
                f"{', '.join(one_sided)}"
            )
        for label, entry in evaluation["policies"].items():
            episodes = _by_seed(entry.get("episodes", []), seeds, f"{name}: policy {label!r}")
            if label in policies:
                kept = policies[label]
                if _returns(kept["episodes"]).tolist() != _returns(episodes).tolist():
                    raise UsageError(
                        f"policy {label!r} is in {kept['source']} and {name} with different returns: "
                        "rename one of them"
                    )
                continue
            policies[label] = {
                "env_id": evaluation.get("env_id"),
                "env_kwargs": evaluation.get("env_kwargs", {}),
                "env_config": evaluation.get("env_config"),
                "source": name,
                "episodes": episodes,
            }
    return {"seeds": seeds, "sources": [n for n, _ in named], "notes": notes, "policies": policies}


def _describe_seeds(seeds: list[int]) -> str:
    if not seeds:
        return "no seeds"
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{len(seeds)} seeds {seeds[0]}..{seeds[-1]}"
    shown = ", ".join(map(str, seeds[:5])) + (", ..." if len(seeds) > 5 else "")
    return f"{len(seeds)} seeds ({shown})"


def _by_seed(episodes: list[dict[str, Any]], seeds: list[int], what: str) -> list[dict[str, Any]]:
    """The episodes in the order of ``seeds``; a UsageError if they are not exactly those seeds."""
    by_seed = {int(e["seed"]): e for e in episodes}
    if len(by_seed) != len(episodes) or set(by_seed) != set(seeds):
        raise UsageError(f"{what}: its episodes' seeds are not the evaluation's seeds")
    return [by_seed[s] for s in seeds]


def _differing_settings(a: Any, b: Any, prefix: str = "") -> tuple[list[str], list[str]]:
    """The dotted keys where two env_config dicts differ: ``(values that differ, keys only one has)``.

    A key only one side records is kept apart: an evaluation written before a constant moved into
    the YAML has no such key, which says nothing about whether its value was the same.
    """
    if a is None or b is None:
        return [], []
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return ([prefix.rstrip(".")] if a != b else []), []
    differing: list[str] = []
    one_sided: list[str] = []
    for key in (k for k in dict.fromkeys([*a, *b]) if k not in _SETTINGS_NOT_COMPARED):
        if (key in a) != (key in b):
            one_sided.append(f"{prefix}{key}")
            continue
        inner_differing, inner_one_sided = _differing_settings(a[key], b[key], f"{prefix}{key}.")
        differing += inner_differing
        one_sided += inner_one_sided
    return differing, one_sided


def _values(episodes: list[dict[str, Any]], key: str) -> np.ndarray:
    """(n_episodes,) the episodes' ``key`` as floats, None (JSON's nan) as nan."""
    return np.array([math.nan if e.get(key) is None else float(e[key]) for e in episodes], dtype=float)


def _returns(episodes: list[dict[str, Any]]) -> np.ndarray:
    return _values(episodes, "return")


# ---- the statistics --------------------------------------------------------------------------------
def bootstrap_mean(
    values: Sequence[float] | np.ndarray,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
    confidence: float = CONFIDENCE,
) -> dict[str, Any]:
    """The mean of ``values`` (n,) with its bootstrap CI (the values resampled with replacement).

    Returns ``{"mean", "low", "high", "n", "method"}``: non-finite values are dropped (``n``
    counts the rest); ``method`` is ``"BCa"``, ``"percentile"`` (where BCa is undefined),
    ``"constant"`` (all values equal: the CI is [value, value]) or None (fewer than 2 values: no CI,
    low and high nan).
    """
    x = np.asarray(values, dtype=float).reshape(-1)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"mean": math.nan, "low": math.nan, "high": math.nan, "n": 0, "method": None}
    mean = float(np.mean(x))
    if x.size < 2:
        return {"mean": mean, "low": math.nan, "high": math.nan, "n": 1, "method": None}
    if np.ptp(x) == 0:
        return {"mean": mean, "low": mean, "high": mean, "n": int(x.size), "method": "constant"}
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            # BCa warns (and gives nan) when its acceleration is undefined; the percentile follows.
            warnings.simplefilter("ignore")
            result = scipy.stats.bootstrap(
                (x,),
                np.mean,
                n_resamples=n_resamples,
                confidence_level=confidence,
                method=method,
                vectorized=True,
                rng=np.random.default_rng(seed),
            )
        low, high = float(result.confidence_interval.low), float(result.confidence_interval.high)
        if math.isfinite(low) and math.isfinite(high):
            return {"mean": mean, "low": low, "high": high, "n": int(x.size), "method": method}
    return {"mean": mean, "low": math.nan, "high": math.nan, "n": int(x.size), "method": None}


def paired_wins(returns: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(n,) per seed: 1 where ``returns`` beat ``reference``, 0.5 on a tie, 0 below (nan if either is)."""
    wins = np.where(returns > reference, 1.0, np.where(returns == reference, 0.5, 0.0))
    return np.where(np.isfinite(returns) & np.isfinite(reference), wins, math.nan)


def iqm(scores: np.ndarray | Sequence[float]) -> float:
    """The interquartile mean of all of ``scores`` pooled: the mean once the lowest and the highest
    25% are cut (``scipy.stats.trim_mean(scores, 0.25, axis=None)``, rliable's IQM)."""
    return float(scipy.stats.trim_mean(np.asarray(scores, dtype=float), IQM_CUT, axis=None))


def stratified_bootstrap_iqm(
    matrix: np.ndarray | Sequence[Sequence[float]],
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
    confidence: float = CONFIDENCE,
) -> dict[str, Any]:
    """The IQM of a (training seed x episode) score matrix with a stratified bootstrap CI.

    ``matrix`` (S, E): row s holds the E episode returns of the learner trained with seed s.
    Each resample draws, independently for every row (the stratum: a training seed), E of that
    row's episodes with replacement, and takes the IQM of the S x E resampled scores pooled;
    the CI is the percentile interval of those IQMs (rliable's ``StratifiedBootstrap`` with
    the training seeds as its strata). Every seed thus keeps its weight in every resample.

    Returns ``{"iqm", "low", "high", "seeds", "episodes", "method"}`` (no CI, nan, with one episode
    per seed).
    """
    scores = np.asarray(matrix, dtype=float)
    if scores.ndim != 2 or scores.size == 0:
        raise ValueError(
            f"the score matrix must be (seeds, episodes) and non-empty, got shape {scores.shape}"
        )
    if not np.isfinite(scores).all():
        raise ValueError("the score matrix holds a non-finite score")
    n_seeds, n_episodes = scores.shape
    point = iqm(scores)
    out = {"iqm": point, "seeds": n_seeds, "episodes": n_episodes, "method": "stratified percentile"}
    if n_episodes < 2:
        return {**out, "low": math.nan, "high": math.nan, "method": None}
    rng = np.random.default_rng(seed)
    stats = np.empty(n_resamples)
    for start in range(0, n_resamples, _IQM_CHUNK):
        b = min(_IQM_CHUNK, n_resamples - start)
        picks = rng.integers(0, n_episodes, size=(b, n_seeds, n_episodes))  # within each row
        resampled = np.take_along_axis(np.broadcast_to(scores, (b, n_seeds, n_episodes)), picks, axis=2)
        stats[start : start + b] = scipy.stats.trim_mean(resampled.reshape(b, -1), IQM_CUT, axis=1)
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(stats, [tail, 100 - tail])
    return {**out, "low": float(low), "high": float(high)}


# ---- the online metrics of one policy --------------------------------------------------------------
def argmin_agreement(episodes: list[dict[str, Any]], gaits: Sequence[str] | None = None) -> dict[str, Any]:
    """Of the policy's decisions where eq. 16's pick was recorded (``predicted_argmin[j]`` >= 0),
    how many took it (in a GaitChoice env, ``gaits`` its gait list: ran its gait):
    ``{"decisions", "same", "share"}`` (share nan if none was recorded)."""
    known = same = 0
    for e in episodes:
        for d in decisions_of(e, gaits):
            if d.takes_argmin is not None:
                known += 1
                same += int(d.takes_argmin)
    return {"decisions": known, "same": same, "share": same / known if known else math.nan}


def policy_summary(
    episodes: list[dict[str, Any]],
    reference_episodes: list[dict[str, Any]],
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
    gaits: Sequence[str] | None = None,
) -> dict[str, Any]:
    """One policy against the reference policy; both lists of episodes in the same seed order (n,);
    ``gaits``: a GaitChoice env's gait list (None: a GaitTransition env).

    Returns the mean return, the paired difference to the reference (policy minus reference, per
    seed),
    the probability of improvement, falls (count, and share with a CI), the mean tracking cost
    and cost of transport (each ``bootstrap_mean``'s dict), and ``picks_argmin``.
    """

    def ci(values: np.ndarray) -> dict[str, Any]:
        return bootstrap_mean(values, n_resamples, seed)

    returns, reference = _returns(episodes), _returns(reference_episodes)
    falls = _values(episodes, "falls")
    return {
        "episodes": len(episodes),
        "return": ci(returns),
        "difference_to_reference": ci(returns - reference),
        "probability_of_improvement": ci(paired_wins(returns, reference)),
        "falls": {"count": int(np.nansum(falls)), "share": ci(falls)},
        "tracking_cost": ci(_values(episodes, "tracking_cost")),
        "cost_of_transport": ci(_values(episodes, "cost_of_transport")),
        "decisions": int(sum(int(e.get("decisions", 0)) for e in episodes)),
        "picks_argmin": argmin_agreement(episodes, gaits),
    }


# ---- the oracle's recorded decisions, offline ------------------------------------------------------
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


# ---- the per-switch table -------------------------------------------------------------------------
def per_switch(
    policies: Mapping[str, dict[str, Any]],
    decisions: list[RecordedDecision],
    picks: Mapping[str, list[int | None]],
) -> dict[str, dict[str, Any]]:
    """Per switch ("bound->gallop"; in a GaitChoice env per gait switched to, "to gallop", and
    :data:`GAIT_KEPT`: see :func:`decisions_of`), in order of first appearance:

    - ``policies[label]``: ``decisions`` (the policy's decisions of that switch, over its
      episodes), ``falls`` (its episodes that fell in the interval after such a decision),
      ``departs_share`` (of those decisions where eq. 16's pick was recorded, the share where
      the policy took another candidate, or ran another gait, than eq. 16's; nan where none was
      recorded);
    - ``oracle_decisions``: the oracle's recorded decisions of that switch, and
      ``mean_regret[chooser]``: at those, the mean realized cost of the chooser's pick above the
      least (argmin and each offline chooser).

    Falls before the first decision have the row ``"before the first decision"``.
    """
    table: dict[str, dict[str, Any]] = {}

    def row(name: str) -> dict[str, Any]:
        return table.setdefault(name, {"policies": {}, "oracle_decisions": 0, "mean_regret": {}})

    for label, entry in policies.items():
        counts: dict[str, list[int]] = {}  # switch -> [decisions, falls, known, departs]
        gaits = choice_gaits(entry.get("env_config"))
        for e in entry["episodes"]:
            made = decisions_of(e, gaits)
            for d in made:
                c = counts.setdefault(d.row, [0, 0, 0, 0])
                row(d.row)
                c[0] += 1
                if d.takes_argmin is not None:
                    c[2] += 1
                    c[3] += int(not d.takes_argmin)
            if e.get("falls"):
                if gaits is None:
                    name = e.get("fall_transition") or BEFORE_FIRST_DECISION
                else:  # the fall ends the interval of the last decision
                    name = made[-1].row if made else BEFORE_FIRST_DECISION
                row(name)
                counts.setdefault(name, [0, 0, 0, 0])[1] += 1
        for name, (n, falls, known, departs) in counts.items():
            table[name]["policies"][label] = {
                "decisions": n,
                "falls": falls,
                "departs_share": departs / known if known else math.nan,
            }
    for name in dict.fromkeys(d.switch for d in decisions):
        at = [i for i, d in enumerate(decisions) if d.switch == name]
        row(name)["oracle_decisions"] = len(at)
        for chooser, chosen in picks.items():
            regrets = [
                float(decisions[i].realized[chosen[i]] - decisions[i].realized.min())
                for i in at
                if chosen[i] is not None
            ]
            table[name]["mean_regret"][chooser] = float(np.mean(regrets)) if regrets else math.nan
    return table


# ---- everything ------------------------------------------------------------------------------------
def check_groups(groups: Mapping[str, Sequence[str]] | None, labels: Sequence[str]) -> None:
    """A UsageError if a group is empty or names a label that is not an evaluated policy."""
    for name, members in (groups or {}).items():
        if not members:
            raise UsageError(f"group {name!r} has no policy")
        unknown = [m for m in members if m not in labels]
        if unknown:
            raise UsageError(
                f"group {name!r} names {', '.join(map(repr, unknown))}, not among the evaluated "
                f"policies: {', '.join(labels)}"
            )


def check_reference(reference: str, labels: Sequence[str]) -> None:
    """A UsageError naming ``reference`` if it is not an evaluated policy."""
    if reference not in labels:
        raise UsageError(
            f"the reference {reference!r} is not among the evaluated policies: {', '.join(labels)}"
        )


def compare(
    combined: dict[str, Any],
    choosers: Mapping[str, OfflineChooser] | None = None,
    groups: Mapping[str, Sequence[str]] | None = None,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = DEFAULT_BOOTSTRAP_SEED,
    reference: str = ARGMIN,
) -> dict[str, Any]:
    """Everything, JSON-ready (nan as None), from :func:`combine_evaluations`' output.

    ``reference``: the label every policy is paired with (its return difference and P(improvement));
    one not among the evaluated policies is a UsageError naming it.

    ``choosers``: label -> offline chooser, replayed at the oracle's recorded decisions;
    ``groups``: name -> the labels of one learner's training seeds (for the IQM);
    ``n_resamples``, ``seed``: of every bootstrap. Keys: ``settings``, ``policies``
    (:func:`policy_summary` per label), ``offline`` (None without oracle records), ``groups``
    (name -> members, ``return_iqm`` and each member's mean return), ``reference_iqm`` (the
    reference's episodes as one row, for scale; None without groups; files written before the
    reference could be chosen call it ``argmin_iqm``), ``switches``
    (:func:`per_switch`), ``notes``.
    """
    policies = combined["policies"]
    check_reference(reference, list(policies))
    check_groups(groups, list(policies))
    if n_resamples < 1:
        raise UsageError(f"the number of resamples must be at least 1, got {n_resamples}")
    reference_episodes = policies[reference]["episodes"]
    summaries = {}
    for label, entry in policies.items():
        summary = policy_summary(
            entry["episodes"], reference_episodes, n_resamples, seed, choice_gaits(entry.get("env_config"))
        )
        if reference == ARGMIN:  # the key of the comparisons written before --reference
            summary["difference_to_argmin"] = summary["difference_to_reference"]
        summaries[label] = {"env_id": entry["env_id"], "source": entry["source"], **summary}
    oracle = find_oracle(policies)
    decisions = recorded_decisions(policies[oracle]["episodes"]) if oracle else []
    if choosers and not decisions:
        raise UsageError("offline choosers need an oracle's recorded decisions: none is in the evaluations")
    picks = offline_picks(decisions, choosers) if decisions else {}
    offline = None
    if decisions:
        offline = {
            "oracle": oracle,
            "decisions": len(decisions),
            "observation_width": int(decisions[0].observation.size),
            "choosers": {
                label: {
                    "observation_width": None if label == ARGMIN else observation_width(choosers[label]),
                    **offline_agreement(decisions, chosen),
                }
                for label, chosen in picks.items()
            },
        }
    grouped = {}
    for name, members in (groups or {}).items():
        matrix = np.stack([_returns(policies[m]["episodes"]) for m in members])
        grouped[name] = {
            "members": list(members),
            "return_iqm": stratified_bootstrap_iqm(matrix, n_resamples, seed),
            "member_mean_returns": {m: float(np.mean(matrix[i])) for i, m in enumerate(members)},
        }
    # The reference's IQM over its own episodes (one row), for scale beside the groups'.
    reference_iqm = (
        stratified_bootstrap_iqm(_returns(policies[reference]["episodes"])[None, :], n_resamples, seed)
        if grouped
        else None
    )
    seeds = combined["seeds"]
    return json_ready(
        {
            "settings": {
                "episodes": len(seeds),
                "seeds": seeds,
                "sources": combined["sources"],
                "confidence": CONFIDENCE,
                "n_resamples": n_resamples,
                "bootstrap_seed": seed,
                "reference": reference,
            },
            "policies": summaries,
            "offline": offline,
            "groups": grouped,
            "reference_iqm": reference_iqm,
            "switches": per_switch(policies, decisions, picks),
            "notes": list(combined.get("notes", [])),
        }
    )


# ---- markdown --------------------------------------------------------------------------------------
def _num(value: Any, spec: str = ".4g") -> str:
    return (
        "n/a"
        if value is None or (isinstance(value, float) and not math.isfinite(value))
        else f"{value:{spec}}"
    )


def _ci(cell: dict[str, Any], spec: str = ".4g") -> str:
    """``mean [low, high]``, or the mean alone where there is no CI."""
    if cell.get("low") is None:
        return _num(cell.get("mean"), spec)
    return f"{_num(cell['mean'], spec)} [{_num(cell['low'], spec)}, {_num(cell['high'], spec)}]"


def _share(value: Any) -> str:
    return "n/a" if value is None else f"{value:.0%}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
        *("| " + " | ".join(r) + " |" for r in rows),
    ]


def markdown_report(comparison: dict[str, Any]) -> str:
    """The comparison as markdown (for the README): the policy table, the offline agreement, the
    IQM over training seeds and the per-switch tables, each followed by what its columns mean."""
    s = comparison["settings"]
    seeds = s["seeds"]
    span = f"seeds {seeds[0]}..{seeds[-1]}" if seeds else "no seeds"
    ref = s["reference"]
    named = f"{ref} (eq. 16)" if ref == ARGMIN else ref
    lines = [
        f"Policies against {named} on the same {s['episodes']} episodes ({span}); "
        f"{s['confidence']:.0%} bootstrap CIs over the episodes ({s['n_resamples']} resamples).",
        "",
    ]
    rows = []
    for label, p in comparison["policies"].items():
        rows.append(
            [
                label,
                _ci(p["return"]),
                _ci(p["difference_to_reference"]),
                _ci(p["probability_of_improvement"], ".2f"),
                f"{p['falls']['count']} ({_share(p['falls']['share']['mean'])})",
                _ci(p["tracking_cost"]),
                _ci(p["cost_of_transport"], ".3f"),
                _share(p["picks_argmin"]["share"]),
            ]
        )
    lines += _table(
        [
            "policy",
            "return",
            f"return − {ref}",
            f"P(beats {ref})",
            "falls",
            "tracking cost",
            "CoT",
            "= argmin",
        ],
        rows,
    )
    lines += [
        "",
        f"return: mean episode return [95% CI]; return − {ref}: the mean over seeds of the policy's "
        f"return minus {ref}'s on the same seed; P(beats {ref}): the share of seeds where its return "
        "is higher (ties half); falls: episodes that fell (share); tracking cost: realized, sum of "
        "e^T Q e; CoT: cost of transport; = argmin: the share of its decisions where it took eq. 16's "
        "candidate (in GaitChoice: ran the gait of least predicted cost; n/a where eq. 16's pick was "
        "not recorded: the Blind envs, older files).",
    ]
    offline = comparison.get("offline")
    if offline:
        width = offline["observation_width"]
        seen = f"observations {width} wide" if width else "no observations recorded: argmin only"
        lines += [
            "",
            f"Offline, at the {offline['decisions']} decisions {offline['oracle']} recorded ({seen}):",
            "",
        ]
        rows = [
            [
                label,
                str(c["decisions"]),
                _share(c["best_share"]),
                _share(c["argmin_share"]),
                _num(c["mean_regret"], ".3f"),
            ]
            for label, c in offline["choosers"].items()
        ]
        lines += _table(["chooser", "decisions", "= oracle's best", "= argmin", "mean regret"], rows)
        lines += [
            "",
            "= oracle's best: the share of decisions where the chooser's pick has the least realized cost "
            "(1 s window); = argmin: where it is eq. 16's pick; mean regret: realized cost of its pick minus "
            "the least. A model narrower than the recorded observation is given its first entries (Blind: "
            "the first 24).",
        ]
    if comparison.get("groups"):
        lines += ["", "Across training seeds (IQM of the seed x episode return matrix):", ""]
        cells = [(name, g["return_iqm"]) for name, g in comparison["groups"].items()]
        reference_iqm = comparison.get("reference_iqm", comparison.get("argmin_iqm"))
        if reference_iqm:
            cells.append((f"{comparison['settings'].get('reference', ARGMIN)} (reference)", reference_iqm))
        rows = [[name, str(c["seeds"]), _ci({"mean": c["iqm"], **c})] for name, c in cells]
        lines += _table(["learner", "seeds", "return IQM [95% CI]"], rows)
        lines += [
            "",
            "IQM: the mean of the middle 50% of all its episode returns pooled over its training seeds; "
            "CI: stratified bootstrap, episodes resampled within each training seed.",
        ]
    switches = comparison["switches"]
    if switches:
        labels = list(comparison["policies"])
        lines += ["", "Per switch:", ""]
        rows = []
        for name, sw in switches.items():
            cells = [
                "{decisions} / {falls} / {share}".format(
                    decisions=c["decisions"], falls=c["falls"], share=_share(c["departs_share"])
                )
                if (c := sw["policies"].get(label))
                else "-"
                for label in labels
            ]
            rows.append([name, *cells])
        lines += _table(["switch", *(f"{label}: dec / falls / ≠ argmin" for label in labels)], rows)
        lines += [
            "",
            "dec: the policy's decisions of that switch; falls: its episodes that fell after such a "
            "decision; ≠ argmin: the share of those decisions where it took another candidate than eq. 16's "
            f"(GaitChoice: rows by the gait switched to, '{GAIT_KEPT}' for a keep; ≠ argmin: another gait "
            "than the least predicted cost's).",
        ]
        choosers = list(offline["choosers"]) if offline else []
        if choosers:
            lines += [""]
            rows = [
                [
                    name,
                    str(sw["oracle_decisions"]),
                    *(_num(sw["mean_regret"].get(c), ".3f") for c in choosers),
                ]
                for name, sw in switches.items()
                if sw["oracle_decisions"]
            ]
            lines += _table(["switch", "oracle decisions", *(f"{c} regret" for c in choosers)], rows)
            lines += [
                "",
                "regret: at the oracle's recorded decisions of that switch, the mean realized cost of the "
                "chooser's pick above the least.",
            ]
    for note in comparison.get("notes", []):
        lines += ["", f"Note: {note}"]
    return "\n".join(lines) + "\n"
