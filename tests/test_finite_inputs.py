"""NaN and infinities are refused everywhere a number comes in: CLI options, config fields, env kwargs.

Every comparison with NaN is false, so a range check written ``value < low`` lets it through;
these tests walk every float input so that a new one cannot slip past.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import sys
import typing
from pathlib import Path

import pytest
import yaml

from baselines.rl.hyperparams import PPOHyperparams
from gait_env.cli import build_parser, main
from gait_env.commands.options import finite_float
from gait_env.config_loader import check_range, load
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import Gait, GaitTuning
from gait_env.core.planning.candidates import SwitchSettings
from gait_env.core.planning.reference import Command
from gait_env.envs.env_config import EnvConfig
from gait_env.envs.gait_transition import GaitTransitionEnv
from gait_env.errors import ConfigError
from gait_env.studies.gait_run import RunSpec
from gait_env.studies.switch_run import SwitchSpec

NON_FINITE = ("nan", "inf", "-inf", "NaN", "1e999")  # 1e999 overflows to inf

# Every float option of every command, with the smallest valid command line it belongs to.
# A new float option must use gait_env.commands.options.finite_float and get a row here.
VALID_ARGV: dict[str, list[str]] = {
    "run": ["run", "--gait", "trot", "--speed", "1.0"],
    "envelope": ["envelope", "--quick"],
    "transition": [
        "transition", "--from", "trot", "--to", "gallop", "--speed-from", "1.8", "--speed-to", "2.4",
        "--at", "10",
    ],
    "trace": ["trace", "--seed", "1"],
    "train": ["train", "--timesteps", "8"],
    "cot": ["cot", "--quick"],
    "gaitmap": ["gaitmap", "--evaluation", "evaluation.json"],  # refused before the file is read
}  # fmt: skip
FLOAT_OPTIONS: list[tuple[str, str]] = [
    ("run", "--speed"),
    ("run", "--lateral"),
    ("run", "--yaw-rate"),
    ("run", "--duration"),
    ("transition", "--speed-from"),
    ("transition", "--speed-to"),
    ("transition", "--at"),
    ("transition", "--duration"),
    ("envelope", "--duration"),
    ("trace", "--window"),
    ("train", "--throughput-probe"),
    ("cot", "--duration"),
    ("cot", "--yaw-rate"),
    ("gaitmap", "--bin-width"),
]


def cli_float_options() -> list[tuple[str, str]]:
    """(command, option) of every option whose type is a float, read off the parser."""
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found = []
    for name, command_parser in commands.choices.items():
        for action in command_parser._actions:
            assert action.type is not float, (
                f"gait-env {name} {action.option_strings[0]}: use "
                "type=gait_env.commands.options.finite_float, which refuses NaN and infinities"
            )
            if action.type is finite_float:
                found.append((name, action.option_strings[0]))
    return found


def test_the_table_lists_every_float_option() -> None:
    assert sorted(cli_float_options()) == sorted(FLOAT_OPTIONS)


@pytest.mark.parametrize("text", NON_FINITE)
@pytest.mark.parametrize(("command", "option"), FLOAT_OPTIONS)
def test_a_non_finite_option_is_one_line_exit_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, option: str, text: str
) -> None:
    argv = list(VALID_ARGV[command])
    if option in argv:
        del argv[argv.index(option) : argv.index(option) + 2]
    out = tmp_path / "out"
    assert main([*argv, f"{option}={text}", f"--out={out}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("gait-env: error: ") and option in err[0] and "finite" in err[0]
    assert not out.exists()


@pytest.mark.parametrize(("command", "option"), FLOAT_OPTIONS)
def test_a_negative_infinity_as_its_own_word_is_refused_too(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, option: str
) -> None:
    # argparse reads "-inf" after an option as an option itself: still one line and exit 2.
    argv = list(VALID_ARGV[command])
    if option in argv:
        del argv[argv.index(option) : argv.index(option) + 2]
    out = tmp_path / "out"
    assert main([*argv, option, "-inf", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gait-env: error: ") and option in err[0], err
    assert not out.exists()


def test_the_console_script_refuses_nan(tmp_path: Path) -> None:
    """The issue's case, exactly: ``gait-env run --gait trot --speed nan --out X``."""
    done = subprocess.run(
        [sys.executable, "-m", "gait_env", "run", "--gait", "trot", "--speed", "nan", "--out", "X"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("gait-env: error: ")
    assert done.stdout == "" and not (tmp_path / "X").exists()


# ---- config fields ---------------------------------------------------------------------------

# The config dataclasses (each walked into its nested ones), with the arguments they need.
CONFIG_ROOTS: list[tuple[type, dict[str, typing.Any]]] = [
    (ControllerConfig, {}),
    (EnvConfig, {}),
    (SwitchSettings, {}),
    (PPOHyperparams, {}),
    (GaitTuning, {}),
    (Gait, {"name": "g", "period_s": 0.26, "offsets": (0.0, 0.5, 0.5, 0.0), "duty": (0.5,) * 4}),
    (RunSpec, {"gait": "trot"}),
    (SwitchSpec, {"from_gait": "trot", "to_gait": "bound", "speed_from": 1.0, "speed_to": 1.0,
                      "switch_time_s": 1.0}),
]  # fmt: skip


def _is_float_field(annotation: typing.Any) -> bool:
    text = str(annotation)
    return annotation is float or "float" in text


def float_fields() -> list[tuple[type, dict[str, typing.Any], str]]:
    """(class, required arguments, field) of every float or tuple-of-float field of the configs."""
    found, seen = [], set()

    def walk(cls: type, base: dict[str, typing.Any]) -> None:
        if cls in seen:
            return
        seen.add(cls)
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            annotation = hints[f.name]
            if annotation is Command:  # a value type, checked where it is used (RunSpec, below)
                continue
            if dataclasses.is_dataclass(annotation):
                walk(annotation, {})
            elif _is_float_field(annotation) and f.init:
                found.append((cls, base, f.name))

    for cls, base in CONFIG_ROOTS:
        walk(cls, base)
    return found


FLOAT_FIELDS = float_fields()


def _bad_value(cls: type, base: dict[str, typing.Any], name: str, bad: float) -> typing.Any:
    """``bad`` in the shape of the field: a number, or a tuple as long as its default."""
    current = getattr(cls(**base), name) if cls is not GaitTuning else None
    if isinstance(current, tuple):
        return tuple(bad for _ in current)
    if current is None:  # GaitTuning: optional overrides, some of them vectors
        length = {"mpc_state_weights": 12, "stance_kd": 3}.get(name)
        return bad if length is None else (bad,) * length
    return bad


def test_the_walk_finds_the_float_fields() -> None:
    names = {f"{cls.__name__}.{name}" for cls, _, name in FLOAT_FIELDS}
    assert {"MPCConfig.mu", "EpisodeConfig.duration_s", "RewardConfig.fall_penalty"} <= names
    assert {"RenderConfig.azimuth_deg", "PPOHyperparams.learning_rate", "Gait.period_s"} <= names
    assert len(FLOAT_FIELDS) > 40


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize(
    ("cls", "base", "name"), FLOAT_FIELDS, ids=[f"{c.__name__}.{n}" for c, _, n in FLOAT_FIELDS]
)
def test_every_config_float_field_refuses_non_finite(cls: type, base: dict, name: str, bad: float) -> None:
    with pytest.raises(ConfigError):
        cls(**{**base, name: _bad_value(cls, base, name, bad)})


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_run_command_refuses_non_finite(bad: float, axis: int) -> None:
    values = [0.5, 0.0, 0.0]
    values[axis] = bad
    with pytest.raises(ConfigError):
        RunSpec("trot", Command(*values))
    with pytest.raises(ConfigError):
        RunSpec("trot", tuple(values))


def test_check_range_refuses_nan_and_infinities() -> None:
    check_range("x", 1.0, 0.0, 2.0)
    check_range("x", 1e300)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ConfigError, match="finite"):
            check_range("x", bad)
        with pytest.raises(ConfigError, match="x = "):
            check_range("x", bad, 0.0, 2.0)


@pytest.mark.parametrize("text", [".nan", ".inf", "-.inf"])
def test_a_non_finite_yaml_value_names_the_key_and_the_file(tmp_path: Path, text: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(f"mpc:\n  dt_s: {text}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*mpc\.dt_s.*finite"):
        load(ControllerConfig, path)
    assert not math.isfinite(yaml.safe_load(path.read_text())["mpc"]["dt_s"])


ENV_FLOAT_KWARGS: list[tuple[str, typing.Callable[[float], typing.Any]]] = [
    ("hysteresis_m_s", lambda bad: bad),
    ("episode_s", lambda bad: bad),
    ("lateral_speed_max_m_s", lambda bad: bad),
    ("yaw_rate_max_rad_s", lambda bad: bad),
    ("upper_speeds_m_s", lambda bad: (1.6, bad)),
    ("speed_range_m_s", lambda bad: (0.4, bad)),
]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize(("name", "shape"), ENV_FLOAT_KWARGS, ids=[n for n, _ in ENV_FLOAT_KWARGS])
def test_every_env_float_kwarg_refuses_non_finite(name: str, shape, bad: float) -> None:
    with pytest.raises(ConfigError):
        GaitTransitionEnv(**{name: shape(bad)})
