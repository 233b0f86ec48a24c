"""Analytic transition selectors for the GaitTransition envs, with Stable-Baselines3's ``predict``.

Every selector answers ``predict(obs, state=None, episode_start=None, deterministic=True)
-> (action, state)`` like an SB3 policy, so that one evaluator serves them and trained agents
alike. The action is a 0-d int64 array: the index of the chosen candidate entry phase.

The selectors need more than the observation (the raw predicted costs, the gait clock, a
copy of the simulator), so each one is *attached* to the env it acts in: construct it, then
call ``attach(env)`` (any wrapper of a :class:`~gait_env.envs.gait_transition.GaitTransitionEnv`;
``selector(name, env)`` does both). ``predict`` then reads the env's pending decision, and
``obs`` serves only for its shape (one observation at a time: these selectors are not
vectorized).

- ``argmin``: the paper's eq. 16, the candidate of least predicted MPC cost (in the
  ``Blind`` variant the env evaluates the candidates on request).
- ``oracle``: tries every candidate in a copy of the simulation (MuJoCo data and controller
  state, restored exactly afterwards) up to the next decision point or ``window_s`` of
  simulated time, whichever comes first, and takes the least realized cost: the upper bound.
  With ``workers`` > 1 the tries run in that many processes, with the same results.
- ``random``: a uniformly random candidate (seeded).
- ``fixed``: switch at once keeping the gait clock (Cheetah-Software's way): the candidate
  whose phase is nearest the current gait's phase.
"""

from __future__ import annotations

import enum
from typing import Any

import numpy as np

DEFAULT_ORACLE_WINDOW_S = 1.0


class SelectorName(str, enum.Enum):
    """The analytic selectors."""

    ARGMIN = "argmin"
    ORACLE = "oracle"
    RANDOM = "random"
    FIXED = "fixed"


class AttachedSelector:
    """Base class of the analytic selectors (GaitTransition and GaitChoice): attach to an env,
    then ``predict`` like an SB3 policy. Subclasses give :meth:`accepts` (which envs they act
    in, named by ``env_kind``) and :meth:`action` (the action for the pending decision)."""

    name: enum.Enum
    # The kind of env the selector acts in, for the error attach raises on another.
    env_kind: str

    def __init__(self, env: Any = None) -> None:
        self._env = None
        if env is not None:
            self.attach(env)

    @staticmethod
    def accepts(base: Any) -> bool:
        """Whether the selector acts in ``base`` (an unwrapped env)."""
        raise NotImplementedError

    def attach(self, env: Any) -> AttachedSelector:
        """Act in ``env`` (an env of ``env_kind`` or a wrapper of one); returns self."""
        base = env.unwrapped
        if not self.accepts(base):
            raise TypeError(f"{type(base).__name__} is not a {self.env_kind} env")
        self._env = base
        return self

    @property
    def env(self) -> Any:
        if self._env is None:
            raise RuntimeError(f"the {self.name.value} selector is not attached to an env: call attach(env)")
        return self._env

    def reset(self, seed: int | None = None) -> None:
        """Start an episode (the random selector reseeds)."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The env's action for the pending decision (:meth:`action`), and ``state`` unchanged."""
        obs = np.asarray(observation)
        if obs.ndim > 1 and obs.shape[0] != 1:
            raise ValueError(f"the {self.name.value} selector acts in one env: got a batch of {obs.shape[0]}")
        return self.action(), state

    def action(self) -> np.ndarray:
        """The env action for the pending decision."""
        raise NotImplementedError


class SeededSelector(AttachedSelector):
    """A selector with its own random generator, ``rng`` (``seed``; reseeded by ``reset``): mixed
    in before the GaitTransition or GaitChoice base."""

    def __init__(self, env: Any = None, seed: int | None = 0) -> None:
        super().__init__(env)
        self.rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self.rng = np.random.default_rng(seed)


class TryingSelector(AttachedSelector):
    """An oracle's settings, mixed in before the GaitTransition or GaitChoice base: tries of up
    to ``window_s`` of simulated time, by ``workers`` processes (an integer of at least 1, else
    a ValueError); ``last_costs``, the realized costs of the last decision's tries (None before one)."""

    def __init__(
        self, env: Any = None, window_s: float | None = DEFAULT_ORACLE_WINDOW_S, workers: int = 1
    ) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"the oracle's workers must be an integer of at least 1, got {workers!r}")
        super().__init__(env)
        self.window_s = window_s
        self.workers = workers
        self.last_costs: np.ndarray | None = None


