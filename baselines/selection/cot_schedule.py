"""The ``cot`` selector's schedule: the least-CoT gait against commanded speed, as shipped data.

``gait-env cot`` writes its sweep to a JSON file (``docs/cot/cot.json`` in the repository), which a
pip-installed package does not carry. What the ``cot`` selector needs from it is small: for each
energy measure, the gaits in the order the crossovers pass them and the crossover speeds. They are
written once to the packaged ``configs/cot_schedule.yaml`` by

    python -m baselines.selection.cot_schedule docs/cot/cot.json --out configs/cot_schedule.yaml

(:func:`write_schedules`: never by hand; ``tests/test_cot_schedule.py`` checks that the packaged
values equal what ``docs/cot/cot.json`` gives, so a new sweep without a new schedule fails). The
file names the JSON it came from and the commit that ran the sweep.

:func:`schedule_from_cot` turns the JSON's ``least`` rows and ``crossovers`` of one measure into
the same :class:`CotSchedule`, so the selector reads either a sweep of one's own (a ``.json`` path)
or the packaged YAML (the default).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from gait_env.config_loader import from_dict, packaged_config, read_yaml, to_dict
from gait_env.errors import ConfigError
from gait_env.io import write_text_atomic

COT_SCHEDULE_FILE = packaged_config("cot_schedule.yaml")
MEASURES = ("mechanical", "electrical")

_HEADER = """\
# The cot selector's schedule (baselines.selection.choice_selectors, `evaluate --policies cot`):
# per energy measure, the least-CoT gaits in the order gait-env cot's crossovers pass them and
# the crossover speeds, m/s (gaits[i] below switch_speeds_m_s[i], gaits[i + 1] above it; the
# selector adds 0.1 m/s of hysteresis). GENERATED, do not edit: from gait-env cot's JSON by
#
#   python -m baselines.selection.cot_schedule docs/cot/cot.json --out configs/cot_schedule.yaml
#
# tests/test_cot_schedule.py checks these values equal what docs/cot/cot.json gives.
"""


@dataclass(frozen=True)
class CotSchedule:
    """One measure's least-CoT gaits (``gaits``) and the speeds between them, m/s, increasing."""

    gaits: tuple[str, ...]
    switch_speeds_m_s: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.gaits) != len(self.switch_speeds_m_s) + 1:
            raise ConfigError(
                f"gaits has {len(self.gaits)} entries and switch_speeds_m_s {len(self.switch_speeds_m_s)}: "
                "one more gait than speeds is needed"
            )
        speeds = self.switch_speeds_m_s
        if any(b <= a for a, b in itertools.pairwise(speeds)) or any(s <= 0 for s in speeds):
            raise ConfigError(f"switch_speeds_m_s = {list(speeds)} must be positive and increasing")


@dataclass(frozen=True)
class CotSchedules:
    """Both measures' schedules and where they came from."""

    source: str
    sweep_commit: str
    mechanical: CotSchedule
    electrical: CotSchedule


def schedule_from_cot(data: Mapping[str, Any], measure: str, source: str = "") -> CotSchedule:
    """The least-CoT schedule of ``measure`` in ``gait-env cot``'s JSON ``data``: the least gait at
    the lowest speed, then each crossover's ``to`` gait, switching at its ``speed_m_s``; crossovers
    that do not chain (``from`` not the gait before) are a ConfigError naming ``source``."""
    if measure not in MEASURES:
        raise ConfigError(f"unknown energy measure {measure!r}; known: {', '.join(MEASURES)}")
    try:
        least = [row[measure]["gait"] for row in data["least"] if row[measure] is not None]
        crossings = data["crossovers"][measure]
    except (KeyError, TypeError):
        raise ConfigError(
            f"{source}: holds no least-CoT gaits and crossovers of the {measure} measure"
        ) from None
    if not least:
        raise ConfigError(f"{source}: no speed has a least-CoT gait under the {measure} measure")
    gaits = [least[0]] + [c["to"] for c in crossings]
    for before, c in zip(gaits[:-1], crossings, strict=True):
        if c["from"] != before:
            raise ConfigError(f"{source}: the {measure} crossovers do not chain ({before} then {c['from']})")
    return CotSchedule(tuple(gaits), tuple(float(c["speed_m_s"]) for c in crossings))


def schedules_from_cot(path: str | Path) -> CotSchedules:
    """Both measures' schedules of the ``gait-env cot`` JSON file at ``path``."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"gait-env cot's table not found: {path}")
    data = json.loads(path.read_text())
    return CotSchedules(
        source=path.as_posix(),
        sweep_commit=str(data.get("settings", {}).get("commit", "unknown")),
        mechanical=schedule_from_cot(data, "mechanical", str(path)),
        electrical=schedule_from_cot(data, "electrical", str(path)),
    )


def write_schedules(cot_json: str | Path, out: str | Path = COT_SCHEDULE_FILE) -> CotSchedules:
    """Write the schedules of ``cot_json`` to the YAML file ``out`` (floats exact); returns them."""
    schedules = schedules_from_cot(cot_json)
    write_text_atomic(out, _HEADER + yaml.safe_dump(to_dict(schedules), sort_keys=False))
    return schedules


def load_schedules(path: str | Path = COT_SCHEDULE_FILE) -> CotSchedules:
    """The schedules of a YAML file written by :func:`write_schedules` (the packaged one by default)."""
    return from_dict(CotSchedules, read_yaml(path), source=str(path))


def load_schedule(path: str | Path | None = None, measure: str = "mechanical") -> CotSchedule:
    """``measure``'s schedule from ``path``: a ``gait-env cot`` JSON file, a YAML file of
    :func:`write_schedules`, or None for the packaged one."""
    if measure not in MEASURES:
        raise ConfigError(f"unknown energy measure {measure!r}; known: {', '.join(MEASURES)}")
    if path is not None and Path(path).suffix == ".json":
        if not Path(path).is_file():
            raise ConfigError(f"gait-env cot's table not found: {path}")
        return schedule_from_cot(json.loads(Path(path).read_text()), measure, str(path))
    return getattr(load_schedules(COT_SCHEDULE_FILE if path is None else path), measure)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.selection.cot_schedule",
        description="write the cot selector's schedule from gait-env cot's JSON",
    )
    parser.add_argument("cot_json", help="gait-env cot's cot.json (the repository's: docs/cot/cot.json)")
    parser.add_argument(
        "--out", default=str(COT_SCHEDULE_FILE), help="the YAML file (default: the packaged one)"
    )
    args = parser.parse_args(argv)
    try:
        schedules = write_schedules(args.cot_json, args.out)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for measure in MEASURES:
        s = getattr(schedules, measure)
        print(f"{measure}: {' | '.join(s.gaits)} at {', '.join(f'{v:.3f}' for v in s.switch_speeds_m_s)} m/s")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
