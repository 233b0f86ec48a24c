"""The settings resolver (gait_env.core.settings): a gait's own value where it sets one, else the
controller-wide one, checked against the YAML files read directly (not through the loader)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gait_env.config_loader import packaged_config
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import GaitTuning, get_gait
from gait_env.core.planning.reference import BodyReference, Command, ReferenceConfig
from gait_env.core.settings import (
    SETTINGS,
    GaitSettings,
    config_value,
    resolve,
    setting,
    settings_for,
    table_for_turn,
)
from gait_env.errors import ConfigError

GAITS_YAML: dict[str, dict[str, Any]] = yaml.safe_load(packaged_config("gaits.yaml").read_text())
CONTROLLER_YAML: dict[str, Any] = yaml.safe_load(packaged_config("controller.yaml").read_text())
CONFIG = ControllerConfig()
# GaitSettings' fields that are not settings: which table, and the footstep planner's whole config.
IDENTITY_FIELDS = {"gait_name", "trim_key", "footstep"}


def _yaml_default(path: str) -> Any:
    """The controller-wide value at a dotted path of configs/controller.yaml."""
    value: Any = CONTROLLER_YAML
    for part in path.split("."):
        value = value[part]
    return value


def _same(a: Any, b: Any) -> bool:
    """Equal as settings: sequences element by element (YAML gives lists, settings tuples)."""
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        return list(a) == list(b)
    return a == b


def test_every_setting_is_listed_once_and_is_a_field_of_a_gaits_settings() -> None:
    names = [entry.name for entry in SETTINGS]
    assert len(names) == len(set(names))
    fields = {f.name for f in dataclasses.fields(GaitSettings)} - IDENTITY_FIELDS
    assert set(names) == fields
    # Every GaitTuning field is a setting a gait overrides through its tuning.
    for field in dataclasses.fields(GaitTuning):
        assert setting(field.name).overrides == "tuning", field.name
    for entry in SETTINGS:
        assert entry.doc == f"docs/controller.md#{entry.name}"
        assert entry.why and "\n" not in entry.why


def test_every_setting_has_its_section_in_the_design_notes() -> None:
    notes = (Path(__file__).resolve().parents[1] / "docs" / "controller.md").read_text()
    sections = {line[4:].strip() for line in notes.splitlines() if line.startswith("### ")}
    assert {entry.name for entry in SETTINGS} <= sections


def test_the_listed_defaults_are_the_configs_and_the_yamls() -> None:
    for entry in SETTINGS:
        if entry.config_path is None:
            assert entry.default is None, entry.name  # off unless a gait sets it
            continue
        assert _same(config_value(CONFIG, entry.config_path), entry.default), entry.name
        assert _same(_yaml_default(entry.config_path), entry.default), entry.name


def test_the_listed_gaits_are_those_that_set_their_own_in_gaits_yaml() -> None:
    for entry in SETTINGS:
        if entry.overrides == "tuning":
            setters = {name for name, raw in GAITS_YAML.items() if entry.name in raw.get("tuning", {})}
        elif entry.overrides == "gait":
            setters = {name for name, raw in GAITS_YAML.items() if entry.name in raw}
        else:
            setters = set()
        assert set(entry.gaits) == setters, entry.name


@pytest.mark.parametrize("name", sorted(GAITS_YAML))
def test_a_gait_gets_its_own_value_where_it_sets_one_and_the_controllers_elsewhere(name: str) -> None:
    resolved = settings_for(name, CONFIG)
    own = GAITS_YAML[name].get("tuning", {})
    for entry in SETTINGS:
        value = getattr(resolved, entry.name)
        if entry.overrides == "tuning" and entry.name in own:
            expected = own[entry.name]
        elif entry.overrides == "gait" and entry.name in GAITS_YAML[name]:
            expected = GAITS_YAML[name][entry.name]
        elif entry.config_path is None:
            expected = None
        else:
            expected = _yaml_default(entry.config_path)
        assert _same(value, expected), (name, entry.name, value, expected)
    assert resolved.footstep.lateral_offset_m == resolved.footstep_lateral_offset_m
    assert resolved.footstep.centrifugal_gain == resolved.footstep_centrifugal_gain
    assert resolved.footstep.raibert_gain == CONTROLLER_YAML["footstep"]["raibert_gain"]


def test_a_controller_wide_change_reaches_the_gaits_without_their_own_only() -> None:
    reference = dataclasses.replace(CONFIG.reference, lateral_integral_gain_per_s=0.5)
    config = dataclasses.replace(CONFIG, reference=reference)
    assert settings_for("walk", config).lateral_integral_gain_per_s == 0.5
    assert (
        settings_for("trot", config).lateral_integral_gain_per_s
        == GAITS_YAML["trot"]["tuning"]["lateral_integral_gain_per_s"]
    )
    # The torque margin has no controller-wide value: no cap but for the gait that sets one.
    assert settings_for("trot", config).stance_torque_margin is None
    assert settings_for("gallop", config).stance_torque_margin == 0.75


def test_the_gallop_entered_turning_left_fast_gets_its_mirror_images_table_and_trim() -> None:
    raw = GAITS_YAML["gallop"]
    threshold = raw["mirror_turning_left_rad_s"]
    o = raw["offsets"]
    straight = settings_for("gallop", CONFIG, yaw_rate=threshold)  # up to the threshold: itself
    left = settings_for("gallop", CONFIG, yaw_rate=threshold + 0.1)
    right = settings_for("gallop", CONFIG, yaw_rate=-1.0)
    assert straight.trim_key == right.trim_key == ("gallop", tuple(o))
    # FR and FL, HR and HL swapped: its own trims (the key holds the table's offsets).
    assert left.trim_key == ("gallop", (o[1], o[0], o[3], o[2]))
    # The rest of its settings are the gait's.
    for entry in SETTINGS:
        if entry.name != "mirror_turning_left_rad_s":
            assert _same(getattr(left, entry.name), getattr(straight, entry.name)), entry.name
    assert straight.mirror_turning_left_rad_s == threshold
    assert left.mirror_turning_left_rad_s is None  # the mirror image is not mirrored again
    # The same table object each time (the leg tick keeps its gains while it stays the same).
    gallop = get_gait("gallop")
    assert table_for_turn(gallop, 1.0) is table_for_turn(gallop, 0.5) is not gallop
    # Only the gaits that ask for it.
    for name in GAITS_YAML:
        if "mirror_turning_left_rad_s" not in GAITS_YAML[name]:
            assert table_for_turn(get_gait(name), 5.0) is get_gait(name)


def test_the_controller_makes_the_mirror_choice_from_its_command() -> None:
    from gait_env.control.closed_loop import ClosedLoop

    loop = ClosedLoop("gallop", command=Command(vx=2.0, yaw_rate=0.5))
    controller = loop.controller
    assert controller.scheduler.gait is table_for_turn(get_gait("gallop"), 0.5)
    assert controller.command.yaw_rate == 0.5
    controller.set_command(Command(vx=2.0, yaw_rate=-0.5))
    assert controller.gait_to_enter(get_gait("gallop")) is get_gait("gallop")
    assert controller.gait_settings(get_gait("gallop")) == resolve(get_gait("gallop"), loop.config)


def test_the_settings_are_frozen() -> None:
    resolved = settings_for("trot", CONFIG)
    with pytest.raises(dataclasses.FrozenInstanceError):
        resolved.whole_body = True  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        resolved.footstep.lateral_offset_m = 0.1  # type: ignore[misc]
    assert isinstance(resolved.stance_kd, tuple) and isinstance(resolved.mpc_state_weights, tuple)
    assert hash(resolved) == hash(settings_for("trot", CONFIG))


def test_an_unknown_gait_is_an_error_that_names_it() -> None:
    with pytest.raises(ConfigError, match="'canter'") as error:
        settings_for("canter", CONFIG)
    assert "trot" in str(error.value)  # and the known ones
    with pytest.raises(KeyError, match="'canter_gain'"):
        setting("canter_gain")


def test_the_trim_limits_are_settings_the_reference_reads() -> None:
    """A lateral trim bounded at 0.05 m/s and slewing at 1 m/s^2 stops there (the default bound
    is 0.3); below a speed gate of 2 m/s the attitude trims do not integrate."""
    config = ReferenceConfig(
        lateral_integral_gain_per_s=5.0,
        pitch_integral_gain_per_s=5.0,
        lateral_trim_max_m_s=0.05,
        lateral_trim_rate_m_s2=1.0,
        attitude_trim_min_speed_m_s=2.0,
    )
    ref = BodyReference(0.29, config)
    ref.reset(np.zeros(3), 0.0, np.zeros(2), 0.0)
    for _ in range(200):
        ref.update(0.026, Command(vx=1.0), np.zeros(3), np.array([1.0, 0.5, 0.0]), (0.0, 0.1))
    assert ref.lateral_trim == pytest.approx(0.05)
    assert ref.pitch_trim == 0.0
    with pytest.raises(ConfigError, match="attitude_trim_max_rad"):
        ReferenceConfig(attitude_trim_max_rad=-0.1)
