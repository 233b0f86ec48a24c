"""Compare evaluated policies with a reference policy (argmin, the paper's eq. 16, by default;
the speed schedule for GaitChoice): bootstrap CIs, paired differences, agreement with argmin and
the oracle, the IQM over training seeds, a per-switch table.

The input is one or more ``evaluation.json`` dicts written by ``gait-env evaluate`` on the SAME
seeds (:func:`load_evaluations` / :func:`combine_evaluations` refuse others); :func:`compare`
returns a JSON-ready dict of everything, and
:func:`baselines.analysis.comparison_report.markdown_report` renders it as markdown. The statistics
are :mod:`baselines.analysis.bootstrap`'s, the offline replay :mod:`baselines.analysis.offline_decisions`'.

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
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.analysis.bootstrap import (
    CONFIDENCE,
    DEFAULT_BOOTSTRAP_SEED,
    DEFAULT_RESAMPLES,
    bootstrap_mean,
    paired_wins,
    stratified_bootstrap_iqm,
)
from baselines.analysis.choice_decisions import choice_gaits, decisions_of
from baselines.analysis.offline_decisions import (
    ARGMIN,
    OfflineChooser,
    RecordedDecision,
    find_oracle,
    observation_width,
    offline_agreement,
    offline_picks,
    recorded_decisions,
)
from baselines.evaluation.evaluation_report import BEFORE_FIRST_DECISION
from gait_env.errors import UsageError
from gait_env.io import json_ready

# Env settings that may differ between combined evaluations without changing the episodes.
_SETTINGS_NOT_COMPARED = ("observe_costs", "record_timing", "render")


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
