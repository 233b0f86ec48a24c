"""Every tuning setting of the controller, and the one rule that resolves a gait's.

A setting has a controller-wide value (a field of
:class:`~gait_env.core.controller_config.ControllerConfig`, overridden by
``configs/controller.yaml``) and, for some settings, a per-gait override (a field of the gait's
:class:`~gait_env.core.gait.gaits.GaitTuning`, set in ``configs/gaits.yaml``). :func:`resolve` gives
a gait table's effective values, frozen (:class:`GaitSettings`): the gait's own value where it
sets one, else the controller-wide value. The controller, the body reference, the leg tick (and
its numpy twin) and the candidates read a gait's settings from there, and nowhere else applies
the rule.

:data:`SETTINGS` lists every setting once: its controller-wide default and where it lives, the
packaged gaits that override it, and one line on why. The measurements behind each are in
``docs/controller.md``, one section per setting (:attr:`Setting.doc`).

Two settings have no controller-wide field: ``stance_torque_margin`` and
``mirror_turning_left_rad_s`` are off (None) unless a gait sets them. Not listed here are the
model's and the paper's constants, which no gait changes and nothing tuned: the time steps, the
MPC's horizon, friction coefficient, force weight and solver, the swing gains, the Raibert gain
and reach, and the reference's yaw-acceleration and position-error limits (all in
``configs/controller.yaml``).

**The mirror choice.** A gait with a ``mirror_turning_left_rad_s`` runs its mirror image (left
and right legs swapped) while the command turns left faster than that: :func:`table_for_turn`
chooses, when the gait starts or is entered. The controller owns the call
(:meth:`gait_env.control.controller.LocomotionController.gait_to_enter`); each table has its own
settings' ``trim_key``, so a gait and its mirror image integrate their own trims.

Pure: no MuJoCo, no simulator.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

from gait_env.core.gait.gaits import Gait, gait_for_turn, get_gait

if TYPE_CHECKING:
    from gait_env.core.controller_config import ControllerConfig
    from gait_env.core.planning.footstep import FootstepConfig

T = TypeVar("T")

DOCS_PAGE = "docs/controller.md"


@dataclass(frozen=True)
class Setting:
    """One tuning setting.

    Attributes:
        name: its name: the field of :class:`GaitSettings`, of ``GaitTuning`` where a gait may
            override it, and the section of ``docs/controller.md``.
        config_path: the dotted path of its controller-wide value in ``ControllerConfig`` (and
            ``configs/controller.yaml``), e.g. ``"legs.stance_kd"``; None: it has none, and is
            ``default`` (off) unless a gait sets it.
        default: the controller-wide default (``ControllerConfig()``'s; tests check the two agree).
        overrides: where a gait sets its own: ``"tuning"`` (``GaitTuning.<name>``), ``"gait"``
            (``Gait.<name>``), or None (every gait runs the controller-wide value).
        gaits: the gaits of ``configs/gaits.yaml`` that set their own (tests check the YAML).
        why: one line on what it is for.
    """

    name: str
    config_path: str | None
    default: Any
    overrides: str | None
    gaits: tuple[str, ...]
    why: str

    @property
    def doc(self) -> str:
        """Where its reasons and measurements are written down."""
        return f"{DOCS_PAGE}#{self.name}"


SETTINGS: tuple[Setting, ...] = (
    # --- the MPC ------------------------------------------------------------------------------
    Setting(
        "mpc_state_weights", "mpc.state_weights",
        (0.25, 0.25, 10.0, 5.0, 5.0, 200.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1), "tuning",
        ("walk", "bound", "gallop"),
        "attitude and speed need other weights with one pair of feet down than in a trot",
    ),
    Setting(
        "stance_torque_margin", None, None, "tuning", ("gallop",),
        "cap the first step's normal forces so no stance joint passes this share of its torque limit",
    ),
    Setting(
        "fz_max_n", "mpc.fz_max_n", 180.0, None, (),
        "Cheetah-Software's 120 N made the bound and gallop press against the cap and fall",
    ),
    # --- the footstep planner ------------------------------------------------------------------
    Setting(
        "footstep_lateral_offset_m", "footstep.lateral_offset_m", 0.062, "tuning",
        ("trot", "pace", "gallop"),
        "the pace and gallop step under their ab/ad joints; the fast trot turns better 0.03 m out",
    ),
    Setting(
        "footstep_centrifugal_gain", "footstep.centrifugal_gain", 0.5, "tuning", ("gallop",),
        "with one or two feet down the gallop needs the full centrifugal term, not the paper's half",
    ),
    # --- the leg controllers -------------------------------------------------------------------
    Setting(
        "swing_apex_m", "legs.swing_apex_m", 0.06, "tuning", ("pronk",),
        "swing-foot rise; the pronk, all four legs in flight together, steps lower",
    ),
    Setting(
        "swing_feedforward", "legs.swing_feedforward", True, "tuning", ("pronk",),
        "the swing legs' inertial feed-forward helps the fast trot and shakes the pronk",
    ),
    Setting(
        "whole_body", "legs.whole_body", False, "tuning", ("bound", "pronk", "gallop"),
        "the legs are 60 % of the mass: the bound, pronk and gallop need the whole robot's dynamics",
    ),
    Setting(
        "whole_body_accel_weight", "legs.whole_body_accel_weight", 3.0, None, (),
        "in the whole-body map, a trunk-acceleration error against a force change",
    ),
    Setting(
        "stance_kd", "legs.stance_kd", (0.0, 0.0, 0.0), "tuning", ("trot", "bound", "gallop"),
        "stance damping holds the trunk's roll and pitch rates between the MPC's steps",
    ),
    Setting(
        "late_touchdown", "legs.late_touchdown", False, "tuning", ("trot",),
        "a foot late to touch down gets no MPC force; the fast trot slid outward without the wait",
    ),
    Setting(
        "late_touchdown_window", "legs.late_touchdown_window", 0.15, None, (),
        "a late foot is waited for at most this share of its stance (none after a switch)",
    ),
    Setting(
        "reach_down_m", "legs.reach_down_m", 0.03, None, (),
        "how far below the ground a late foot reaches while it is waited for",
    ),
    # --- the body reference --------------------------------------------------------------------
    Setting(
        "max_accel_m_s2", "reference.max_accel_m_s2", 2.0, None, (),
        "the reference speed ramps toward the command at this rate",
    ),
    Setting(
        "max_speed_error_m_s", "reference.max_speed_error_m_s", 0.3, None, (),
        "one-sided speed band: the reference runs at most this ahead of the measured speed",
    ),
    Setting(
        "ramp_over_horizon", "reference.ramp_over_horizon", True, None, (),
        "the MPC plans the ramp's acceleration over its horizon, not only the band's step",
    ),
    Setting(
        "forward_integral_gain_per_s", "reference.forward_integral_gain_per_s", 1.0, None, (),
        "the lumped model leaves a steady forward speed deficit; each gait integrates its own trim",
    ),
    Setting(
        "lateral_integral_gain_per_s", "reference.lateral_integral_gain_per_s", 0.0, "tuning",
        ("trot", "gallop"),
        "the fast trot and the gallop carry a sideways speed bias the lumped model misses",
    ),
    Setting(
        "roll_integral_gain_per_s", "reference.roll_integral_gain_per_s", 0.0, "tuning", ("trot",),
        "the turning trot rolls outward steadily",
    ),
    Setting(
        "pitch_integral_gain_per_s", "reference.pitch_integral_gain_per_s", 0.0, "tuning", ("bound",),
        "the bound rides nose down on average",
    ),
    Setting(
        "lateral_trim_max_m_s", "reference.lateral_trim_max_m_s", 0.3, None, (),
        "the size of a lateral bias worth cancelling, not of a command",
    ),
    Setting(
        "lateral_trim_rate_m_s2", "reference.lateral_trim_rate_m_s2", 0.3, None, (),
        "the lateral trim handed to the MPC slews, so a gait switch does not step it",
    ),
    Setting(
        "forward_trim_max_m_s", "reference.forward_trim_max_m_s", 0.3, None, (),
        "as the lateral trim's: the gallop's forward bias is up to 0.1 m/s",
    ),
    Setting(
        "forward_trim_rate_m_s2", "reference.forward_trim_rate_m_s2", 0.3, None, (),
        "as the lateral trim's rate",
    ),
    Setting(
        "attitude_trim_max_rad", "reference.attitude_trim_max_rad", 0.2, None, (),
        "about twice the mean tilts the roll and pitch trims cancel",
    ),
    Setting(
        "attitude_trim_rate_rad_s", "reference.attitude_trim_rate_rad_s", 0.5, None, (),
        "the attitude trims handed to the MPC slew, so a gait switch does not step them",
    ),
    Setting(
        "attitude_trim_min_speed_m_s", "reference.attitude_trim_min_speed_m_s", 0.2, None, (),
        "speed gate: the attitude trims integrate only above this forward speed (Cheetah-Software's)",
    ),
    # --- gait switches ------------------------------------------------------------------------
    Setting(
        "min_swing_fraction", "min_swing_fraction", 0.5, None, (),
        "at a switch, swings shorter than this share of the target's swing are skipped",
    ),
    Setting(
        "switch_stance_travel_m", "switch_stance_travel_m", 0.4, None, (),
        "a foot kept down through a skipped swing may fall this far behind its hip",
    ),
    Setting(
        "mirror_turning_left_rad_s", None, None, "gait", ("gallop",),
        "the gallop's table holds fast right turns and falls in fast left ones, its mirror image the reverse",
    ),
)  # fmt: skip

SETTINGS_BY_NAME: dict[str, Setting] = {setting.name: setting for setting in SETTINGS}


def setting(name: str) -> Setting:
    """The setting called ``name``; an unknown name is a KeyError listing the known ones."""
    try:
        return SETTINGS_BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown setting '{name}'; known settings: {', '.join(SETTINGS_BY_NAME)}") from None


def own_or_default(own: T | None, default: T) -> T:
    """The override rule, the only place it is written: a gait's own value where it sets one
    (not None), else the controller-wide ``default``."""
    return default if own is None else own


def config_value(config: ControllerConfig, path: str) -> Any:
    """The field of ``config`` at a dotted ``path`` (``"legs.stance_kd"``)."""
    value: Any = config
    for part in path.split("."):
        value = getattr(value, part)
    return value


@dataclass(frozen=True)
class GaitSettings:
    """The effective settings of one gait table (a gait or its mirror image) under one
    controller config: one field per :data:`SETTINGS` entry (its units in the entry's name;
    see :class:`~gait_env.core.gait.gaits.GaitTuning` and the config classes), plus:

    Attributes:
        gait_name: the gait's library name.
        trim_key: whose integral trims the body reference keeps: the gait's name and its
            table's offsets (a mirror image's differ, so it keeps its own).
        footstep: the footstep planner's settings with this gait's overrides.
    """

    gait_name: str
    trim_key: tuple[str, tuple[float, float, float, float]]
    footstep: FootstepConfig
    mpc_state_weights: tuple[float, ...]
    stance_torque_margin: float | None
    fz_max_n: float
    footstep_lateral_offset_m: float
    footstep_centrifugal_gain: float
    swing_apex_m: float
    swing_feedforward: bool
    whole_body: bool
    whole_body_accel_weight: float
    stance_kd: tuple[float, float, float]
    late_touchdown: bool
    late_touchdown_window: float
    reach_down_m: float
    max_accel_m_s2: float
    max_speed_error_m_s: float
    ramp_over_horizon: bool
    forward_integral_gain_per_s: float
    lateral_integral_gain_per_s: float
    roll_integral_gain_per_s: float
    pitch_integral_gain_per_s: float
    lateral_trim_max_m_s: float
    lateral_trim_rate_m_s2: float
    forward_trim_max_m_s: float
    forward_trim_rate_m_s2: float
    attitude_trim_max_rad: float
    attitude_trim_rate_rad_s: float
    attitude_trim_min_speed_m_s: float
    min_swing_fraction: float
    switch_stance_travel_m: float
    mirror_turning_left_rad_s: float | None


def _own_value(gait: Gait, entry: Setting) -> Any:
    if entry.overrides == "tuning":
        return getattr(gait.tuning, entry.name)
    if entry.overrides == "gait":
        return getattr(gait, entry.name)
    return None


def resolve(gait: Gait, config: ControllerConfig) -> GaitSettings:
    """The effective settings of the gait table ``gait`` (a library gait or its mirror image,
    :func:`table_for_turn`) under ``config``: for each of :data:`SETTINGS`, the gait's own value
    where it sets one, else the controller-wide value (:func:`own_or_default`)."""
    values = {}
    for entry in SETTINGS:
        default = entry.default if entry.config_path is None else config_value(config, entry.config_path)
        values[entry.name] = own_or_default(_own_value(gait, entry), default)
    footstep = dataclasses.replace(
        config.footstep,
        lateral_offset_m=values["footstep_lateral_offset_m"],
        centrifugal_gain=values["footstep_centrifugal_gain"],
    )
    return GaitSettings(gait_name=gait.name, trim_key=(gait.name, gait.offsets), footstep=footstep, **values)


def table_for_turn(gait: Gait, yaw_rate: float) -> Gait:
    """The mirror choice: the table to run ``gait`` with when it starts or is entered under a
    command turning at ``yaw_rate`` (rad/s, positive to the left): its mirror image turning left
    faster than its ``mirror_turning_left_rad_s``, else itself (the same objects each time,
    :func:`gait_env.core.gait.gaits.gait_for_turn`)."""
    return gait_for_turn(gait, yaw_rate)


def settings_for(
    name: str, config: ControllerConfig, yaw_rate: float = 0.0, library: dict[str, Gait] | None = None
) -> GaitSettings:
    """The effective settings of the library gait ``name`` entered turning at ``yaw_rate``
    (rad/s; its mirror image's where :func:`table_for_turn` chooses it). An unknown name is a
    ConfigError naming it and the known gaits."""
    return resolve(table_for_turn(get_gait(name, library), yaw_rate), config)
