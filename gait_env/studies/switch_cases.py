"""The switch table's cases: ``configs/switches.yaml`` read and checked, and expanded into rows.

Each entry of the file is a switch from a steady gait, run once per yaw rate of the entry
(:func:`expand_cases`); :func:`check_schedule` keeps the schedule-driven ones to switches the
env asks for, and :func:`select_cases` picks cases by name. :mod:`gait_env.studies.switch_table` runs them.
"""

from __future__ import annotations

import dataclasses
import fnmatch
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from gait_env.config_loader import check_range, from_dict, packaged_config, read_yaml
from gait_env.core.gait.gaits import get_gait
from gait_env.core.planning.candidates import SpeedGaitSchedule
from gait_env.errors import ConfigError
from gait_env.studies.gait_run import MAX_SPEED_X_M_S, MAX_YAW_RATE_RAD_S

SWITCHES_FILE = packaged_config("switches.yaml")
MIN_SWITCH_TIME_S = 1.0  # the gait must be steady at the switch: from rest, give it a second at least


# ---- configuration ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SwitchEntry:
    """One switch of the table, run once per yaw rate.

    Attributes:
        from_gait, to_gait: gait names from the library (different).
        speed_from: forward speed command before the switch, m/s (body frame).
        speed_to: forward speed command from the switch, m/s.
        yaw_rates_rad_s: yaw-rate commands, one case each, rad/s (counter-clockwise +); the yaw
            rate holds before and after the switch.
    """

    from_gait: str
    to_gait: str
    speed_from: float
    speed_to: float
    yaw_rates_rad_s: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        get_gait(self.from_gait)
        get_gait(self.to_gait)
        if self.from_gait == self.to_gait:
            raise ConfigError(f"from_gait and to_gait are both {self.from_gait!r}: not a switch")
        for name in ("speed_from", "speed_to"):
            check_range(name, getattr(self, name), -MAX_SPEED_X_M_S, MAX_SPEED_X_M_S)
        if not self.yaw_rates_rad_s:
            raise ConfigError("yaw_rates_rad_s: needs at least one yaw rate")
        for i, rate in enumerate(self.yaw_rates_rad_s):
            check_range(f"yaw_rates_rad_s[{i}]", rate, -MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S)
        if len(set(self.yaw_rates_rad_s)) != len(self.yaw_rates_rad_s):
            raise ConfigError(f"yaw_rates_rad_s has duplicates: {list(self.yaw_rates_rad_s)}")


@dataclass(frozen=True)
class QuickConfig:
    """The ``--quick`` table (for tests): a few named cases at a few candidate indices."""

    cases: tuple[str, ...] = ()
    phases: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        for i, index in enumerate(self.phases):
            if isinstance(index, bool) or not isinstance(index, int) or index < 0:
                raise ConfigError(f"phases[{i}]: expected a candidate index >= 0, got {index!r}")
        if len(set(self.phases)) != len(self.phases):
            raise ConfigError(f"phases has duplicates: {list(self.phases)}")


@dataclass(frozen=True)
class SwitchTableConfig:
    """The contents of ``configs/switches.yaml``.

    Attributes:
        switch_time_s: when each switch is decided, s (moved to the next MPC step); the
            from-gait runs from the home pose until then.
        switches: the switches, each run at every yaw rate of its entry.
        quick: the cases and candidate indices of ``--quick``.
    """

    switch_time_s: float = 3.0
    switches: tuple[SwitchEntry, ...] = ()
    quick: QuickConfig = field(default_factory=QuickConfig)

    def __post_init__(self) -> None:
        check_range("switch_time_s", self.switch_time_s, MIN_SWITCH_TIME_S, 60.0)
        if not self.switches:
            raise ConfigError("switches: needs at least one switch")
        names = [case.name for case in expand_cases(self.switches)]
        doubled = sorted({n for n in names if names.count(n) > 1})
        if doubled:
            raise ConfigError(f"switches: cases listed twice: {', '.join(doubled)}")
        unknown = [n for n in self.quick.cases if n not in names]
        if unknown:
            raise ConfigError(f"quick.cases: unknown case {unknown[0]!r}; cases: {', '.join(names)}")


