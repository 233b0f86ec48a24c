"""A policy's decisions as evaluate recorded them, read the same way for both families of envs.

A GaitTransition decision answers a switch the env asked for ("bound->gallop") with a candidate
phase; a GaitChoice decision picks a gait, and its recorded ``transitions`` are "trot->trot" (the
env asks for nothing). :func:`decisions_of` gives each decision its row for the per-switch table
and whether it took eq. 16's pick; :func:`chosen_gaits` the gait run after each GaitChoice
decision, for the gait map (:mod:`baselines.analysis.gait_map`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

GAIT_KEPT = "gait kept"  # the per-switch row of a GaitChoice decision that kept its gait


def choice_gaits(env_config: Mapping[str, Any] | None) -> list[str] | None:
    """The gait list of a GaitChoice evaluation's ``env_config`` (its gait actions 1 + i run
    gait i), or None for a GaitTransition env."""
    if isinstance(env_config, Mapping) and "decision_period_s" in env_config and "gaits" in env_config:
        return [str(g) for g in env_config["gaits"]]
    return None


@dataclass(frozen=True)
class Decision:
    """One decision of a policy's episode: its per-switch row, and whether it took eq. 16's pick
    (None where that pick was not recorded)."""

    row: str
    takes_argmin: bool | None


def decisions_of(episode: Mapping[str, Any], gaits: Sequence[str] | None = None) -> list[Decision]:
    """The episode's decisions. In a GaitTransition env (``gaits`` None) the row is the switch the
    env asked for ("bound->gallop") and eq. 16's pick is the candidate index. In a GaitChoice env
    (``gaits``: the env's gait list) the row is the gait switched to ("to gallop") or
    :data:`GAIT_KEPT`, from the recorded ``gaits`` (the gait run after each decision) or, in an
    older record, from the action (0 keeps, 1 + i switches to gait i); eq. 16's pick is the gait
    of least predicted cost, so a keep and a switch to the running gait are the same choice."""
    actions = list(episode.get("actions") or [])
    picks = list(episode.get("predicted_argmin") or [])
    switches = list(episode.get("transitions") or [])
    chosen = chosen_gaits(episode, gaits) if gaits is not None else []
    out: list[Decision] = []
    for j, action in enumerate(actions):
        pick = picks[j] if j < len(picks) and picks[j] is not None and picks[j] >= 0 else None
        if gaits is None:
            row = switches[j] if j < len(switches) else "?"
            out.append(Decision(row, None if pick is None else action == pick))
            continue
        current = switches[j].partition("->")[0]
        row = GAIT_KEPT if chosen[j] == current else f"to {chosen[j]}"
        least = None if pick is None else (current if pick == 0 else gaits[pick - 1])
        out.append(Decision(row, None if least is None else chosen[j] == least))
    return out


def chosen_gaits(episode: Mapping[str, Any], gaits: Sequence[str]) -> list[str]:
    """The gait run after each of a GaitChoice episode's decisions: the recorded ``gaits``, or in
    an older record the running gait (``transitions``' left side) on a keep and gait ``action - 1``
    on a switch."""
    recorded = episode.get("gaits")
    if recorded:
        return [str(g) for g in recorded]
    switches = list(episode.get("transitions") or [])
    return [
        switches[j].partition("->")[0] if action == 0 else str(gaits[action - 1])
        for j, action in enumerate(episode.get("actions") or [])
    ]
