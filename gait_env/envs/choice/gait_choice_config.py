"""Settings of the GaitChoice env: one frozen dataclass, overridable from a YAML file of its fields.

::

    config = load_choice_config("my_choice.yaml")     # the defaults below, overridden by the file
    env = gymnasium.make("GaitChoice-v1", config=config)

The defaults are written once, here (no packaged YAML repeats them). An unknown key or a value
out of range is a :class:`~gait_env.errors.ConfigError` that names the key (and the file).
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gait_env.config_loader import check_fields, check_range, load
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.gait.gaits import get_gait
from gait_env.core.planning.candidates import CandidateMode, SwitchConfig
from gait_env.envs.env_config import RenderConfig
from gait_env.envs.episodes import EpisodeConfig
from gait_env.errors import ConfigError

# The library's locomotion gaits (``stand`` cannot travel; ``trot_running`` is a trot variant),
# in the order of ``gait-env cot``'s table: the observation's one-hots and the actions follow it.
CHOICE_GAITS: tuple[str, ...] = ("walk", "trot", "pace", "bound", "gallop", "pronk")
# One gait period of every gait of the library (0.26 s = 10 MPC steps of 0.026 s); see the card.
DECISION_PERIOD_S = 0.26
# Tolerance of "the decision period is a whole number of MPC steps".
_STEP_ROUNDING = 1e-9


class EnergyMeasure(str, enum.Enum):
    """Which energy the reward charges (``gait-env cot``'s two measures)."""

    MECHANICAL = "mechanical"  # positive joint work, sum max(tau qdot, 0) dt (ClosedLoop.tick)
    ELECTRICAL = "electrical"  # that plus the motors' Joule losses (gait_env.sim.motors.joule_power_w)


# reward.energy_weight's default per measure, 1/J: the mean tracking cost of an episode over its
# mean energy, under the GaitTransition speed schedule on 8 training-split episodes, to two
# significant figures (``python -m baselines.analysis.choice_reward_weight`` measures it; the env card gives
# the figures).
DEFAULT_ENERGY_WEIGHT: dict[EnergyMeasure, float] = {
    EnergyMeasure.MECHANICAL: 0.027,
    EnergyMeasure.ELECTRICAL: 0.013,
}


@dataclass(frozen=True)
class ChoiceRewardConfig:
    """Weights of the GaitChoice reward terms (see the env card).

    Attributes:
        tracking_weight: weight of the realized tracking cost, sum over MPC steps of e^T Q e.
        energy_measure: ``mechanical`` (positive joint work) or ``electrical`` (plus Joule losses).
        energy_weight: weight of the interval's energy, 1/J; None: the measure's default
            (:data:`DEFAULT_ENERGY_WEIGHT`).
        fall_penalty: subtracted once when the robot falls.
        fall_penalty_per_s: also subtracted on a fall, per second of the command profile left;
            it exceeds the reward rate of running on (tracking plus energy, about 6 a second
            under the speed schedule on the default profiles), so that an early fall never pays.
    """

    tracking_weight: float = 1.0
    energy_measure: EnergyMeasure = EnergyMeasure.MECHANICAL
    energy_weight: float | None = None
    fall_penalty: float = 100.0
    fall_penalty_per_s: float = 40.0

    def __post_init__(self) -> None:
        if not isinstance(self.energy_measure, EnergyMeasure):
            try:
                object.__setattr__(self, "energy_measure", EnergyMeasure(self.energy_measure))
            except ValueError:
                allowed = ", ".join(m.value for m in EnergyMeasure)
                raise ConfigError(
                    f"energy_measure: {self.energy_measure!r} is not one of {allowed}"
                ) from None
        check_fields(
            self,
            tracking_weight=(0.0, 1e6),
            fall_penalty=(0.0, 1e9),
            fall_penalty_per_s=(0.0, 1e9),
        )
        if self.energy_weight is not None:
            check_range("energy_weight", self.energy_weight, 0.0, 1e6)

    @property
    def effective_energy_weight(self) -> float:
        """The energy weight in force, 1/J (the measure's default if none is set)."""
        if self.energy_weight is None:
            return DEFAULT_ENERGY_WEIGHT[self.energy_measure]
        return float(self.energy_weight)


def _choice_episode() -> EpisodeConfig:
    # 0.3 to 3.5 m/s, contiguous speed bands (no margin): every speed of the span is a level.
    return EpisodeConfig(speed_min_m_s=0.3, speed_max_m_s=3.5, band_margin_m_s=0.0)


@dataclass(frozen=True)
class GaitChoiceConfig:
    """Everything a GaitChoice env is made of.

    Attributes:
        gaits: the gaits the agent may choose, library names (the action's and observation's order).
        start_gait: the gait the episode starts in (at a random phase); one of ``gaits``.
        decision_period_s: simulated time between decisions, s; a whole number of MPC steps.
        speed_bands: the forward-speed span of ``episode`` is cut into this many equal bands,
            and consecutive levels of a profile lie in different bands
            (:func:`gait_env.envs.episodes.generate_profile`).
        transition: the entry-phase grid (``grid_size`` phases; mode ``grid``) and how eq. 16
            scores the candidates.
        episode: how command profiles are drawn (0.3 to 3.5 m/s by default).
        controller: the locomotion stack.
        reward: the reward's weights and energy measure.
        render: the camera.
        init_joint_noise_rad: initial leg angles are the home pose +- this (uniform), rad.
        choose_phase: the action also picks the entry phase (MultiDiscrete); False: eq. 16 does.
        observe_costs: the observation holds every gait's predicted cost (False: the ``Blind``
            variant; costs are then computed only on request, and for the gait switched to).
        record_timing: wall-clock timings (``*_ms``) in ``info`` (not deterministic).
    """

    gaits: tuple[str, ...] = CHOICE_GAITS
    start_gait: str = "trot"
    decision_period_s: float = DECISION_PERIOD_S
    speed_bands: int = 4
    transition: SwitchConfig = field(default_factory=SwitchConfig)
    episode: EpisodeConfig = field(default_factory=_choice_episode)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    reward: ChoiceRewardConfig = field(default_factory=ChoiceRewardConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    init_joint_noise_rad: float = 0.02
    choose_phase: bool = False
    observe_costs: bool = True
    record_timing: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "gaits", tuple(self.gaits))
        if len(self.gaits) < 2:
            raise ConfigError(f"gaits needs at least two gaits, got {list(self.gaits)}")
        if len(set(self.gaits)) != len(self.gaits):
            raise ConfigError(f"gaits has duplicates: {list(self.gaits)}")
        for name in self.gaits:
            get_gait(name)
        if self.start_gait not in self.gaits:
            raise ConfigError(f"start_gait {self.start_gait!r} is not one of gaits {list(self.gaits)}")
        check_fields(
            self, decision_period_s=(0.01, 60.0), speed_bands=(2, 100), init_joint_noise_rad=(0.0, 0.3)
        )
        steps = self.decision_period_s / self.controller.mpc.dt_s
        if abs(steps - round(steps)) > _STEP_ROUNDING * max(1.0, steps) or round(steps) < 1:
            raise ConfigError(
                f"decision_period_s = {self.decision_period_s:g} is not a whole number of MPC steps "
                f"of {self.controller.mpc.dt_s:g} s"
            )
        if self.transition.candidates is not CandidateMode.GRID:
            raise ConfigError(
                "transition.candidates must be 'grid' in the env (the phase action is a grid index)"
            )

    @property
    def decision_mpc_steps(self) -> int:
        """MPC steps between decisions."""
        return round(self.decision_period_s / self.controller.mpc.dt_s)

    @property
    def num_candidates(self) -> int:
        """K, the entry phases of a switch."""
        return self.transition.grid_size

    def bands(self) -> np.ndarray:
        """(speed_bands, 2) [low, high] forward speeds, m/s: the span cut into equal bands."""
        edges = np.linspace(self.episode.speed_min_m_s, self.episode.speed_max_m_s, self.speed_bands + 1)
        margin = self.episode.band_margin_m_s
        lows, highs = edges[:-1].copy(), edges[1:].copy()
        lows[1:] += margin
        highs[:-1] -= margin
        if not np.all(lows < highs):
            raise ConfigError(
                f"episode.band_margin_m_s = {margin:g} empties the speed bands of width "
                f"{(edges[1] - edges[0]):.3g} m/s: lower it or use fewer speed_bands"
            )
        return np.stack([lows, highs], axis=1)


def load_choice_config(path: str | Path | None = None) -> GaitChoiceConfig:
    """The defaults, overridden by the YAML file at ``path`` if given."""
    return load(GaitChoiceConfig, path)


def apply_overrides(config: GaitChoiceConfig, values: dict[str, Any]) -> GaitChoiceConfig:
    """``config`` with the env constructor's keyword overrides applied (None keeps a field); a bad
    value is a ConfigError naming it."""
    top: dict[str, Any] = {}
    reward: dict[str, Any] = {}
    try:
        for name in ("choose_phase", "observe_costs", "record_timing"):
            if values[name] is not None:
                top[name] = bool(values[name])
        if values["decision_period_s"] is not None:
            top["decision_period_s"] = float(values["decision_period_s"])
        if values["episode_s"] is not None:
            top["episode"] = dataclasses.replace(config.episode, duration_s=float(values["episode_s"]))
        if values["energy_measure"] is not None:
            reward["energy_measure"] = values["energy_measure"]  # ChoiceRewardConfig checks it
        if values["energy_weight"] is not None:
            reward["energy_weight"] = float(values["energy_weight"])
        if reward:
            top["reward"] = dataclasses.replace(config.reward, **reward)
        return dataclasses.replace(config, **top)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
