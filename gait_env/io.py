"""Writing results: JSON-safe values, and files that are never left half-written."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np


def json_ready(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as plain Python, tuples as lists, and nan or inf as
    None (JSON has no nan), recursively through dicts and lists."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` through a temporary file beside ``path`` and a rename."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_json(data: Any, path: str | Path) -> Path:
    """Write ``data`` as indented JSON (see :func:`json_ready`), atomically."""
    return write_text_atomic(path, json.dumps(json_ready(data), indent=2) + "\n")


def format_value(value: Any, spec: str = ".3f", missing: str = "-", finite_only: bool = False) -> str:
    """A value as text for a table or a report: ``missing`` for None (and, with ``finite_only``,
    for NaN and infinities), yes/no for a bool, ``format(value, spec)`` for a float, else str."""
    if value is None or (finite_only and isinstance(value, float) and not math.isfinite(value)):
        return missing
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def source_commit() -> str | None:
    """The git commit of the checkout this package runs from (None outside a git checkout, or
    without git): the code a trained model or a result came from."""
    import subprocess

    try:
        command = ["git", "rev-parse", "HEAD"]
        here = Path(__file__).resolve().parent
        out = subprocess.run(command, capture_output=True, text=True, check=True, timeout=10, cwd=here)
        return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