class Selector(AttachedSelector):
    """Base class of the GaitTransition selectors: the action is :meth:`choose`'s entry phase."""

    name: SelectorName
    env_kind = "GaitTransition"

    @staticmethod
    def accepts(base: Any) -> bool:
        return hasattr(base, "pending_decision")

    def action(self) -> np.ndarray:
        """The chosen candidate's index, as a 0-d int64 array."""
        return np.array(self.choose(), dtype=np.int64)

    def choose(self) -> int:
        raise NotImplementedError


class ArgminSelector(Selector):
    """Least predicted MPC cost (eq. 16); a failed candidate never wins unless all fail."""

    name = SelectorName.ARGMIN

    def choose(self) -> int:
        return int(np.argmin(self.env.candidate_costs()))


class OracleSelector(TryingSelector, Selector):
    """Least realized cost, every candidate tried in a copy of the simulation.

    Args:
        env: the env to attach to (or attach later).
        window_s: each try runs up to the next decision point or this long, s (None: up to
            the next decision point, a fall or the episode's end).
        workers: processes trying the candidates (1: here, one after another). With more, a
            pool of that many spawned processes (at most one per candidate), each with an env
            built once from the attached env's config, tries them
            (:mod:`baselines.selection.oracle_pool`): the same costs and choices to the bit, in less wall
            time where cores are free. The pool starts at the first decision and lasts until
            :meth:`close` (or the end of a ``with`` block, or the selector's garbage collection).
    """

    name = SelectorName.ORACLE
    _pool: Any = None  # an OraclePool, made at the first decision that needs it
    # last_costs: (num_candidates,) the realized costs of the last decision's tries.

    def choose(self) -> int:
        env = self.env
        self.last_costs = None
        if env.pending_decision is None:
            return 0
        if min(self.workers, env.num_candidates) > 1:
            self.last_costs = self._pooled_costs(env)
        else:
            tries = range(env.num_candidates)
            self.last_costs = np.array([env.rollout_cost(k, self.window_s) for k in tries])
        return int(np.argmin(self.last_costs))

    def _pooled_costs(self, env: Any) -> np.ndarray:
        """(K,) the tries' costs from the pool (made, or made anew for another config, here)."""
        from baselines.selection.oracle_pool import OraclePool
        from gait_env.envs.portable_snapshot import export_snapshot

        if self._pool is not None and (self._pool.closed or self._pool.config != env.config):
            self.close()
        if self._pool is None:
            self._pool = OraclePool(env.config, min(self.workers, env.num_candidates))
        snapshot = export_snapshot(env.snapshot(), env.robot)
        return self._pool.rollout_costs(snapshot, range(env.num_candidates), self.window_s)

    def close(self) -> None:
        """Shut the worker processes down, if any (safe to call twice; a later decision starts them anew)."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def __enter__(self) -> OracleSelector:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class RandomSelector(SeededSelector, Selector):
    """A uniformly random candidate from its own generator (``seed``; reseeded by ``reset``)."""

    name = SelectorName.RANDOM

    def choose(self) -> int:
        return int(self.rng.integers(self.env.num_candidates))


class FixedSelector(Selector):
    """The candidate phase nearest the current gait clock's phase (keep the clock running)."""

    name = SelectorName.FIXED

    def choose(self) -> int:
        env = self.env
        phases = env.candidate_phases()
        gap = np.abs((phases - env.current_phase + 0.5) % 1.0 - 0.5)
        return int(np.argmin(gap))


SELECTORS: dict[SelectorName, type[Selector]] = {
    SelectorName.ARGMIN: ArgminSelector,
    SelectorName.ORACLE: OracleSelector,
    SelectorName.RANDOM: RandomSelector,
    SelectorName.FIXED: FixedSelector,
}


def selector(name: str | SelectorName, env: Any = None, **kwargs: Any) -> Selector:
    """The selector called ``name``, attached to ``env`` if given; an unknown name is a ValueError."""
    try:
        key = SelectorName(name)
    except ValueError:
        known = ", ".join(s.value for s in SelectorName)
        raise ValueError(f"unknown selector {name!r}; known selectors: {known}") from None
    return SELECTORS[key](env, **kwargs)
