"""Analytic gait selectors for the GaitChoice envs, with Stable-Baselines3's ``predict``.

Like :mod:`baselines.selection.selectors` for the GaitTransition envs: each selector is attached to the
env it acts in (``choice_selector(name, env)``) and reads what it needs from the env (the
command, the running gait, the predicted costs, a copy of the simulation); ``obs`` serves only
for its shape. The action is the env's: a 0-d int64 gait action (0 keeps, 1 + i switches to
gait i), or with ``choose_phase`` a (2,) int64 array of the gait action and eq. 16's phase
index for that gait (the least predicted MPC cost; the phase the env takes by default).

- ``speed``: the GaitTransition env's speed schedule (:class:`~gait_env.core.planning.candidates.
  SpeedGaitSchedule`, its defaults: trot up to 1.6 m/s, bound to 2.3, gallop above, with
  0.1 m/s hysteresis) on the body reference's forward speed, as that env reads it; decided at
  the GaitChoice cadence instead of at the first MPC step past a threshold.
- ``cot``: the gait of least measured cost of transport at the commanded forward speed, from
  ``gait-env cot``'s table (``docs/cot/cot.json``; the env's energy measure) as the package
  ships it (``configs/cot_schedule.yaml``, :mod:`baselines.selection.cot_schedule`): its
  crossovers (where the least-CoT gait changes) made into a speed schedule
  with the speed schedule's hysteresis, 0.1 m/s: a gait is left only once the command is
  0.1 m/s past its range, so that a command at a crossover does not flip gaits.
- ``argmin``: the gait action of least predicted MPC cost (the observation's costs, raw; a
  keep wins a tie with a switch to the running gait, which is the same action).
- ``oracle``: tries every gait (keep, and a switch to each other at eq. 16's phase) in a copy of
  the simulation for ``window_s`` (1 s) of simulated time, and takes the least realized cost
  (minus the reward, a fall charged as the reward charges it): the GaitTransition oracle's
  rollouts (the env's snapshot, run, restore), over gaits instead of phases. Its tries run
  here, one after another (``workers`` is accepted for ``evaluate``'s sake; the process pool
  of the GaitTransition oracle is not built for this env).
- ``random``: a uniformly random action (seeded; reseeded by ``reset``).
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Any

import numpy as np

from baselines.selection.cot_schedule import load_schedule
from baselines.selection.selectors import (
    AttachedSelector,
    SeededSelector,
    TryingSelector,
)
from gait_env.core.planning.candidates import SpeedGaitSchedule
from gait_env.errors import ConfigError, UsageError

# The speed schedule's hysteresis (SpeedGaitSchedule's default), m/s.
COT_HYSTERESIS_M_S = SpeedGaitSchedule().hysteresis_m_s


class ChoiceSelectorName(str, enum.Enum):
    """The analytic selectors of the GaitChoice envs."""

    SPEED = "speed"
    COT = "cot"
    ARGMIN = "argmin"
    ORACLE = "oracle"
    RANDOM = "random"


def is_choice_env(env: Any) -> bool:
    """Whether ``env`` (or the env it wraps) is a GaitChoice env."""
    return hasattr(getattr(env, "unwrapped", env), "gait_costs")


class ChoiceSelector(AttachedSelector):
    """Base class: attach to a GaitChoice env, then ``predict`` like an SB3 policy."""

    name: ChoiceSelectorName
    env_kind = "GaitChoice"

    @staticmethod
    def accepts(base: Any) -> bool:
        return is_choice_env(base)

    def action(self) -> np.ndarray:
        """The env action that runs :meth:`choose_gait`'s gait."""
        return self.action_of(self.choose_gait())

    def action_of(self, gait_index: int) -> np.ndarray:
        """The env action that runs gait ``gait_index`` (at eq. 16's phase with ``choose_phase``)."""
        env = self.env
        gait_action = env.gait_action(gait_index)
        if not env.config.choose_phase:
            return np.array(gait_action, dtype=np.int64)
        return np.array([gait_action, env.entry_phase_index(gait_index)], dtype=np.int64)

    def choose_gait(self) -> int:
        """Index in the env's ``gaits`` of the gait to run from now."""
        raise NotImplementedError


class ScheduleSelector(ChoiceSelector):
    """A speed schedule: the gait for a forward speed, with hysteresis (subclasses give both)."""

    schedule: SpeedGaitSchedule

    def speed_m_s(self) -> float:
        raise NotImplementedError

    def attach(self, env: Any) -> ChoiceSelector:
        super().attach(env)
        names = [g.name for g in self.env.gaits]
        missing = [g for g in self.schedule.gaits if g not in names]
        if missing:
            raise UsageError(
                f"the {self.name.value} schedule's gaits {missing} are not in the env's gaits {names}"
            )
        return self

    def choose_gait(self) -> int:
        env = self.env
        names = [g.name for g in env.gaits]
        desired = self.schedule.desired_gait(self.speed_m_s(), names[env.current_gait_index])
        return names.index(desired)


