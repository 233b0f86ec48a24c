"""The gait map of each selector: which gait it runs against the commanded forward speed.

From one GaitChoice ``evaluation.json`` (``gait-env evaluate --env GaitChoice-v1``): every decision
of every episode is a point (commanded forward speed when it was taken, the gait run after it:
:func:`baselines.analysis.choice_decisions.chosen_gaits`); the speeds are cut into bins of
``bin_width_m_s`` and, per policy and bin, the share of its decisions in each gait is counted.
A fall ends an episode, so a policy that falls often has fewer decisions at the speeds where it
falls; ``decisions`` per bin says how many there are.

The commanded speed is recorded per decision (``commanded_speeds_m_s``) by evaluate since the gait
map exists; for an older file it is rebuilt from each seed's command profile, the env's own
(``reset(seed)`` draws it before any action, so every policy sees the same one), read at the
decision times ``j * decision_period_s`` (the rebuilt speeds equal the recorded ones to 1e-9:
tests/test_gait_map.py). ``settings.speed_source`` says which.

For reference the map carries the speed schedule's switch speeds (the GaitTransition env's,
:class:`~gait_env.core.planning.candidates.SpeedGaitSchedule`) and the least-CoT crossovers of
the env's energy measure (the packaged ``configs/cot_schedule.yaml``).

Each policy's own switching speeds (:func:`switching_speeds`) are read off its map: where the
gait it runs most changes from one non-empty bin to the next (A to B), the speed at which B's
share overtakes A's, linear between the two bins' centres; with the Froude number v^2 / (g L)
(L the hip height, the model's home trunk height, as ``gait-env cot`` takes it).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from baselines.analysis.choice_decisions import choice_gaits, chosen_gaits
from baselines.selection.cot_schedule import load_schedule
from gait_env.core.planning.candidates import SpeedGaitSchedule
from gait_env.errors import UsageError
from gait_env.io import json_ready

DEFAULT_BIN_WIDTH_M_S = 0.25
SPEED_RECORDED = "recorded"
SPEED_REBUILT = "rebuilt from the seeds' command profiles"


def bin_edges(speeds: np.ndarray, width_m_s: float) -> np.ndarray:
    """Edges of bins ``width_m_s`` wide, on multiples of it, covering ``speeds`` (m/s)."""
    if not (math.isfinite(width_m_s) and width_m_s > 0):
        raise UsageError(f"the bin width must be a positive number of m/s, got {width_m_s}")
    low = math.floor(float(np.min(speeds)) / width_m_s)
    high = math.floor(float(np.max(speeds)) / width_m_s) + 1
    return np.arange(low, high + 1) * width_m_s


def rebuilt_speeds(evaluation: Mapping[str, Any], decisions: Mapping[int, int]) -> dict[int, list[float]]:
    """Seed -> the forward speed commanded at each of its first ``decisions[seed]`` decisions,
    from the env's command profile of that seed (the env made once from the evaluation's
    ``env_config``; MuJoCo loads, no step is taken)."""
    import gymnasium

    from gait_env.config_loader import from_dict
    from gait_env.envs import register_envs
    from gait_env.envs.choice.gait_choice_config import GaitChoiceConfig

    register_envs()
    config = from_dict(GaitChoiceConfig, evaluation["env_config"], "the evaluation's env_config")
    env = gymnasium.make(evaluation["env_id"], config=config)
    try:
        out = {}
        for seed, n in decisions.items():
            env.reset(seed=int(seed))
            profile = env.unwrapped.profile
            out[seed] = [float(profile.value_at(j * config.decision_period_s)[0]) for j in range(n)]
        return out
    finally:
        env.close()


def decision_points(evaluation: Mapping[str, Any]) -> tuple[dict[str, tuple[np.ndarray, list[str]]], str]:
    """Label -> (the commanded speeds (n,) m/s, the gaits run (n,)) over all its decisions, and the
    source of the speeds (:data:`SPEED_RECORDED` or :data:`SPEED_REBUILT`)."""
    gaits = choice_gaits(evaluation.get("env_config"))
    if gaits is None:
        raise UsageError(
            f"the gait map needs a GaitChoice evaluation; this one is of {evaluation.get('env_id')!r}"
        )
    policies = evaluation["policies"]
    recorded = all(
        e.get("commanded_speeds_m_s") is not None for entry in policies.values() for e in entry["episodes"]
    )
    if recorded:
        speeds_of = {
            (label, e["seed"]): e["commanded_speeds_m_s"]
            for label, entry in policies.items()
            for e in entry["episodes"]
        }
    else:
        longest: dict[int, int] = {}
        for entry in policies.values():
            for e in entry["episodes"]:
                longest[e["seed"]] = max(longest.get(e["seed"], 0), len(e.get("actions") or []))
        by_seed = rebuilt_speeds(evaluation, longest)
        speeds_of = {
            (label, e["seed"]): by_seed[e["seed"]][: len(e.get("actions") or [])]
            for label, entry in policies.items()
            for e in entry["episodes"]
        }
    points = {}
    for label, entry in policies.items():
        speeds: list[float] = []
        ran: list[str] = []
        for e in entry["episodes"]:
            chosen = chosen_gaits(e, gaits)
            speeds += list(speeds_of[(label, e["seed"])])[: len(chosen)]
            ran += chosen
        points[label] = (np.asarray(speeds, dtype=float), ran)
    return points, SPEED_RECORDED if recorded else SPEED_REBUILT


def switch_speed_markers(env_config: Mapping[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """The speed schedule's switch speeds and the packaged least-CoT crossovers of the env's
    energy measure: name -> [{"speed_m_s", "from", "to"}]."""
    speed = SpeedGaitSchedule()
    measure = str((env_config.get("reward") or {}).get("energy_measure", "mechanical"))
    cot = load_schedule(None, measure)

    def marks(gaits: Sequence[str], speeds: Sequence[float]) -> list[dict[str, Any]]:
        return [
            {"speed_m_s": float(v), "from": a, "to": b}
            for v, a, b in zip(speeds, gaits[:-1], gaits[1:], strict=True)
        ]

    return {
        "speed schedule": marks(speed.gaits, speed.upper_speeds_m_s),
        f"least CoT ({measure})": marks(cot.gaits, cot.switch_speeds_m_s),
    }


def hip_height_m() -> float:
    """L of the Froude number: the model's home trunk height (hips at trunk height), m."""
    from gait_env.sim.robot import MiniCheetah

    return MiniCheetah().nominal_height()


