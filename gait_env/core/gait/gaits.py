"""Gaits as data (the paper's II-A): a period, and per leg a phase offset and a duty factor.

A leg is in stance while its own progress ``(phase - offset) mod 1`` is below its
duty factor, and in swing for the rest of the period. ``phase`` is the gait clock
in [0, 1). The library of named gaits is ``configs/gaits.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from gait_env.config_loader import check_range, check_vector, from_dict, packaged_config, read_yaml
from gait_env.core.legs import LEG_NAMES, NUM_LEGS
from gait_env.errors import ConfigError

GAIT_LIBRARY_FILE = packaged_config("gaits.yaml")


@dataclass(frozen=True)
class GaitTuning:
    """Per-gait controller settings; None keeps the controller's own value (the rule is
    :func:`gait_env.core.settings.resolve`'s, which lists every setting with its default).

    The support pattern changes what the MPC can do: with one pair of feet down
    (bound, gallop) or none (pronk's flight) the attitude and speed need other
    weights than in a trot, and the swing legs' inertial feed-forward, which helps
    the trot, shakes the pronk (all four legs swing together).

    Attributes:
        mpc_state_weights: (12,) MPC state weights Q while this gait is in force.
        swing_feedforward: the swing legs' inverse-dynamics feed-forward on or off.
        swing_apex_m: swing-foot rise, m.
        footstep_lateral_offset_m: the footstep planner's stance points this far outward of
            the ab/ad joints, m (see :class:`gait_env.core.planning.footstep.FootstepConfig`).
        whole_body: stance torques through the whole robot's dynamics on or off (see
            :class:`gait_env.core.controller_config.LegControlConfig`).
        footstep_centrifugal_gain: the factor of the footstep planner's centrifugal term
            (see :class:`gait_env.core.planning.footstep.FootstepConfig`).
        stance_torque_margin: cap each stance foot's normal force in the MPC's first step so
            that no force of its friction pyramid loads a joint of its leg beyond this share of
            the joint's torque limit, in [0.05, 1] (:mod:`gait_env.core.mpc.torque_caps`); None: no
            cap but the MPC's ``fz_max_n`` (it has no controller-wide setting).
        lateral_integral_gain_per_s: the body reference's lateral integral action's gain, 1/s
            (:mod:`gait_env.core.planning.reference`); None: the reference's own.
        roll_integral_gain_per_s, pitch_integral_gain_per_s: the body reference's roll and pitch
            compensation's gains, 1/s (:mod:`gait_env.core.planning.reference`); None: the reference's own.
        stance_kd: (3,) the stance legs' damping, body frame x y z, N s/m (see
            :class:`gait_env.core.controller_config.LegControlConfig`); None: the controller's.
        late_touchdown: wait for late feet while this gait is in force (see
            :class:`gait_env.core.controller_config.LegControlConfig`); None: the controller's.
    """

    mpc_state_weights: tuple[float, ...] | None = None
    swing_feedforward: bool | None = None
    swing_apex_m: float | None = None
    footstep_lateral_offset_m: float | None = None
    whole_body: bool | None = None
    footstep_centrifugal_gain: float | None = None
    stance_torque_margin: float | None = None
    lateral_integral_gain_per_s: float | None = None
    roll_integral_gain_per_s: float | None = None
    pitch_integral_gain_per_s: float | None = None
    stance_kd: tuple[float, float, float] | None = None
    late_touchdown: bool | None = None

    def __post_init__(self) -> None:
        if self.mpc_state_weights is not None:
            if len(self.mpc_state_weights) != 12:
                raise ConfigError(f"mpc_state_weights needs 12 values, got {len(self.mpc_state_weights)}")
            for i, w in enumerate(self.mpc_state_weights):
                check_range(f"mpc_state_weights[{i}]", w, 0.0, 1e9)
        if self.swing_apex_m is not None:
            check_range("swing_apex_m", self.swing_apex_m, 0.0, 0.2)
        if self.footstep_lateral_offset_m is not None:
            check_range("footstep_lateral_offset_m", self.footstep_lateral_offset_m, 0.0, 0.2)
        if self.footstep_centrifugal_gain is not None:
            check_range("footstep_centrifugal_gain", self.footstep_centrifugal_gain, 0.0, 2.0)
        if self.stance_torque_margin is not None:
            check_range("stance_torque_margin", self.stance_torque_margin, 0.05, 1.0)
        if self.late_touchdown is not None and not isinstance(self.late_touchdown, bool):
            raise ConfigError(f"late_touchdown = {self.late_touchdown!r} must be true or false")
        if self.stance_kd is not None:
            object.__setattr__(self, "stance_kd", check_vector("stance_kd", self.stance_kd, 3, 0.0, 1e4))
        for name in ("lateral_integral_gain_per_s", "roll_integral_gain_per_s", "pitch_integral_gain_per_s"):
            if getattr(self, name) is not None:
                check_range(name, getattr(self, name), 0.0, 100.0)

    @property
    def footstep_key(self) -> tuple[float | None, float | None]:
        """The footstep overrides, hashable (the controller caches its settings by it)."""
        return (self.footstep_lateral_offset_m, self.footstep_centrifugal_gain)

    def footstep_overrides(self) -> dict[str, float]:
        """The :class:`~gait_env.core.planning.footstep.FootstepConfig` fields this gait sets."""
        over = {
            "lateral_offset_m": self.footstep_lateral_offset_m,
            "centrifugal_gain": self.footstep_centrifugal_gain,
        }
        return {name: value for name, value in over.items() if value is not None}


@dataclass(frozen=True)
class Gait:
    """One periodic gait.

    Attributes:
        name: library name, e.g. ``"trot"``.
        period_s: duration of one gait cycle, s.
        offsets: (4,) phase in [0, 1) at which each leg's stance starts (leg order FR, FL, HR, HL).
        duty: (4,) stance fraction of each leg, in (0, 1]; 1 means always in stance.
        tuning: controller settings this gait needs, overriding the controller's defaults
            while it is in force (see :class:`GaitTuning`).
        mirror_turning_left_rad_s: turning left faster than this (yaw rate, rad/s), run the
            gait's mirror image, its left and right legs swapped (:meth:`mirrored`,
            :func:`gait_for_turn`); None: never.
    """

    name: str
    period_s: float
    offsets: tuple[float, float, float, float]
    duty: tuple[float, float, float, float]
    tuning: GaitTuning = field(default_factory=lambda: GaitTuning())
    mirror_turning_left_rad_s: float | None = None

    def __post_init__(self) -> None:
        check_range(f"{self.name}.period_s", self.period_s, 0.05, 5.0)
        for leg, offset, duty in zip(LEG_NAMES, self.offsets, self.duty, strict=True):
            check_range(f"{self.name}.offsets[{leg}]", offset, 0.0, 1.0)
            check_range(f"{self.name}.duty[{leg}]", duty, 0.05, 1.0)
        if self.mirror_turning_left_rad_s is not None:
            check_range(f"{self.name}.mirror_turning_left_rad_s", self.mirror_turning_left_rad_s, 0.0, 10.0)

    @property
    def offsets_array(self) -> np.ndarray:
        """(4,) phase offsets."""
        return np.asarray(self.offsets, dtype=float)

    @property
    def duty_array(self) -> np.ndarray:
        """(4,) duty factors."""
        return np.asarray(self.duty, dtype=float)

    @property
    def stance_duration_s(self) -> np.ndarray:
        """(4,) stance time of each leg per cycle, s."""
        return self.duty_array * self.period_s

    @property
    def swing_duration_s(self) -> np.ndarray:
        """(4,) swing time of each leg per cycle, s (0 for a leg always in stance)."""
        return (1.0 - self.duty_array) * self.period_s

    def leg_progress(self, phase: float | np.ndarray) -> np.ndarray:
        """Each leg's progress through its own cycle, in [0, 1): shape (..., 4)."""
        phase = np.asarray(phase, dtype=float)[..., None]
        return np.mod(phase - self.offsets_array, 1.0)

    def contacts(self, phase: float | np.ndarray) -> np.ndarray:
        """Planned stance of each leg at ``phase``: bool, shape (..., 4)."""
        return self.leg_progress(phase) < self.duty_array

    def distinct_offsets(self) -> tuple[float, ...]:
        """The distinct phase offsets of this gait, sorted (the candidates of the paper's code)."""
        return tuple(sorted({round(o, 9) for o in self.offsets}))

    def with_period(self, period_s: float) -> Gait:
        """The same gait at another period."""
        return Gait(self.name, period_s, self.offsets, self.duty, self.tuning, self.mirror_turning_left_rad_s)

    def mirrored(self) -> Gait:
        """The mirror image: the same name and tuning, FR and FL, HR and HL swapped."""
        o, d = self.offsets, self.duty
        return Gait(self.name, self.period_s, (o[1], o[0], o[3], o[2]), (d[1], d[0], d[3], d[2]), self.tuning)


