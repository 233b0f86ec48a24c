"""Run the oracle on seeded episodes and keep its decisions (``gait-env collect``)."""

from __future__ import annotations

from pathlib import Path

from baselines.evaluation.evaluate import evaluate, parse_policies, write_outputs
from baselines.selection.decision_data import DECISIONS_FILE, DecisionData, decisions_from_evaluation


def collect(
    env_id: str, seeds_start: int, episodes: int, out_dir: Path, workers: int = 1, progress: bool = True
) -> DecisionData:
    """Run the oracle on episodes ``seeds_start ..`` and write ``out_dir/decisions.npz`` and the
    evaluation it came from (``out_dir/evaluation.json``)."""
    evaluation = evaluate(
        parse_policies("oracle"), env_id, episodes, seeds_start, progress=progress, workers=workers
    )
    data = decisions_from_evaluation(evaluation)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_outputs(evaluation, out_dir)
    data.save(out_dir / DECISIONS_FILE)
    return data
