"""Configuration: frozen dataclasses, overridden from YAML with strict checking.

Every setting of the project lives in a frozen dataclass with a default. A YAML
file overrides some of the fields; an unknown key, a value of the wrong type or
a value out of range (NaN and infinities included) raises :class:`ConfigError`
naming the key and the file.

The default YAML files ship inside the package, in ``gait_env/configs/`` (in a
checkout a link to the repository's ``configs/``, the files' one source); every
module finds them with :func:`packaged_config`.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml

from gait_env.errors import ConfigError
from gait_env.io import write_text_atomic

T = TypeVar("T")

# The package's default YAML files (package data; see packaged_config).
PACKAGE_CONFIG_DIR = Path(__file__).resolve().parent / "configs"


def packaged_config(name: str) -> Path:
    """The default YAML file ``name`` (e.g. ``"env.yaml"``) shipped with the package.

    The one place that knows where the defaults live: ``gait_env/configs/`` beside this
    module, in a wheel as in a checkout, whatever the working directory.
    """
    return PACKAGE_CONFIG_DIR / name


def check_range(name: str, value: float, low: float | None = None, high: float | None = None) -> None:
    """Raise ConfigError unless ``value`` is finite and ``low <= value <= high`` (either bound may be None).

    NaN and infinities are always out of range: every comparison with NaN is false, so a bare
    ``value < low`` check would let it through.
    """
    try:
        finite = math.isfinite(value)
    except TypeError:  # not a number at all
        finite = False
    if not finite or (low is not None and value < low) or (high is not None and value > high):
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        what = "is out of range" if finite else "is not a finite number in"
        raise ConfigError(f"{name} = {value!r} {what} [{lo}, {hi}]")


def check_vector(name: str, value: object, length: int, low: float, high: float) -> tuple[float, ...]:
    """``value`` as a tuple of ``length`` floats, each checked by :func:`check_range`; raise
    ConfigError naming ``name`` if it is not a sequence of that length. For a frozen
    dataclass's ``__post_init__``: store the tuple back, so that a list given in Python keeps
    the dataclass hashable."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ConfigError(f"{name} needs {length} values, got {value!r}")
    if len(value) != length:
        raise ConfigError(f"{name} needs {length} values, got {len(value)}")
    for i, item in enumerate(value):
        check_range(f"{name}[{i}]", item, low, high)
    return tuple(float(item) for item in value)


def check_fields(obj: object, **bounds: tuple[float | None, float | None]) -> None:
    """:func:`check_range` on each named field of ``obj``, in the order given: ``name=(low, high)``.

    For a dataclass's ``__post_init__``: each field is named once, and the error names it.
    """
    for name, (low, high) in bounds.items():
        check_range(name, getattr(obj, name), low, high)


def check_seed(name: str, value: object) -> None:
    """Raise ConfigError unless ``value`` is a non-negative integer (a bool is not one)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ConfigError(f"{name} = {value!r} must be a non-negative integer")


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; a missing file or a non-mapping top level is a ConfigError."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    with path.open() as stream:
        try:
            content = yaml.safe_load(stream)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if content is None:
        return {}
    if not isinstance(content, Mapping):
        raise ConfigError(f"{path}: the top level must be a mapping of keys to values")
    return dict(content)


def _convert(value: Any, annotation: Any, key: str) -> Any:
    """Convert a YAML value to the field's annotated type, or raise ConfigError."""
    origin = typing.get_origin(annotation)
    if dataclasses.is_dataclass(annotation):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a mapping, got {value!r}")
        return _build(annotation, value, key)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(annotation)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return _convert(value, option, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{key}: bad value {value!r}")
    if origin is tuple:
        args = typing.get_args(annotation)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        return float(value)
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        try:
            return annotation(value)
        except ValueError:
            allowed = ", ".join(str(m.value) for m in annotation)
            raise ConfigError(f"{key}: {value!r} is not one of {allowed}") from None
    return value


def _build(cls: type[T], values: Mapping[str, Any], prefix: str = "") -> T:
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        where = f" in '{prefix}'" if prefix else ""
        raise ConfigError(
            f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}{where}; "
            f"known keys: {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for name, value in values.items():
        key = f"{prefix}.{name}" if prefix else name
        kwargs[name] = _convert(value, hints[name], key)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{prefix + ': ' if prefix else ''}{exc}") from None


def from_dict(cls: type[T], values: Mapping[str, Any], source: str = "") -> T:
    """Build dataclass ``cls`` from a mapping; errors name ``source`` (a file name)."""
    try:
        return _build(cls, values)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}" if source else str(exc)) from None


def load(cls: type[T], path: str | Path | None = None) -> T:
    """Defaults of ``cls`` overridden by the YAML file at ``path`` (if given)."""
    if path is None:
        return cls()
    return from_dict(cls, read_yaml(path), source=str(path))


def to_dict(config: Any) -> Any:
    """A plain, YAML-safe mapping of a (nested) config dataclass."""
    if dataclasses.is_dataclass(config):
        return {f.name: to_dict(getattr(config, f.name)) for f in dataclasses.fields(config)}
    if isinstance(config, tuple):
        return [to_dict(v) for v in config]
    if isinstance(config, Mapping):
        return {k: to_dict(v) for k, v in config.items()}
    if isinstance(config, enum.Enum):
        return config.value
    return config


def write_resolved(config: Any, path: str | Path) -> None:
    """Write the resolved config as YAML (via a temporary file, so never half-written)."""
    write_text_atomic(path, yaml.safe_dump(to_dict(config), sort_keys=False))
