"""Seeded episodes of the registered GaitTransition ids, recorded for the golden test.

Not a test module: ``tests/test_golden_episodes.py`` replays these episodes and compares them
with ``tests/golden/episodes.json``; running this file writes that JSON anew::

    python tests/golden_episodes.py

Regenerate it only together with a new env version (see the env card's "Version History"):
a golden file rewritten under the same id breaks the id's promise.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import golden_recording
from golden_recording import GOLDEN_SEEDS, POLICIES

GOLDEN_FILE = Path(__file__).parent / "golden" / "episodes.json"

__all__ = ["GOLDEN_FILE", "GOLDEN_SEEDS", "POLICIES", "record_all", "record_episode"]


def record_episode(env_id: str, seed: int, policy: str) -> dict[str, Any]:
    """One episode of ``env_id`` (:func:`golden_recording.record_episode`) under ``policy``."""
    from baselines.selection.selectors import ArgminSelector

    return golden_recording.record_episode(env_id, seed, policy, ArgminSelector)


def record_all() -> list[dict[str, Any]]:
    """Every golden episode: each id of ``ENV_IDS`` x ``POLICIES`` x ``GOLDEN_SEEDS``."""
    from gait_env.envs import ENV_IDS

    return golden_recording.record_all(ENV_IDS, record_episode)


def main() -> int:
    return golden_recording.write_golden(GOLDEN_FILE, record_all)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.exit(main())
