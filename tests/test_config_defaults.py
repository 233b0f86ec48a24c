"""Each setting is spelled once: where a default is in the code and in a YAML file of configs/,
the two are equal (change both, or the test names the file)."""

from __future__ import annotations

import pytest

from gait_env.config_loader import load, packaged_config
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.planning.candidates import SwitchSettings
from gait_env.envs.env_config import EnvConfig


@pytest.mark.parametrize(
    ("name", "cls"),
    [
        ("controller.yaml", ControllerConfig),
        ("transitions.yaml", SwitchSettings),
        ("env.yaml", EnvConfig),
    ],
)
def test_the_yaml_spells_the_code_defaults(name: str, cls: type) -> None:
    assert load(cls, packaged_config(name)) == cls(), f"configs/{name} and {cls.__name__}() differ"


def test_the_env_and_the_transitions_share_one_schedule() -> None:
    env = load(EnvConfig, packaged_config("env.yaml"))
    transitions = load(SwitchSettings, packaged_config("transitions.yaml"))
    assert env.schedule == transitions.schedule
    assert env.transition == transitions.transition