class SpeedScheduleSelector(ScheduleSelector):
    """The GaitTransition env's speed schedule on the body reference's forward speed."""

    name = ChoiceSelectorName.SPEED

    def __init__(self, env: Any = None, schedule: SpeedGaitSchedule | None = None) -> None:
        self.schedule = schedule or SpeedGaitSchedule()
        super().__init__(env)

    def speed_m_s(self) -> float:
        return float(self.env.controller.reference.vel_body[0])


def cot_schedule(path: str | Path | None = None, measure: str = "mechanical") -> SpeedGaitSchedule:
    """The least-CoT gait against commanded speed as a speed schedule: the gaits in the order the
    crossovers of ``measure`` pass them, switching at the crossover speeds, with
    :data:`COT_HYSTERESIS_M_S`; from the packaged ``configs/cot_schedule.yaml`` (None) or from
    ``path``, a ``gait-env cot`` JSON file or such a YAML file (:mod:`baselines.selection.cot_schedule`)."""
    try:
        schedule = load_schedule(path, measure)
    except ConfigError as exc:
        raise UsageError(f"the cot selector: {exc}") from None
    return SpeedGaitSchedule(schedule.gaits, schedule.switch_speeds_m_s, COT_HYSTERESIS_M_S)


class CotScheduleSelector(ScheduleSelector):
    """The gait of least measured CoT at the commanded forward speed, with hysteresis."""

    name = ChoiceSelectorName.COT

    def __init__(self, env: Any = None, path: str | Path | None = None, measure: str | None = None) -> None:
        self._path = path
        self._measure = measure
        self.schedule = SpeedGaitSchedule()  # replaced at attach, from the env's energy measure
        super().__init__(env)

    def attach(self, env: Any) -> ChoiceSelector:
        measure = self._measure or env.unwrapped.config.reward.energy_measure.value
        self.schedule = cot_schedule(self._path, measure)
        return super().attach(env)

    def speed_m_s(self) -> float:
        return float(self.env.command_now()[0])


class ArgminSelector(ChoiceSelector):
    """The gait of least predicted MPC cost (keep on a tie; a failed gait never wins unless all fail)."""

    name = ChoiceSelectorName.ARGMIN

    def choose_gait(self) -> int:
        env = self.env
        costs = env.gait_costs()
        current = env.current_gait_index
        best = int(np.argmin(costs))
        return current if costs[current] <= costs[best] else best


class OracleSelector(TryingSelector, ChoiceSelector):
    """The gait of least realized cost over ``window_s`` of simulated time, each tried in a copy."""

    name = ChoiceSelectorName.ORACLE
    # last_costs: (1 + G,) the realized cost of each gait action at the last decision, indexed
    # as the env's actions and its info's candidate_costs (0 keeps: the entry of 1 + current
    # again, not tried twice).

    def choose_gait(self) -> int:
        env = self.env
        self.last_costs = None
        current = env.current_gait_index
        if not env.decision_pending:
            return current
        costs = np.array([env.rollout_cost(self.action_of(i), self.window_s) for i in range(env.num_gaits)])
        self.last_costs = np.concatenate([[costs[current]], costs])
        best = int(np.argmin(costs))
        return current if costs[current] <= costs[best] else best

    def close(self) -> None:
        """Nothing to release (no worker processes); for the evaluators' sake."""


class RandomSelector(SeededSelector, ChoiceSelector):
    """A uniformly random action from its own generator (``seed``; reseeded by ``reset``)."""

    name = ChoiceSelectorName.RANDOM

    def action(self) -> np.ndarray:
        env = self.env
        gait_action = int(self.rng.integers(1 + env.num_gaits))
        if not env.config.choose_phase:
            return np.array(gait_action, dtype=np.int64)
        return np.array([gait_action, int(self.rng.integers(env.num_candidates))], dtype=np.int64)


CHOICE_SELECTORS: dict[ChoiceSelectorName, type[ChoiceSelector]] = {
    ChoiceSelectorName.SPEED: SpeedScheduleSelector,
    ChoiceSelectorName.COT: CotScheduleSelector,
    ChoiceSelectorName.ARGMIN: ArgminSelector,
    ChoiceSelectorName.ORACLE: OracleSelector,
    ChoiceSelectorName.RANDOM: RandomSelector,
}


def choice_selector(name: str | ChoiceSelectorName, env: Any = None, **kwargs: Any) -> ChoiceSelector:
    """The GaitChoice selector called ``name``, attached to ``env`` if given; an unknown name is a
    ValueError naming it and the known ones."""
    try:
        key = ChoiceSelectorName(name)
    except ValueError:
        known = ", ".join(s.value for s in ChoiceSelectorName)
        raise ValueError(f"unknown GaitChoice selector {name!r}; known: {known}") from None
    return CHOICE_SELECTORS[key](env, **kwargs)
