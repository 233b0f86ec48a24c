"""One episode of one policy in one env, and what ``evaluate`` keeps of it."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines.selection.choice_selectors import is_choice_env


@dataclass
class EpisodeResult:
    """One episode under one policy: sums over its steps (the env's ``info``), and the actions."""

    seed: int
    ret: float = 0.0
    tracking_cost: float = 0.0
    force_cost: float = 0.0
    fell: bool = False
    decisions: int = 0
    sim_time_s: float = 0.0
    energy_j: float = 0.0
    distance_m: float = 0.0
    mpc_failures: int = 0
    candidate_failures: int = 0
    wall_s: float = 0.0  # predict + step over the decisions, s
    chosen_actions: list[int] = field(default_factory=list)
    # Per decision, the index of the least predicted cost (eq. 16's choice; -1 where the info
    # holds no predicted costs: the Blind variant).
    predicted_argmin: list[int] = field(default_factory=list)
    # Per decision, for a policy that tries every candidate (the oracle's ``last_costs``): the
    # realized cost of each candidate, the predicted costs (inf where failed; empty lists in the
    # Blind variant) and the observation the decision was taken on.
    realized_candidate_costs: list[list[float]] = field(default_factory=list)
    predicted_candidate_costs: list[list[float]] = field(default_factory=list)
    observations: list[list[float]] = field(default_factory=list)
    # Per decision, the switch it decides ("bound->gallop"); the switch of the decision whose
    # interval ended in the fall (None: no fall, or a fall before the first decision).
    transitions: list[str] = field(default_factory=list)
    fall_transition: str | None = None
    # GaitChoice envs only (None elsewhere, so that GaitTransition's records keep their keys):
    # per decision, the forward speed commanded when it was taken, m/s, and the gait that ran
    # after it (the info's ``chosen_gait``: the running gait on a keep), for the gait map.
    commanded_speeds_m_s: list[float] | None = None
    gaits: list[str] | None = None


def run_episode(env: Any, policy: Any, seed: int) -> EpisodeResult:
    """One episode of ``policy`` in ``env`` from ``reset(seed=seed)``."""
    result = EpisodeResult(seed)
    choice = is_choice_env(env)
    if choice:
        result.commanded_speeds_m_s, result.gaits = [], []
    policy.reset(seed)
    obs, info = env.reset(seed=seed)
    done = False
    while not done:
        decision = bool(info.get("decision", True))
        predicted = info.get("candidate_costs")
        if decision:
            result.transitions.append(f"{info.get('current_gait')}->{info.get('target_gait')}")
            decision_obs = obs
            if choice:
                commanded_m_s = float(env.unwrapped.command_now()[0])
        start = time.perf_counter()
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        elapsed = time.perf_counter() - start
        done = terminated or truncated
        result.ret += float(reward)
        result.tracking_cost += info["cost_tracking"]
        result.force_cost += info["cost_force"]
        result.energy_j += info["energy_j"]
        result.distance_m += info["distance_m"]
        result.mpc_failures += info["mpc_failures"]
        result.candidate_failures += info["candidate_failures"]
        if info["fell"] and not result.fell:
            result.fell = True
            result.fall_transition = result.transitions[-1] if result.transitions else None
        if decision:
            result.decisions += 1
            result.wall_s += elapsed
            result.chosen_actions.append(int(np.asarray(action).reshape(-1)[0]))
            result.predicted_argmin.append(int(np.argmin(predicted)) if predicted is not None else -1)
            if choice:
                result.commanded_speeds_m_s.append(commanded_m_s)
                result.gaits.append(str(info["chosen_gait"]))
            realized = getattr(policy, "last_costs", None)
            if realized is not None:
                result.realized_candidate_costs.append([float(c) for c in realized])
                result.predicted_candidate_costs.append(
                    [] if predicted is None else [float(c) for c in predicted]
                )
                result.observations.append([float(x) for x in np.asarray(decision_obs).reshape(-1)])
    result.sim_time_s = float(info["time_s"])
    return result