def load_switch_config(path: str | Path | None = None) -> SwitchTableConfig:
    """The table's cases from ``path`` (default ``configs/switches.yaml``); errors name the file."""
    path = Path(path) if path is not None else SWITCHES_FILE
    raw = read_yaml(path)
    entries = raw.get("switches")
    if isinstance(entries, list):
        required = [f.name for f in dataclasses.fields(SwitchEntry) if f.default is dataclasses.MISSING]
        for i, entry in enumerate(entries):
            if isinstance(entry, Mapping):
                missing = [name for name in required if name not in entry]
                if missing:
                    raise ConfigError(f"{path}: switches[{i}]: missing key {missing[0]!r}")
    return from_dict(SwitchTableConfig, raw, source=str(path))


# ---- cases ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SwitchCase:
    """One row of the table: a switch at one yaw rate (see :class:`SwitchEntry`), decided
    ``switch_step`` MPC steps after the table's switch time (each step finds the from-gait at
    another phase of its cycle, as the env's decisions do)."""

    from_gait: str
    to_gait: str
    speed_from: float
    speed_to: float
    yaw_rate: float = 0.0
    switch_step: int = 0

    @property
    def switch_name(self) -> str:
        """``FROM-TO``, with ``-yaw+W`` or ``-yaw-W`` when turning (e.g. ``trot-bound-yaw+0.5``)."""
        turn = f"-yaw{self.yaw_rate:+g}" if self.yaw_rate else ""
        return f"{self.from_gait}-{self.to_gait}{turn}"

    @property
    def name(self) -> str:
        """:attr:`switch_name`, with ``@+K`` for a switch K MPC steps later (``bound-gallop@+3``)."""
        later = f"@+{self.switch_step}" if self.switch_step else ""
        return f"{self.switch_name}{later}"


def expand_cases(switches: Sequence[SwitchEntry], switch_steps: int = 1) -> list[SwitchCase]:
    """One case per entry, yaw rate and switch step (0 to ``switch_steps - 1``), in the file's
    order, the steps of a switch together."""
    return [
        SwitchCase(e.from_gait, e.to_gait, e.speed_from, e.speed_to, float(rate), step)
        for e in switches
        for rate in e.yaw_rates_rad_s
        for step in range(switch_steps)
    ]


def check_schedule(cases: Sequence[SwitchCase], schedule: SpeedGaitSchedule) -> None:
    """A switch between two of the schedule's gaits must be one the env asks for.

    ``speed_from`` must be where the schedule picks ``from_gait``, and ``speed_to`` where it
    leaves ``from_gait`` for ``to_gait`` (hysteresis included). Cases with another gait are not
    schedule-driven and pass.
    """
    for case in cases:
        if case.from_gait not in schedule.gaits or case.to_gait not in schedule.gaits:
            continue
        where = (
            f"switch {case.name}: the env's schedule ({', '.join(schedule.gaits)} up to "
            f"{', '.join(f'{v:g}' for v in schedule.upper_speeds_m_s)} m/s, hysteresis "
            f"{schedule.hysteresis_m_s:g} m/s)"
        )
        if schedule.desired_gait(case.speed_from) != case.from_gait:
            raise ConfigError(f"{where} does not run {case.from_gait} at speed_from {case.speed_from:g} m/s")
        desired = schedule.desired_gait(case.speed_to, case.from_gait)
        if desired != case.to_gait:
            raise ConfigError(
                f"{where} asks for {desired}, not {case.to_gait}, at speed_to {case.speed_to:g} m/s"
            )


def select_cases(cases: Sequence[SwitchCase], patterns: Sequence[str]) -> list[SwitchCase]:
    """The cases whose switch names (:attr:`SwitchCase.switch_name`: every switch step of a
    switch) match any of the shell-style ``patterns`` (file order kept).

    A pattern that matches no case is a ConfigError listing the cases.
    """
    names = list(dict.fromkeys(c.switch_name for c in cases))
    for pattern in patterns:
        if not fnmatch.filter(names, pattern):
            raise ConfigError(f"--cases: {pattern!r} matches no case; cases: {', '.join(names)}")
    return [c for c in cases if any(fnmatch.fnmatchcase(c.switch_name, p) for p in patterns)]
