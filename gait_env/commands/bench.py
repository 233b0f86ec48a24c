"""``gait-env bench``: time the MPC, the QP solvers and the closed loop; print a table, write JSON.

The figures are merged into ``--out`` (default ``bench.json``): keys from other
sections or other commands already in the file are kept.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from gait_env.bench import SECTIONS, check_sections, run_benchmark
from gait_env.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument(
        "--out", type=Path, default=Path("bench.json"), metavar="FILE", help="JSON file (default bench.json)"
    )
    parser.add_argument(
        "--quick", action="store_true", help="small budget: 1 s of recorded trot, one 3 s closed-loop run"
    )
    parser.add_argument(
        "--sections",
        metavar="A,B",
        help=f"comma-separated sections to run (default all: {', '.join(SECTIONS)})",
    )


def run(args: argparse.Namespace) -> int:
    """Run the benchmark."""
    sections = None
    if args.sections is not None:
        sections = [s.strip() for s in args.sections.split(",") if s.strip()]
        if not sections:
            raise UsageError("--sections: give at least one section name")
        check_sections(sections)
    if args.out.exists() and args.out.is_dir():
        raise UsageError(f"--out: {args.out} is a directory; give a file name")
    results = run_benchmark(args.out, quick=args.quick, sections=sections)
    print(format_table(results))
    print(f"\nwrote {args.out}")
    return 0


def _fmt(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1e-2 or abs(value) >= 1e4 else f"{value:.3f}"
    return str(value)


def _row_cells(row: dict[str, Any]) -> dict[str, Any]:
    """One table row: scalars as they are, timing dicts as their median and p95."""
    flat = {}
    for name, cell in row.items():
        if isinstance(cell, dict) and {"median", "p95"} <= set(cell):
            flat[f"{name}.med"] = cell["median"]
            flat[f"{name}.p95"] = cell["p95"]
        elif isinstance(cell, (int, float, str, bool)):
            flat[name] = cell
    return flat


def _matrix(title: str, rows: dict[str, dict[str, Any]]) -> list[str]:
    columns = list(dict.fromkeys(c for row in rows.values() for c in row))
    name_w = max(len(title), *(len(n) for n in rows))
    cells = {n: [_fmt(r.get(c, "-")) for c in columns] for n, r in rows.items()}
    widths = [max(len(c), *(len(cells[n][i]) for n in cells)) for i, c in enumerate(columns)]

    def line(first: str, values: list[str]) -> str:
        return f"{first:<{name_w}}  " + "  ".join(f"{v:>{w}}" for v, w in zip(values, widths, strict=True))

    return [line(title, columns)] + [line(n, cells[n]) for n in rows]


def format_table(results: dict[str, Any]) -> str:
    """Plain aligned text: the scalar figures, then each section's details (rows of dicts as tables)."""
    scalars = [(k, v) for k, v in results.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    lines = []
    if scalars:
        width = max(len(k) for k, _ in scalars)
        lines += [f"{k:<{width}}  {_fmt(v):>10}" for k, v in scalars]
    for key, value in results.items():
        if not isinstance(value, dict) or key in ("threads", "sections"):
            continue
        rows = {
            n: _row_cells(r)
            for n, r in value.items()
            if isinstance(r, dict) and not {"median", "p95"} <= set(r)
        }
        rows = {n: r for n, r in rows.items() if r}
        plain = _row_cells(value)
        lists = {n: v for n, v in value.items() if isinstance(v, list) and len(v) <= 10}
        lines.append("")
        if plain or lists:
            lines.append(
                f"{key}: "
                + ", ".join(f"{n}={_fmt(v)}" for n, v in plain.items())
                + "".join(f", {n}=[{', '.join(_fmt(x) for x in v)}]" for n, v in lists.items())
            )
        if rows:
            lines += _matrix(key, rows)
    return "\n".join(lines)
