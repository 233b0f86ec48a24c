"""Settings of the GaitTransition env: one frozen dataclass, overridden from ``configs/env.yaml``.

::

    config = load_env_config("configs/env.yaml")    # defaults overridden by the file
    env = gymnasium.make("GaitTransition-v1", config=config)

An unknown key or a value out of range is a :class:`~gait_env.errors.ConfigError` that names
the key and the file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from gait_env.config_loader import check_fields, load, packaged_config
from gait_env.core.controller_config import ControllerConfig
from gait_env.core.planning.candidates import CandidateMode, SpeedGaitSchedule, SwitchConfig
from gait_env.envs.episodes import EpisodeConfig, min_duration_s, speed_bands
from gait_env.errors import ConfigError

DEFAULT_ENV_CONFIG_FILE = packaged_config("env.yaml")


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms (see the env card).

    Attributes:
        tracking_weight: weight of the realized tracking cost, sum over MPC steps of e^T Q e.
        force_weight: weight of the realized force cost, sum over MPC steps of alpha ||f||^2.
        fall_penalty: subtracted once when the robot falls.
        fall_penalty_per_s: also subtracted on a fall, per second of the command profile left.
            It must exceed the cost rate of surviving (about 15 a second here): without it,
            an early fall ends the episode's costs and scores better than running on.
    """

    tracking_weight: float = 1.0
    force_weight: float = 1.0
    fall_penalty: float = 100.0
    fall_penalty_per_s: float = 40.0

    def __post_init__(self) -> None:
        check_fields(
            self,
            tracking_weight=(0.0, 1e6),
            force_weight=(0.0, 1e6),
            fall_penalty=(0.0, 1e9),
            fall_penalty_per_s=(0.0, 1e9),
        )


@dataclass(frozen=True)
class RenderConfig:
    """The tracking camera of ``render()``.

    Attributes:
        width, height: image size, pixels.
        distance_m: camera distance from the trunk, m.
        azimuth_deg, elevation_deg: camera direction, degrees (MuJoCo's free camera).
        fps: frames per simulated second when frames are recorded between decisions.
    """

    width: int = 480
    height: int = 360
    distance_m: float = 1.6
    azimuth_deg: float = 120.0
    elevation_deg: float = -20.0
    fps: float = 30.0

    def __post_init__(self) -> None:
        check_fields(
            self,
            width=(16, 4096),
            height=(16, 4096),
            distance_m=(0.1, 100.0),
            azimuth_deg=(-360.0, 360.0),
            elevation_deg=(-90.0, 90.0),
            fps=(1.0, 500.0),
        )


@dataclass(frozen=True)
class EnvConfig:
    """Everything a GaitTransition env is made of.

    Attributes:
        schedule: the gait set and the forward-speed thresholds between gaits (the
            schedule reads the body reference's forward speed, m/s).
        transition: the candidate grid (``grid_size`` entry phases; mode ``grid`` only, so
            that the action space is fixed) and how candidates are evaluated.
        episode: how command profiles are drawn.
        controller: the locomotion stack.
        reward: weights of the reward terms.
        render: the camera.
        min_dwell_s: a new decision waits at least this long after the last switch, s.
        init_joint_noise_rad: initial leg angles are the home pose +- this (uniform), rad.
        observe_costs: the observation holds the candidates' normalized predicted costs
            (False: the ``Blind`` variant; candidates are then evaluated only on request).
        record_timing: put wall-clock timings (``*_ms``) into ``info``; off by default
            because they differ from run to run, and ``info`` is otherwise a deterministic
            function of the seed and the actions.
    """

    schedule: SpeedGaitSchedule = field(default_factory=SpeedGaitSchedule)
    transition: SwitchConfig = field(default_factory=SwitchConfig)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    min_dwell_s: float = 0.5
    init_joint_noise_rad: float = 0.02
    observe_costs: bool = True
    record_timing: bool = False

    def __post_init__(self) -> None:
        check_fields(self, min_dwell_s=(0.0, 60.0), init_joint_noise_rad=(0.0, 0.3))
        gaits = self.schedule.gaits
        if len(gaits) < 2:
            raise ConfigError(f"schedule.gaits needs at least two gaits, got {list(gaits)}")
        if len(set(gaits)) != len(gaits):
            raise ConfigError(f"schedule.gaits has duplicates: {list(gaits)}")
        # The gait names, the thresholds' count and order are SpeedGaitSchedule's checks.
        thresholds = self.schedule.upper_speeds_m_s
        if self.transition.candidates is not CandidateMode.GRID:
            raise ConfigError(
                "transition.candidates must be 'grid' in the env (the action space is Discrete(grid_size))"
            )
        bands = speed_bands(thresholds, self.schedule.hysteresis_m_s, self.episode)
        needed = min_duration_s(bands, self.episode, self.controller.reference.max_accel_m_s2)
        if self.episode.duration_s < needed:
            raise ConfigError(
                f"episode.duration_s = {self.episode.duration_s:g} is too short for a sure gait "
                f"change with these speeds and holds: at least {needed:.3g} s"
            )

    @property
    def num_candidates(self) -> int:
        """K, the size of the action space."""
        return self.transition.grid_size


def load_env_config(path: str | Path | None = None) -> EnvConfig:
    """The defaults, overridden by the YAML file at ``path`` if given."""
    return load(EnvConfig, path)
