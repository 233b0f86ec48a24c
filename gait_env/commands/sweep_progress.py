"""The pieces of a sweep shared by ``gait-env cot`` and ``gait-env envelope``.

Their ``--workers`` and ``--no-progress`` options, the checks of ``--out`` and ``--workers``, the
options applied to the config, and the run: the announce line, a tqdm bar of the runs with the
falls so far (unless ``--no-progress``), the timed sweep, ``timing`` and ``settings.quick`` in its
data.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from gait_env.errors import ConfigError, UsageError

OnDone = Callable[[dict[str, Any]], None]
C = TypeVar("C")


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers`` (default: every core) and ``--no-progress``."""
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="processes (default: every core)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_sweep_arguments(args: argparse.Namespace) -> None:
    """``--out`` is a directory or does not exist yet; ``--workers`` is at least 1."""
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    if args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")


def apply_options(config: C, changes: Iterable[tuple[str, str, Any]]) -> C:
    """``config`` with each ``(option, field, value)`` whose value is not None replaced; a value
    the config refuses is a UsageError naming the option."""
    for option, name, value in changes:
        if value is not None:
            try:
                config = dataclasses.replace(config, **{name: value})  # type: ignore[type-var]
            except ConfigError as exc:
                raise UsageError(f"{option}: {exc}") from None
    return config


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
