"""The output of the report commands (``gait-env compare``, ``gait-env gaitmap``).

Everything is computed before this is called: only then is the directory created and each file
written (each through a rename).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any


def write_report(
    out: Path,
    stem: str,
    data: dict[str, Any],
    report: str,
    plot: Callable[[dict[str, Any], Path], Path],
    png_name: str,
) -> None:
    """Write ``data`` to ``out/<stem>.json``, the Markdown ``report`` to ``out/<stem>.md`` and
    ``plot(data, out/png_name)``; print the report and the three paths."""
    from gait_env.io import write_json, write_text_atomic

    out.mkdir(parents=True, exist_ok=True)
    json_path = write_json(data, out / f"{stem}.json")
    md_path = write_text_atomic(out / f"{stem}.md", report)
    png_path = plot(data, out / png_name)
    print(report)
    print(f"wrote {json_path}, {md_path} and {png_path}")
