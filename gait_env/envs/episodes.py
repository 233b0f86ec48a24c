"""Seeded commanded-speed profiles for the GaitTransition episodes.

A profile is a piecewise-linear command (forward speed ``vx``, lateral speed ``vy``, yaw
rate) over an episode: a sequence of *levels*, each held for a while, joined by ramps or
steps. Each level's forward speed lies in a *speed band* of the gait schedule (the speeds at
which one gait is desired, shrunk by the hysteresis and a margin), and consecutive levels lie
in different bands, so every level change crosses at least one gait threshold: every episode
has decision points.

Times are from the start of the episode, s; speeds m/s in the body (yaw) frame; yaw rate
rad/s. Profiles are drawn from a ``numpy.random.Generator`` only (the env's ``np_random``),
so a seed fixes the episode.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from gait_env.config_loader import check_fields, check_range
from gait_env.core.planning.reference import Command
from gait_env.errors import ConfigError


@dataclass(frozen=True)
class EpisodeConfig:
    """How episodes' command profiles are drawn.

    Attributes:
        duration_s: simulated length of an episode, s (the profile's end truncates it).
        speed_min_m_s: slowest forward-speed level, m/s.
        speed_max_m_s: fastest forward-speed level, m/s.
        band_margin_m_s: levels keep at least this from a threshold's hysteresis band, m/s.
        hold_s: (min, max) time a level is held once the reference has reached it, s.
        ramp_s: (min, max) duration of a ramp between levels, s.
        step_probability: chance that a level change is a step instead of a ramp.
        lateral_speed_max_m_s: a level's lateral speed is uniform in +- this, m/s ...
        lateral_probability: ... with this probability (else 0).
        yaw_rate_max_rad_s: a level's yaw rate is uniform in +- this, rad/s ...
        yaw_probability: ... with this probability (else 0).
    """

    duration_s: float = 12.0
    speed_min_m_s: float = 0.4
    speed_max_m_s: float = 3.0
    band_margin_m_s: float = 0.15
    hold_s: tuple[float, float] = (1.0, 2.0)
    ramp_s: tuple[float, float] = (0.3, 1.2)
    step_probability: float = 0.3
    lateral_speed_max_m_s: float = 0.2
    lateral_probability: float = 0.3
    yaw_rate_max_rad_s: float = 0.5
    yaw_probability: float = 0.3

    def __post_init__(self) -> None:
        check_fields(
            self,
            duration_s=(0.5, 3600.0),
            speed_min_m_s=(0.0, 4.0),
            speed_max_m_s=(self.speed_min_m_s, 4.0),
            band_margin_m_s=(0.0, 2.0),
        )
        for name in ("hold_s", "ramp_s"):
            low, high = getattr(self, name)
            check_range(f"{name}[0]", low, 0.0, 60.0)
            check_range(f"{name}[1]", high, low, 60.0)
        for name in ("step_probability", "lateral_probability", "yaw_probability"):
            check_range(name, getattr(self, name), 0.0, 1.0)
        check_fields(self, lateral_speed_max_m_s=(0.0, 2.0), yaw_rate_max_rad_s=(0.0, 4.0))


def speed_bands(
    upper_speeds_m_s: tuple[float, ...], hysteresis_m_s: float, config: EpisodeConfig
) -> np.ndarray:
    """(G, 2) [low, high] forward speeds, m/s, at which each of the G gaits is desired for sure.

    Band i lies between threshold i-1 and threshold i, each widened by the hysteresis and
    the margin; the first starts at ``speed_min_m_s`` and the last ends at ``speed_max_m_s``.
    An empty band is a ConfigError.
    """
    pad = hysteresis_m_s + config.band_margin_m_s
    lows = [config.speed_min_m_s] + [t + pad for t in upper_speeds_m_s]
    highs = [t - pad for t in upper_speeds_m_s] + [config.speed_max_m_s]
    bands = np.array([lows, highs]).T
    for i, (low, high) in enumerate(bands):
        if not low < high:
            raise ConfigError(
                f"speed band of gait {i} is empty ([{low:.3g}, {high:.3g}] m/s): widen "
                "episode.speed_min_m_s/speed_max_m_s or move the thresholds apart"
            )
    return bands


def min_duration_s(bands: np.ndarray, config: EpisodeConfig, max_accel_m_s2: float) -> float:
    """Shortest episode, s, that surely holds one threshold crossing of the reference speed.

    The reference reaches the first level (from rest), holds it, and then ramps to a level in
    another band (the ramp lasts at least as long as the reference needs at ``max_accel_m_s2``).
    """
    span = float(bands[-1, 1] - bands[0, 0])
    reach = float(bands[-1, 1]) / max_accel_m_s2
    return reach + config.hold_s[1] + max(config.ramp_s[1], span / max_accel_m_s2)


@dataclass(frozen=True)
class CommandProfile:
    """A piecewise-linear command over an episode.

    Attributes:
        times_s: (n,) non-decreasing knot times, s (two equal times make a step).
        values: (n, 3) command at the knots: vx m/s, vy m/s, yaw rate rad/s (body frame).
        bands: (n,) index of the speed band (gait) of each knot's level.
        duration_s: the episode's length, s.
    """

    times_s: np.ndarray
    values: np.ndarray
    bands: np.ndarray
    duration_s: float

    def value_at(self, time_s: float) -> np.ndarray:
        """(3,) command (vx, vy, yaw rate) at ``time_s`` (after a step: the new value)."""
        return np.array(self._values_at(time_s), dtype=self.values.dtype)

    def command_at(self, time_s: float) -> Command:
        """The :class:`Command` at ``time_s``."""
        vx, vy, yaw_rate = self._values_at(time_s)
        return Command(float(vx), float(vy), float(yaw_rate))

    def _values_at(self, time_s: float) -> list[float]:
        """:meth:`value_at` as three floats: (1 - w) v_i + w v_(i+1) entry by entry, the
        operations numpy did on the (3,) rows (the same bits), without its per-call overhead,
        which dominates on 3-vectors."""
        times = self.times_s.tolist()
        i = bisect.bisect_right(times, time_s) - 1  # np.searchsorted(..., side="right") - 1
        if i < 0:
            return self.values[0].tolist()
        if i >= len(times) - 1:
            return self.values[-1].tolist()
        t0, t1 = times[i], times[i + 1]
        w = (time_s - t0) / (t1 - t0) if t1 > t0 else 1.0
        here, after = self.values[i].tolist(), self.values[i + 1].tolist()
        return [(1.0 - w) * a + w * b for a, b in zip(here, after, strict=True)]


def generate_profile(
    rng: np.random.Generator, bands: np.ndarray, config: EpisodeConfig, max_accel_m_s2: float
) -> CommandProfile:
    """Draw a profile whose consecutive levels lie in different speed bands.

    Args:
        rng: the random generator (the env's ``np_random``).
        bands: (G, 2) speed bands from :func:`speed_bands`, G >= 2.
        config: the episode settings.
        max_accel_m_s2: the body reference's acceleration limit; a level's hold starts once
            the reference can have reached it.

    Returns:
        The profile, covering [0, ``config.duration_s``].
    """
    n_bands = len(bands)

    def level(band: int) -> np.ndarray:
        vx = rng.uniform(bands[band, 0], bands[band, 1])
        vy = (
            rng.uniform(-1.0, 1.0) * config.lateral_speed_max_m_s
            if rng.random() < config.lateral_probability
            else 0.0
        )
        wz = (
            rng.uniform(-1.0, 1.0) * config.yaw_rate_max_rad_s
            if rng.random() < config.yaw_probability
            else 0.0
        )
        return np.array([vx, vy, wz])

    band = int(rng.integers(n_bands))
    value = level(band)
    # The robot starts at rest: the first level's hold starts once the reference can be there.
    t = float(value[0]) / max_accel_m_s2
    times, values, band_of = [0.0], [value], [band]
    while True:
        t += rng.uniform(*config.hold_s)
        times.append(t)
        values.append(value)
        band_of.append(band)
        if t >= config.duration_s:
            break
        band = int((band + rng.integers(1, n_bands)) % n_bands)
        new_value = level(band)
        ramp_s = 0.0 if rng.random() < config.step_probability else rng.uniform(*config.ramp_s)
        reach_s = abs(new_value[0] - value[0]) / max_accel_m_s2
        t_end = t + ramp_s
        times.append(t_end)
        values.append(new_value)
        band_of.append(band)
        t = max(t_end, t + reach_s)
        value = new_value
    return CommandProfile(
        np.asarray(times), np.asarray(values), np.asarray(band_of), float(config.duration_s)
    )
