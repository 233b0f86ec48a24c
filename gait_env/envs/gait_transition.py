"""The GaitTransition env: the choice of a gait transition's entry phase as an RL action."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from gait_env.core.gait.gaits import Gait, get_gait
from gait_env.core.planning.candidates import count_failures
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.envs.env_config import EnvConfig, load_env_config
from gait_env.envs.env_interval import Decision, EnvSnapshot, Interval, interval_info, reward_terms
from gait_env.envs.env_kwargs import ENV_KWARGS, apply_overrides
from gait_env.envs.env_rendering import EnvRenderer, has_display
from gait_env.envs.env_simulator import IntervalSimulator
from gait_env.envs.env_spaces import check_action, observation_space, observe
from gait_env.envs.env_threads import one_blas_thread, rescan_thread_pools
from gait_env.envs.env_views import SimulatedEnvViews
from gait_env.envs.episodes import speed_bands
from gait_env.errors import ConfigError


class GaitTransitionEnv(SimulatedEnvViews, gym.Env, EzPickle):
    r"""A Mini Cheetah runs under convex MPC in MuJoCo; the agent chooses how each gait change enters.

    ## Description
    The robot follows a commanded velocity that changes over the episode (ramps and steps of the
    forward speed across the gait thresholds, sometimes with a lateral speed or a yaw rate). A
    speed-driven gait schedule picks the gait for the body reference's forward speed: gait i of
    ``schedule.gaits`` up to ``schedule.upper_speeds_m_s[i]`` (with hysteresis). Whenever the
    schedule asks for a new gait, the episode stops at a *decision point*: the agent chooses the
    phase at which the robot enters the target gait, from a grid of K candidate phases. The
    convex MPC, the footstep planner and the leg controllers do the rest. The analytic choice
    of the paper (eq. 16) is the candidate of least predicted MPC cost; this env asks
    whether an agent can do better.

    One `step` is one decision: the env switches gait at the chosen phase and simulates on
    (500 Hz leg control, MPC every 0.026 s) until the next decision point, a fall, or the end
    of the command profile. Decision points fall on MPC-step boundaries, at least
    ``min_dwell_s`` after the last switch.

    ## Action Space
    `Discrete(K)`, K = ``transition.grid_size`` (10 by default): action k enters the target gait
    at phase k / K of its cycle. An action outside [0, K-1] (or not an integer) raises a
    `ValueError` that names it and the valid range. "Switch at once keeping the gait clock"
    (Cheetah-Software's way) is the candidate nearest the current phase, which the
    observation holds.

    ## Observation Space
    A `Box(float32)` of 18 + 2 G + K entries (G = number of gaits, 3 by default: 34 entries;
    the `Blind` variant leaves out the last K: 24 entries), clipped to the bounds, in this order:

    | Index            | Observation                                              | Unit       | Bounds    |
    |------------------|----------------------------------------------------------|------------|-----------|
    | 0                | trunk height above the floor                             | m          | [-2, 2]   |
    | 1, 2             | trunk roll, pitch                                        | rad        | [-pi, pi] |
    | 3 - 5            | trunk linear velocity, trunk frame (x fwd, y left, z up) | m/s        | [-20, 20] |
    | 6 - 8            | trunk angular velocity, trunk frame                      | rad/s      | [-50, 50] |
    | 9 - 11           | command: forward, lateral speed, yaw rate                | m/s, rad/s | [-10, 10] |
    | 12 .. 11+G       | current gait, one-hot over ``schedule.gaits``            |            | [0, 1]    |
    | 12+G .. 11+2G    | target gait, one-hot (= current at the end)              |            | [0, 1]    |
    | 12+2G, 13+2G     | sin, cos of 2 pi x the current gait's phase              |            | [-1, 1]   |
    | 14+2G .. 17+2G   | foot contacts in MuJoCo, FR FL HR HL                     |            | {0, 1}    |
    | 18+2G .. 17+2G+K | the K candidates' predicted costs, normalized            |            | [0, 1]    |

    The predicted cost of candidate k is the optimal value of the MPC's QP (eq. 14) over the
    evaluation horizon with that candidate's contact plan (:func:`gait_env.control.candidate_eval.
    evaluate_candidates`); normalized as (c_k - min c) / (max c - min c + 1e-9), so that 0 marks
    the argmin choice and 1 the worst; a failed evaluation counts as 1. At the end of an
    episode (no decision pending) the costs are 0.

    ## Rewards
    The reward of a step is minus the cost realized in MuJoCo from the decision up to the next
    one (or to the end), summed over the MPC steps of that interval (every 0.026 s):

    - *reward_tracking* = - ``reward.tracking_weight`` sum_k (x_k - x_ref,k)^T Q (x_k - x_ref,k):
      the measured state against the reference the MPC tracked, weighted by the MPC's Q
      (``controller.mpc.state_weights``);
    - *reward_force* = - ``reward.force_weight`` sum_k alpha ||f_k||^2: the foot forces the MPC
      applied, weighted by the MPC's alpha (``controller.mpc.force_weight``);
    - *reward_fall* = - (``reward.fall_penalty`` + ``reward.fall_penalty_per_s`` x the time left
      in the command profile) if the robot fell in the interval, else 0: a fall costs more than
      running on would have, so that falling early never pays.

    `reward = reward_tracking + reward_force + reward_fall`, and each term is in `info`.

    ## Starting State
    The home pose with the leg angles perturbed uniformly by +- ``init_joint_noise_rad``, at
    rest, in the first gait of the schedule at a random phase; a command profile drawn from
    the env's seeded generator. `reset` simulates up to the first decision point.

    ## Episode End
    - *Termination*: the robot falls: its up axis tilts more than 60 degrees, the trunk drops
      below 0.12 m, or a robot part other than a foot touches the ground.
    - *Truncation*: the command profile ends (``episode.duration_s`` of simulated time,
      12 s by default), or the `TimeLimit` of the registration (64 decisions).
    If no decision point comes before the episode ends (a fall in the first gait), `reset`
    returns the final observation and the first `step` (any valid action) ends the episode:
    with reward *reward_fall* after a fall (the same penalty, so an early fall never pays),
    with reward 0 at the profile's end.

    ## Info
    From `step`: ``reward_tracking``, ``reward_force``, ``reward_fall`` (the reward's terms);
    ``cost_tracking``, ``cost_force`` (the sums, unweighted); ``chosen_action``,
    ``chosen_phase``, ``switched_from``, ``switched_to``; ``chosen_predicted_cost`` (nan-free:
    inf if not evaluated or failed); ``interval_s``, ``mpc_steps``, ``energy_j`` (positive
    mechanical work of the joints), ``distance_m`` (trunk path length in the ground plane),
    ``cost_of_transport`` (energy / (m g distance)); ``mpc_failures``, ``mpc_solves`` (in the
    interval); ``candidate_failures`` (candidates of the decision just taken whose QP the
    solver failed on: their cost is inf; 0 if the candidates were not evaluated); ``fell``,
    ``fall_reason`` ("" if none), ``profile_end``; and, from `step` and
    `reset`, the decision point the observation shows: ``time_s``, ``current_gait``,
    ``target_gait``, ``current_phase``, ``candidate_phases`` (K,), ``candidate_costs`` (K,
    predicted, inf where failed; absent in the `Blind` variant unless requested), and
    ``decision`` (False at the episode's end). With ``record_timing``: ``mpc_ms_median``,
    ``candidate_eval_ms``, ``step_wall_ms``.

    ## Arguments
    `gymnasium.make("GaitTransition-v1", config=..., grid_size=..., ...)`: ``config`` is an
    :class:`~gait_env.envs.env_config.EnvConfig` or the path of a YAML file of its fields
    (``configs/env.yaml``); each keyword below overrides one setting (None keeps it;
    :data:`gait_env.envs.env_kwargs.ENV_KWARGS` is the mapping):

    | Keyword                 | EnvConfig field                               | Type               |
    |-------------------------|-----------------------------------------------|--------------------|
    | `gaits`                 | `schedule.gaits`                              | tuple of str       |
    | `upper_speeds_m_s`      | `schedule.upper_speeds_m_s`                   | tuple of float     |
    | `hysteresis_m_s`        | `schedule.hysteresis_m_s`                     | float              |
    | `grid_size`             | `transition.grid_size`                        | int                |
    | `eval_horizon`          | `transition.horizon`                          | "full" or "half"   |
    | `eval_method`           | `transition.method`                           | "qp" or "rollout"  |
    | `episode_s`             | `episode.duration_s`                          | float              |
    | `speed_range_m_s`       | `episode.speed_min_m_s`, `speed_max_m_s`      | (float, float)     |
    | `lateral_speed_max_m_s` | `episode.lateral_speed_max_m_s`               | float              |
    | `yaw_rate_max_rad_s`    | `episode.yaw_rate_max_rad_s`                  | float              |
    | `observe_costs`         | `observe_costs`                               | bool               |
    | `record_timing`         | `record_timing`                               | bool               |
    | `render_mode`           | (not a setting)                               | "rgb_array", "human" |

    ## Rendering
    "rgb_array": an offscreen MuJoCo render from a camera that follows the trunk. Headless,
    ``import gait_env`` picks OSMesa or EGL, whichever loads (a ``MUJOCO_GL`` you set is
    kept; see :mod:`gait_env.sim.headless_gl`); where neither loads, everything but rendering
    works and `render` raises ``RenderingUnavailable`` naming the Debian packages to
    install. "human": MuJoCo's passive viewer, synchronized at ``render.fps`` in simulated
    time (needs a display). Between decisions, :meth:`set_frame_callback` receives the env
    at ``render.fps`` frames per simulated second (``gait-env video`` uses it).

    ## Threads
    `reset`, `step`, `candidate_costs` and `rollout_cost` run with the process's BLAS/OpenMP
    pools at one thread and put them back afterwards (:mod:`gait_env.envs.env_threads`): the
    env's matrices are small, and vec-env workers that each ran OpenBLAS's default of one
    thread per core would fight over the cores. An episode is bit-identical in-process and in a
    vec-env worker.

    ## Version History
    The version policy: an env id is a promise that a seeded episode stays the same. Any
    change that alters a seeded episode (its command profile, start, simulation, candidate
    costs, observations or rewards, to 1e-9) bumps the version; the shipped models
    (``models/``) are then re-evaluated, or retrained, under the new id.
    ``tests/test_golden_episodes.py`` pins seeded episodes of both ids and fails, saying so,
    when one changes.

    * v1: the env of release 0.2 (the robust controller: stance damping, the elliptic friction
      cone, the horizon's speed ramp, forward integral action, the trot's wait for late feet).
      Frozen: its golden episodes are pinned.
    * v0: no longer registered (``gymnasium.make`` raises ``DeprecatedEnv`` naming v1). Its
      episodes changed with every controller change while it was registered, so results
      published under v0 cannot be reproduced.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(
        self,
        config: EnvConfig | str | os.PathLike[str] | None = None,
        *,
        gaits: tuple[str, ...] | list[str] | None = None,
        upper_speeds_m_s: tuple[float, ...] | list[float] | None = None,
        hysteresis_m_s: float | None = None,
        grid_size: int | None = None,
        eval_horizon: str | None = None,
        eval_method: str | None = None,
        episode_s: float | None = None,
        speed_range_m_s: tuple[float, float] | list[float] | None = None,
        lateral_speed_max_m_s: float | None = None,
        yaw_rate_max_rad_s: float | None = None,
        observe_costs: bool | None = None,
        record_timing: bool | None = None,
        render_mode: str | None = None,
    ) -> None:
        overrides = {name: value for name, value in locals().items() if name in ENV_KWARGS}
        EzPickle.__init__(self, config, render_mode=render_mode, **overrides)
        if config is None or isinstance(config, (str, os.PathLike)):
            config = load_env_config(None if config is None else Path(config))
        elif not isinstance(config, EnvConfig):
            raise ConfigError(f"config must be an EnvConfig or a YAML path, got {type(config).__name__}")
        config = apply_overrides(config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported; choose one of {self.metadata['render_modes']}"
            )
        if render_mode == "human" and not has_display():
            raise RuntimeError(
                "render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
                "use render_mode='rgb_array' (with MUJOCO_GL=egl or osmesa) to render headless"
            )
        self.config = config
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": config.render.fps}
        self.gaits: tuple[Gait, ...] = tuple(get_gait(name) for name in config.schedule.gaits)
        self._gait_index = {g.name: i for i, g in enumerate(self.gaits)}
        self.num_candidates = config.num_candidates
        self._bands = speed_bands(
            config.schedule.upper_speeds_m_s, config.schedule.hysteresis_m_s, config.episode
        )
        self._sim = IntervalSimulator(config, self.gaits)
        self._mass_g = self.robot.total_mass() * GRAVITY_M_S2

        self.observation_space = observation_space(len(self.gaits), self.num_candidates, config.observe_costs)
        self.action_space = spaces.Discrete(self.num_candidates)

        self._episode_over = True
        self._frame_callback: Callable[[GaitTransitionEnv], None] | None = None
        self._end_interval = Interval()
        self._renderer = EnvRenderer(config.render)
        rescan_thread_pools()
        self._hook_frames()

    # ---- the Gymnasium API -----------------------------------------------------------------
    @one_blas_thread
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Draw a command profile, start the robot, and simulate up to the first decision.

        The env takes no reset ``options``; any key raises ``ValueError`` naming it.
        """
        self._end_interval = self._start_episode(seed, options, "GaitTransitionEnv")
        return self._observation(), self._decision_info()

    @one_blas_thread
    def step(self, action: Any):
        """Switch at the chosen candidate phase and simulate up to the next decision (or the end)."""
        if self.profile is None or self._episode_over:
            raise RuntimeError("the episode is over (or was never started): call reset() first")
        index = check_action(action, self.num_candidates)
        start = time.perf_counter()
        decision = self._sim.pending
        info: dict[str, Any] = {}
        if decision is None:
            # The episode ended before any decision point (see the env card): nothing to choose,
            # but a fall still costs its penalty, so that an early fall never pays.
            ended = self._end_interval
            self._episode_over = True
            outcome = Interval(fell=ended.fell, fall_reason=ended.fall_reason, profile_end=ended.profile_end)
            reward, terms = self._reward(outcome)
            info.update(terms)
            info.update(self._interval_info(outcome))
            info.update(
                chosen_action=index,
                chosen_phase=0.0,
                switched_from="",
                switched_to="",
                chosen_predicted_cost=math.inf,
                candidate_failures=0,
            )
            info.update(self._decision_info())
            return self._observation(), reward, ended.fell, not ended.fell, info
        predicted = math.inf
        if decision.results is not None:
            cost = decision.results[index].total_cost
            predicted = float(cost) if np.isfinite(cost) else math.inf
        self._sim.switch(index)
        interval = self._sim.simulate()
        reward, terms = self._reward(interval)
        terminated = interval.fell
        truncated = interval.profile_end and not terminated
        self._episode_over = terminated or truncated
        info.update(terms)
        info.update(self._interval_info(interval))
        info.update(
            chosen_action=index,
            chosen_phase=float(decision.phases[index]),
            switched_from=decision.current.name,
            switched_to=decision.target.name,
            chosen_predicted_cost=predicted,
            candidate_failures=count_failures(decision.results),
        )
        info.update(self._decision_info())
        self._add_timing(info, interval.mpc_ms, start)
        return self._observation(), reward, terminated, truncated, info

    # ---- the decision point, for selectors ---------------------------------------------------
    @property
    def pending_decision(self) -> Decision | None:
        """The decision point the last observation shows, or None at the episode's end."""
        return self._sim.pending

    def candidate_phases(self) -> np.ndarray:
        """(K,) entry phases of the pending decision's candidates (the action's meaning)."""
        if self._sim.pending is None:
            return np.arange(self.num_candidates) / self.num_candidates
        return self._sim.pending.phases.copy()

    @one_blas_thread
    def candidate_costs(self) -> np.ndarray:
        """(K,) predicted MPC costs of the pending decision's candidates, inf where failed.

        Evaluates them now if the env has not (the ``Blind`` variant); all inf at the end.
        """
        decision = self._sim.pending
        if decision is None:
            return np.full(self.num_candidates, np.inf)
        self._sim.evaluate(decision)
        return np.array([r.total_cost if np.isfinite(r.total_cost) else np.inf for r in decision.results])

    def snapshot(self) -> EnvSnapshot:
        """A copy of the whole simulation state: MuJoCo data (all of it, so that a restored run
        continues bit for bit), the controller (scheduler, reference, MPC, stats) and the
        episode's counters."""
        return self._sim.snapshot()

    def restore(self, snap: EnvSnapshot) -> None:
        """Put the env back at ``snap`` (which stays usable for further restores)."""
        self._sim.restore(snap)

    @one_blas_thread
    def rollout_cost(self, action: int, window_s: float | None = None) -> float:
        """Realized cost (minus the reward) of ``action`` at the pending decision, tried in a copy.

        Simulates from the decision with that candidate up to the next decision point, a fall,
        the profile's end, or ``window_s`` of simulated time (if given), then restores the env
        exactly. The oracle selector calls this for every candidate.
        """
        if self._sim.pending is None:
            return 0.0
        interval, time_left_s = self._sim.rollout(check_action(action, self.num_candidates), window_s)
        reward, _ = reward_terms(interval, self.config.reward, time_left_s)
        return -reward

    # ---- observation, reward, info ---------------------------------------------------------
    def _observation(self) -> np.ndarray:
        decision = self._sim.pending
        current = self.controller.scheduler.gait
        target = current if decision is None else decision.target
        costs = self.candidate_costs if self.config.observe_costs and decision is not None else None
        return observe(
            self.observation_space,
            self.robot,
            self.controller.scheduler,
            self.command_now(),
            self._gait_index[current.name],
            self._gait_index[target.name],
            len(self.gaits),
            costs,
        )

    def _reward(self, interval: Interval) -> tuple[float, dict[str, float]]:
        return reward_terms(interval, self.config.reward, self._sim.time_left_s())

    def _interval_info(self, interval: Interval) -> dict[str, Any]:
        return interval_info(interval, self.config.controller.mpc.dt_s, self._mass_g)

    def _decision_info(self) -> dict[str, Any]:
        decision = self._sim.pending
        scheduler = self.controller.scheduler
        info: dict[str, Any] = {
            "time_s": self.robot.time,
            "decision": decision is not None,
            "current_gait": scheduler.gait.name,
            "target_gait": scheduler.gait.name if decision is None else decision.target.name,
            "current_phase": scheduler.phase,
            "candidate_phases": self.candidate_phases(),
        }
        if decision is not None and decision.results is not None:
            info["candidate_costs"] = self.candidate_costs()
            if self.config.record_timing:
                info["candidate_eval_ms"] = decision.eval_ms
        return info
