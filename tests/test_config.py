"""Configuration loading: strict keys, types and ranges, round trips, atomic writes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from gait_env.config_loader import from_dict, load, to_dict, write_resolved
from gait_env.core.mpc.convex_mpc import MPCConfig
from gait_env.errors import ConfigError


def _write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "override.yaml"
    path.write_text(body)
    return path


def _controller_config():
    from gait_env.core.controller_config import ControllerConfig

    return ControllerConfig


def test_defaults_without_a_file() -> None:
    assert load(MPCConfig) == MPCConfig()


def test_override_from_yaml(tmp_path: Path) -> None:
    config = load(MPCConfig, _write(tmp_path, "mu: 0.6\nhorizon_steps: 16\nsolver: daqp\n"))
    assert (config.mu, config.horizon_steps, config.solver) == (0.6, 16, "daqp")
    assert config.dt_s == MPCConfig().dt_s


def test_unknown_key_names_key_and_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "mu: 0.5\nmuu: 0.6\n")
    with pytest.raises(ConfigError) as info:
        load(MPCConfig, path)
    assert "'muu'" in str(info.value) and str(path) in str(info.value)


@pytest.mark.parametrize(
    ("body", "key"),
    [
        ("mu: fast\n", "mu"),
        ("horizon_steps: 10.5\n", "horizon_steps"),
        ("horizon_steps: true\n", "horizon_steps"),
        ("solver: 3\n", "solver"),
        ("state_weights: 2.0\n", "state_weights"),
    ],
)
def test_wrong_type_names_key_and_file(tmp_path: Path, body: str, key: str) -> None:
    path = _write(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load(MPCConfig, path)
    assert key in str(info.value) and str(path) in str(info.value)


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("mpc:\n  mu: 5.0\n", ["mpc", "mu", "5.0"]),
        ("mpc:\n  horizon_steps: 0\n", ["mpc", "horizon_steps"]),
        ("mpc:\n  mu_typo: 0.5\n", ["mpc", "mu_typo"]),
        ("footstep:\n  max_offset_m: 2.0\n", ["footstep", "max_offset_m"]),
        ("mpc: 3\n", ["mpc"]),
        ("sim_dt_s: 0.5\n", ["sim_dt_s"]),
        ("leg_dt_s: 0.003\n", ["leg_dt_s / sim_dt_s"]),
    ],
)
def test_nested_errors_name_the_path_and_file(tmp_path: Path, body: str, words: list[str]) -> None:
    path = _write(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load(_controller_config(), path)
    message = str(info.value)
    for word in [*words, str(path)]:
        assert word in message, (word, message)


def test_not_a_mapping_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="mapping"):
        load(MPCConfig, _write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ConfigError, match="not found"):
        load(MPCConfig, tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="YAML"):
        load(MPCConfig, _write(tmp_path, "mu: [1, \n"))


def test_controller_config_round_trip(tmp_path: Path) -> None:
    cls = _controller_config()
    default = cls()
    changed = dataclasses.replace(
        default,
        mpc=dataclasses.replace(default.mpc, mu=0.55, horizon_steps=12, state_weights=(1.0,) * 12),
        min_swing_fraction=0.3,
    )
    for config in (default, changed):
        plain = to_dict(config)
        assert from_dict(cls, plain) == config
        # Through YAML too (tuples become lists and back).
        assert from_dict(cls, yaml.safe_load(yaml.safe_dump(plain))) == config
    path = tmp_path / "resolved.yaml"
    write_resolved(changed, path)
    assert load(cls, path) == changed


def test_write_resolved_leaves_no_temporary_file(tmp_path: Path) -> None:
    path = tmp_path / "config.yaml"
    write_resolved(MPCConfig(mu=0.7), path)
    write_resolved(MPCConfig(mu=0.8), path)  # replaces an existing file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.yaml"]
    assert load(MPCConfig, path).mu == 0.8


def test_write_resolved_keeps_the_old_file_when_writing_fails(tmp_path: Path) -> None:
    @dataclasses.dataclass(frozen=True)
    class Bad:
        value: object = dataclasses.field(default_factory=object)  # not YAML-safe

    path = tmp_path / "config.yaml"
    write_resolved(MPCConfig(), path)
    before = path.read_text()
    with pytest.raises(yaml.YAMLError):
        write_resolved(Bad(), path)
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.yaml"]
