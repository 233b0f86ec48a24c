"""How the GaitChoice reward's energy weight was chosen: tracking cost and energy per episode.

Runs the GaitTransition speed schedule (:class:`baselines.selection.choice_selectors.
SpeedScheduleSelector`) in ``GaitChoice-v1`` on training-split episodes (the split's collection
seeds, :meth:`gait_env.envs.seed_splits.SeedSplits.collection_seeds`; never validation or test)
and prints, per episode and over them, the tracking cost and the energy of both measures, and
the weight that makes the two terms' means equal (mean tracking cost / mean energy, 1/J)::

    python -m baselines.analysis.choice_reward_weight --episodes 6 --out /tmp/choice_scale.json

The env card (:class:`gait_env.envs.choice.gait_choice.GaitChoiceEnv`, "The energy weight") gives the
figures behind :data:`gait_env.envs.choice.gait_choice_config.DEFAULT_ENERGY_WEIGHT`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np


def measure(episodes: int) -> dict[str, Any]:
    """Per-episode tracking cost, energies (J) and simulated time (s) under the speed schedule."""
    import gymnasium
    from threadpoolctl import threadpool_limits

    from baselines.selection.choice_selectors import SpeedScheduleSelector
    from gait_env.envs import register_envs
    from gait_env.envs.seed_splits import load_splits

    register_envs()
    seeds = load_splits().collection_seeds(episodes)
    env = gymnasium.make("GaitChoice-v1", observe_costs=False)
    policy = SpeedScheduleSelector(env)
    rows = []
    with threadpool_limits(1):
        for seed in seeds:
            obs, info = env.reset(seed=seed)
            sums = {"tracking": 0.0, "mechanical_j": 0.0, "electrical_j": 0.0, "fell": False}
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
                sums["tracking"] += info["cost_tracking"]
                sums["mechanical_j"] += info["energy_j"]
                sums["electrical_j"] += info["electrical_energy_j"]
                sums["fell"] = sums["fell"] or info["fell"]
                done = terminated or truncated
            rows.append({"seed": seed, **sums, "time_s": info["time_s"]})
    env.close()
    tracking = np.array([r["tracking"] for r in rows])
    out: dict[str, Any] = {"episodes": rows, "tracking": _spread(tracking)}
    for measure_name in ("mechanical", "electrical"):
        energy = np.array([r[f"{measure_name}_j"] for r in rows])
        weight = float(tracking.mean() / energy.mean())
        out[measure_name] = {"energy_j": _spread(energy), "equal_means_weight_per_j": weight}
    return out


def _spread(values: np.ndarray) -> dict[str, float]:
    return {"mean": float(values.mean()), "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6, help="training-split episodes (default 6)")
    parser.add_argument("--out", type=Path, default=None, help="write the figures to this JSON file")
    args = parser.parse_args(argv)
    result = measure(args.episodes)
    for row in result["episodes"]:
        print(
            f"seed {row['seed']}: tracking {row['tracking']:.1f}, mechanical {row['mechanical_j']:.0f} J, "
            f"electrical {row['electrical_j']:.0f} J, {row['time_s']:.2f} s{', fell' if row['fell'] else ''}"
        )
    t = result["tracking"]
    print(f"tracking cost per episode: {t['mean']:.1f} +- {t['std']:.1f}")
    for name in ("mechanical", "electrical"):
        e = result[name]
        print(
            f"{name}: {e['energy_j']['mean']:.0f} +- {e['energy_j']['std']:.0f} J per episode; "
            f"equal means at weight {e['equal_means_weight_per_j']:.3g} per J"
        )
    if args.out is not None:
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
