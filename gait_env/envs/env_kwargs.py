"""The env constructor's keyword arguments: the one table that maps each onto EnvConfig fields."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from gait_env.core.planning.candidates import EvalHorizon, EvalMethod
from gait_env.envs.env_config import EnvConfig
from gait_env.errors import ConfigError


def _floats(values: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


# The constructor's keyword overrides: keyword -> (EnvConfig section or None for a top-level
# field, and a function of the value giving that section's fields). The one table behind the
# signature, the pickled arguments and the overrides (the env card's Arguments lists them).
ENV_KWARGS: dict[str, tuple[str | None, Callable[[Any], dict[str, Any]]]] = {
    "gaits": ("schedule", lambda v: {"gaits": tuple(v)}),
    "upper_speeds_m_s": ("schedule", lambda v: {"upper_speeds_m_s": _floats(v)}),
    "hysteresis_m_s": ("schedule", lambda v: {"hysteresis_m_s": float(v)}),
    # Passed as given: SwitchConfig takes integers only (2.7 is an error, not 2).
    "grid_size": ("transition", lambda v: {"grid_size": v}),
    "eval_horizon": ("transition", lambda v: {"horizon": EvalHorizon(v)}),
    "eval_method": ("transition", lambda v: {"method": EvalMethod(v)}),
    "episode_s": ("episode", lambda v: {"duration_s": float(v)}),
    "speed_range_m_s": (
        "episode",
        lambda v: dict(zip(("speed_min_m_s", "speed_max_m_s"), _floats(v), strict=True)),
    ),
    "lateral_speed_max_m_s": ("episode", lambda v: {"lateral_speed_max_m_s": float(v)}),
    "yaw_rate_max_rad_s": ("episode", lambda v: {"yaw_rate_max_rad_s": float(v)}),
    "observe_costs": (None, lambda v: {"observe_costs": bool(v)}),
    "record_timing": (None, lambda v: {"record_timing": bool(v)}),
}


def apply_overrides(config: EnvConfig, values: dict[str, Any]) -> EnvConfig:
    """``config`` with the constructor's keyword overrides (:data:`ENV_KWARGS`) applied; None
    keeps a field."""
    sections: dict[str | None, dict[str, Any]] = {}
    try:
        for name, value in values.items():
            if value is not None:
                section, fields = ENV_KWARGS[name]
                sections.setdefault(section, {}).update(fields(value))
        top = sections.pop(None, {})
        for section, fields in sections.items():
            top[section] = dataclasses.replace(getattr(config, section), **fields)
        return dataclasses.replace(config, **top)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