def gait_for_turn(gait: Gait, yaw_rate: float) -> Gait:
    """The table to run ``gait`` with at ``yaw_rate`` (rad/s, positive to the left): its mirror
    image turning left faster than its ``mirror_turning_left_rad_s``, else itself. The controller
    makes this choice (:meth:`gait_env.control.controller.LocomotionController.gait_to_enter`, through
    :func:`gait_env.core.settings.table_for_turn`); callers need not.

    The mirror image is made once per gait (the same object each time: the leg tick keeps its
    gains while the gait object stays the same).
    """
    limit = gait.mirror_turning_left_rad_s
    if limit is None or yaw_rate <= limit:
        return gait
    return _mirror(gait)


@cache
def _mirror(gait: Gait) -> Gait:
    return gait.mirrored()


@dataclass(frozen=True)
class _GaitEntry:
    period_s: float
    offsets: tuple[float, float, float, float]
    duty: float | tuple[float, float, float, float]
    tuning: GaitTuning = field(default_factory=GaitTuning)
    mirror_turning_left_rad_s: float | None = None


def load_gait_library(path: str | Path = GAIT_LIBRARY_FILE) -> dict[str, Gait]:
    """All gaits of a YAML library file, by name."""
    raw = read_yaml(path)
    library = {}
    for name, values in raw.items():
        if not isinstance(values, dict):
            raise ConfigError(f"{path}: gait '{name}' must be a mapping")
        try:
            entry = from_dict(_GaitEntry, values)
            duty = entry.duty if isinstance(entry.duty, tuple) else (entry.duty,) * NUM_LEGS
            library[name] = Gait(
                name, entry.period_s, entry.offsets, duty, entry.tuning, entry.mirror_turning_left_rad_s
            )
        except ConfigError as exc:
            raise ConfigError(f"{path}: gait '{name}': {exc}") from None
    return library


@cache
def default_library() -> dict[str, Gait]:
    """The packaged gait library (read once)."""
    return load_gait_library()


def get_gait(name: str, library: dict[str, Gait] | None = None) -> Gait:
    """The gait called ``name``; an unknown name is a ConfigError listing the known ones."""
    library = default_library() if library is None else library
    try:
        return library[name]
    except KeyError:
        raise ConfigError(f"unknown gait '{name}'; known gaits: {', '.join(sorted(library))}") from None
