"""The run of a sweep shared by ``gait-env cot`` and ``gait-env envelope``.

Prints the announce line, draws a tqdm bar of the runs with the falls so far (unless
``--no-progress``), times the sweep and adds ``timing`` and ``settings.quick`` to its data.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

OnDone = Callable[[dict[str, Any]], None]


def run_sweep(
    args: argparse.Namespace,
    desc: str,
    announce: str,
    n_runs: int,
    sweep: Callable[[OnDone], dict[str, Any]],
) -> dict[str, Any]:
    """Print ``announce``, create ``args.out``, run ``sweep(on_done)`` under a bar named ``desc``
    of ``n_runs`` runs, and return its data with ``timing`` (workers, wall time) and
    ``settings["quick"]``."""
    print(announce, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    bar = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=n_runs, unit="run", desc=desc)
    falls = 0

    def on_done(record: dict[str, Any]) -> None:
        nonlocal falls
        falls += bool(record["fell"])
        if bar is not None:
            bar.set_postfix_str(f"{record['gait']}, {falls} falls", refresh=False)
            bar.update()

    start = time.perf_counter()
    try:
        data = sweep(on_done)
    finally:
        if bar is not None:
            bar.close()
    data["timing"] = {"workers": args.workers, "wall_time_s": time.perf_counter() - start}
    data["settings"]["quick"] = bool(args.quick)
    return data