def switching_speeds(
    bins: Sequence[Mapping[str, Any]], most_run: Sequence[str | None], hip_height: float
) -> list[dict[str, Any]]:
    """A policy's switching speeds from its map (see the module docstring):
    ``[{"from", "to", "speed_m_s", "froude"}]``, by increasing speed. Empty bins are skipped."""
    from gait_env.studies.cost_of_transport import froude_number

    full = [(b, g) for b, g in zip(bins, most_run, strict=True) if g is not None]
    out = []
    for (lo, a), (hi, b) in itertools.pairwise(full):
        if a == b:
            continue
        c1, c2 = [(x["low_m_s"] + x["high_m_s"]) / 2 for x in (lo, hi)]
        d1 = lo["shares"][b] - lo["shares"][a]  # < 0: A leads in the lower bin
        d2 = hi["shares"][b] - hi["shares"][a]  # > 0: B leads in the upper one
        speed = c1 + (c2 - c1) * (-d1) / (d2 - d1)
        out.append(
            {"from": a, "to": b, "speed_m_s": float(speed), "froude": float(froude_number(speed, hip_height))}
        )
    return out


def gait_map(evaluation: Mapping[str, Any], bin_width_m_s: float = DEFAULT_BIN_WIDTH_M_S) -> dict[str, Any]:
    """The gait map of every policy of a GaitChoice ``evaluation`` (an ``evaluation.json`` dict),
    JSON-ready: ``settings`` (env id, episodes, bin edges, the speeds' source), ``gaits`` (the
    env's, in action order), ``markers`` (:func:`switch_speed_markers`) and per policy
    ``decisions``, ``bins`` ([{"low_m_s", "high_m_s", "decisions", "shares": {gait: share}}])
    ``most_run`` (per bin the gait of the largest share, None in an empty bin) and
    ``switching_speeds`` (:func:`switching_speeds`)."""
    points, source = decision_points(evaluation)
    gaits = choice_gaits(evaluation["env_config"]) or []
    every = np.concatenate([s for s, _ in points.values()] or [np.zeros(0)])
    if every.size == 0:
        raise UsageError("the evaluation holds no decisions")
    edges = bin_edges(every, bin_width_m_s)
    hip_height = hip_height_m()
    policies = {}
    for label, (speeds, ran) in points.items():
        which = np.clip(np.searchsorted(edges, speeds, side="right") - 1, 0, len(edges) - 2)
        ran_arr = np.asarray(ran)
        bins, most = [], []
        for b in range(len(edges) - 1):
            here = ran_arr[which == b]
            shares = {g: float(np.mean(here == g)) if here.size else 0.0 for g in gaits}
            bins.append(
                {
                    "low_m_s": float(edges[b]),
                    "high_m_s": float(edges[b + 1]),
                    "decisions": int(here.size),
                    "shares": shares,
                }
            )
            most.append(max(gaits, key=lambda g: shares[g]) if here.size else None)
        policies[label] = {"decisions": int(speeds.size), "bins": bins, "most_run": most}
        policies[label]["switching_speeds"] = switching_speeds(bins, most, hip_height)
    return json_ready(
        {
            "settings": {
                "env_id": evaluation.get("env_id"),
                "episodes": len(evaluation.get("seeds", [])),
                "bin_width_m_s": bin_width_m_s,
                "bin_edges_m_s": [float(x) for x in edges],
                "speed_source": source,
            },
            "gaits": gaits,
            "markers": switch_speed_markers(evaluation["env_config"]),
            "policies": policies,
        }
    )


