"""The files of a training run directory, and how they are written (never half-written)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

MODEL_FILE = "model.zip"  # the final model; baselines.selection.policies.PPO_MODEL_FILES
# its normalization statistics; baselines.selection.policies.VECNORMALIZE_FILE
VECNORMALIZE_FILE = "vecnormalize.pkl"
BEST_DIR = "best"  # the model of the best validation return, with its statistics
BEST_MODEL_FILE = "best_model.zip"


def atomic_save(save: Any, path: Path) -> None:
    """``save(tmp)`` then rename to ``path`` (never a half-written file at ``path``)."""
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    save(str(tmp))
    os.replace(tmp, path)
