"""The short-episode env settings the env and training tests share (not a test module)."""

from gait_env.core.planning.candidates import SpeedGaitSchedule
from gait_env.envs.env_config import EnvConfig
from gait_env.envs.episodes import EpisodeConfig

# Three simulated seconds, two gaits that hold at these speeds: every episode has decisions.
SHORT = EnvConfig(
    schedule=SpeedGaitSchedule(("trot", "trot_running"), (0.6,), 0.05),
    episode=EpisodeConfig(
        duration_s=3.0,
        speed_min_m_s=0.2,
        speed_max_m_s=1.0,
        band_margin_m_s=0.1,
        hold_s=(0.4, 0.8),
        ramp_s=(0.2, 0.5),
    ),
    min_dwell_s=0.3,
)