def markdown_table(result: Mapping[str, Any]) -> str:
    """Per speed bin (rows) and policy (columns) the gait run most, with its share and the bin's
    decisions; then what the markers are."""
    labels = list(result["policies"])
    edges = result["settings"]["bin_edges_m_s"]
    lines = [
        f"Gait run most per commanded-speed bin ({result['settings']['env_id']}, "
        f"{result['settings']['episodes']} episodes; share of the bin's decisions, decisions in brackets).",
        "",
        "| speed m/s | " + " | ".join(labels) + " |",
        "|---|" + "---|" * len(labels),
    ]
    for b in range(len(edges) - 1):
        cells = []
        for label in labels:
            cell = result["policies"][label]["bins"][b]
            gait = result["policies"][label]["most_run"][b]
            cells.append("-" if gait is None else f"{gait} {cell['shares'][gait]:.0%} ({cell['decisions']})")
        lines.append(f"| {edges[b]:.2f}-{edges[b + 1]:.2f} | " + " | ".join(cells) + " |")
    lines.append("")
    for name, marks in result["markers"].items():
        shown = ", ".join(f"{m['from']}->{m['to']} at {m['speed_m_s']:.2f}" for m in marks) or "none"
        lines.append(f"- {name}: {shown} m/s")
    lines.append(f"- commanded speeds: {result['settings']['speed_source']}")
    lines += ["", "Switching speeds read off each map (where the most-run gait changes; m/s, Froude):", ""]
    for label, entry in result["policies"].items():
        shown = ", ".join(
            f"{m['from']}->{m['to']} at {m['speed_m_s']:.2f} ({m['froude']:.2f})"
            for m in entry["switching_speeds"]
        )
        lines.append(f"- {label}: {shown or 'no change'}")
    return "\n".join(lines) + "\n"
