"""The GaitChoice env: which gait to run, and when to change it, as an RL action."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.utils import EzPickle

from gait_env.core.gait.gaits import Gait, get_gait
from gait_env.core.spatial import GRAVITY_M_S2
from gait_env.envs.choice.choice_simulator import ChoiceInterval, ChoiceSimulator, ChoiceSnapshot
from gait_env.envs.choice.choice_spaces import (
    KEEP,
    action_space,
    check_action,
    observation_space,
    observe,
    reward_terms,
)
from gait_env.envs.choice.gait_choice_config import GaitChoiceConfig, apply_overrides, load_choice_config
from gait_env.envs.env_interval import interval_info
from gait_env.envs.env_rendering import EnvRenderer, has_display
from gait_env.envs.env_threads import one_blas_thread, rescan_thread_pools
from gait_env.envs.env_views import SimulatedEnvViews
from gait_env.errors import ConfigError


class GaitChoiceEnv(SimulatedEnvViews, gym.Env, EzPickle):
    r"""A Mini Cheetah runs under convex MPC in MuJoCo; the agent chooses its gait, and when to change it.

    ## Description
    The robot follows a commanded velocity that changes over the episode (ramps and steps of
    the forward speed between 0.3 and 3.5 m/s, sometimes with a lateral speed or a yaw rate,
    drawn as the GaitTransition episodes are). No speed schedule applies: at every decision
    the agent keeps the running gait or switches to another gait of the library (walk, trot,
    pace, bound, gallop, pronk). A switch enters its gait at the entry phase of least
    predicted MPC cost (the seed paper's eq. 16, the GaitTransition env's ``argmin``), or, with
    ``choose_phase``, at the phase the agent picks. The reward charges tracking error and
    energy, so that an agent can discover its own gait schedule against speed (which gait is
    cheapest where, as ``gait-env cot`` measures it for steady runs).

    One `step` is one decision interval: the env applies the choice and simulates on (500 Hz
    leg control, MPC every 0.026 s) for ``decision_period_s`` of simulated time, or to a fall,
    or to the end of the command profile. **Decisions every 0.26 s** (10 MPC steps; the first
    at t = 0, before any step): one gait period of every gait of the library, which is also
    the horizon over which eq. 16 predicts each gait's cost (one target period), so that the
    predicted costs the agent sees and the reward of its choice cover the same stretch of
    time. Shorter would decide again before a switch has played out (the swings in progress
    finish, then the new gait's first stances: about a period); longer would lag the
    profile's steps and 0.3 s ramps. A 12 s episode holds 47 decisions.

    ## Action Space
    `Discrete(1 + G)`, G = len(``gaits``) (6 by default: `Discrete(7)`): 0 keeps the running
    gait; 1 + i switches to gait i of ``gaits`` (walk, trot, pace, bound, gallop, pronk). A
    switch to the gait already running is a keep. With ``choose_phase=True``:
    `MultiDiscrete([1 + G, K])`, K = ``transition.grid_size`` (10): the gait action and the
    entry phase k / K of the target's cycle (ignored on a keep). An invalid action raises a
    `ValueError` naming it and the space.

    ## Observation Space
    A `Box(float32)` of 18 + 2 G entries (30 by default; the `Blind` variant leaves out the
    last G: 24), clipped to the bounds, in this order:

    | Index           | Observation                                              | Unit       | Bounds    |
    |-----------------|----------------------------------------------------------|------------|-----------|
    | 0               | trunk height above the floor                             | m          | [-2, 2]   |
    | 1, 2            | trunk roll, pitch                                        | rad        | [-pi, pi] |
    | 3 - 5           | trunk linear velocity, trunk frame (x fwd, y left, z up) | m/s        | [-20, 20] |
    | 6 - 8           | trunk angular velocity, trunk frame                      | rad/s      | [-50, 50] |
    | 9 - 11          | command: forward, lateral speed, yaw rate                | m/s, rad/s | [-10, 10] |
    | 12 .. 11+G      | current gait, one-hot over ``gaits``                     |            | [0, 1]    |
    | 12+G, 13+G      | sin, cos of 2 pi x the current gait's phase              |            | [-1, 1]   |
    | 14+G .. 17+G    | foot contacts in MuJoCo, FR FL HR HL                     |            | {0, 1}    |
    | 18+G .. 17+2G   | each gait's predicted cost, normalized                   |            | [0, 1]    |

    Entries 0 - 11 and the phase and contacts are the GaitTransition env's. The predicted
    cost of gait i (:mod:`gait_env.envs.choice.choice_costs`) is, for a gait other than the one
    running, eq. 16's value: the least, over its K entry phases, of the optimal value of the
    MPC's QP (eq. 14) over the evaluation horizon (one period) from the measured state with
    that switch's contact plan; for the running gait, the same QP with the running
    schedule's own contact plan, unswitched: the predicted cost of keeping it. Normalized
    over the G gaits as the GaitTransition env normalizes its candidates, (c_i - min c) /
    (max c - min c + 1e-9): 0 marks the gait of least predicted cost, 1 the worst; a failed
    evaluation counts as 1. The raw costs are in `info`.

    ## Rewards
    The reward of a step is minus the cost realized in MuJoCo over its interval, summed
    over its MPC steps (every 0.026 s):

    - *reward_tracking* = - ``reward.tracking_weight`` sum_k (x_k - x_ref,k)^T Q (x_k - x_ref,k),
      as in the GaitTransition env (the measured state against the command's reference, Q
      the MPC's);
    - *reward_energy* = - ``reward.energy_weight`` x E, E the energy over the interval, J:
      ``mechanical`` (default) the positive joint work sum max(tau qdot, 0) dt, the envs'
      ``energy_j``; ``electrical`` that plus the motors' Joule losses
      (:func:`gait_env.sim.motors.joule_power_w` of the applied torques, the convention
      of ``gait-env cot``);
    - *reward_fall* = - (``reward.fall_penalty`` + ``reward.fall_penalty_per_s`` x the time left
      in the command profile) if the robot fell in the interval, else 0, as in the
      GaitTransition env.

    `reward = reward_tracking + reward_energy + reward_fall`, and each term is in `info`.
    The force term of the GaitTransition reward is left out: the energy term charges effort.

    **The energy weight** (:data:`gait_env.envs.choice.gait_choice_config.DEFAULT_ENERGY_WEIGHT`):
    0.027 per J mechanical, 0.013 per J electrical, chosen so that the two terms have equal
    means over an episode of the default profiles under the GaitTransition speed schedule
    (``baselines/selection/choice_selectors.py``'s ``speed``). Measured on 8 training-split episodes
    (seeds 105000000-105000007, the split's collection seeds), 12 s each, none fell: per
    episode the tracking cost was 33.3 +- 11.3 (mean +- sd), the energy 1220 +- 307 J
    mechanical and 2478 +- 488 J electrical; the ratios of the means, 0.0273 and 0.0134 per
    J, rounded to two figures (``python -m baselines.analysis.choice_reward_weight --episodes 8`` repeats
    the measurement). The reward rate of running on is then about 5.5 a second, well below
    ``fall_penalty_per_s`` (40), so an early fall never pays.

    ## Starting State
    The home pose with the leg angles perturbed uniformly by +- ``init_joint_noise_rad``, at
    rest, in ``start_gait`` (trot) at a random phase; a command profile drawn from the env's
    seeded generator. The first decision is at t = 0: `reset` simulates nothing.

    ## Episode End
    - *Termination*: the robot falls (as in the GaitTransition env: tilt over 60 degrees, the
      trunk below 0.12 m, or a part other than a foot on the ground).
    - *Truncation*: the command profile ends (``episode.duration_s``, 12 s), or the
      `TimeLimit` of the registration (64 decisions).

    ## Info
    From `step`: ``reward_tracking``, ``reward_energy``, ``reward_fall``; ``cost_tracking``,
    ``cost_force`` (unweighted sums; the force cost is not in the reward), ``energy_j``
    (positive joint work, as the other envs report it), ``joule_j`` (the motors' Joule
    losses), ``electrical_energy_j`` (their sum), ``interval_s``, ``mpc_steps``,
    ``distance_m``, ``cost_of_transport`` (mechanical), ``mpc_failures``, ``mpc_solves``;
    ``chosen_action``, ``chosen_gait``, ``switched`` (False on a keep), ``switched_from``,
    ``switched_to``, ``chosen_phase`` (the entry phase; the running phase on a keep),
    ``chosen_predicted_cost`` (inf if not evaluated or failed), ``candidate_failures`` (of
    the switch taken); ``fell``, ``fall_reason``, ``profile_end``; and, from `step` and
    `reset`, the decision the observation shows: ``time_s``, ``decision`` (False at the end),
    ``current_gait``, ``target_gait`` (= current: no gait is asked for), ``current_phase``,
    ``candidate_costs`` ((1 + G,) the predicted cost of each gait action: entry 0 keeps, and
    equals entry 1 + current; inf where failed; absent in the `Blind` variant),
    ``entry_phases`` ((G,) eq. 16's phase of each gait; -1 for the running one and where not
    scored: nan-free, so that two infos compare equal). With
    ``record_timing``: ``mpc_ms_median``, ``candidate_eval_ms``, ``step_wall_ms``.

    ## Arguments
    `gymnasium.make("GaitChoice-v1", config=..., choose_phase=..., ...)`: ``config`` is a
    :class:`~gait_env.envs.choice.gait_choice_config.GaitChoiceConfig` or the path of a YAML file of
    its fields; each keyword below overrides one setting (None keeps it):

    | Keyword             | GaitChoiceConfig field         | Type                          |
    |---------------------|--------------------------------|-------------------------------|
    | `choose_phase`      | `choose_phase`                 | bool                          |
    | `observe_costs`     | `observe_costs`                | bool                          |
    | `energy_measure`    | `reward.energy_measure`        | "mechanical" or "electrical"  |
    | `energy_weight`     | `reward.energy_weight`         | float, 1/J                    |
    | `episode_s`         | `episode.duration_s`           | float                         |
    | `decision_period_s` | `decision_period_s`            | float (whole MPC steps)       |
    | `record_timing`     | `record_timing`                | bool                          |
    | `render_mode`       | (not a setting)                | "rgb_array", "human"          |

    ## Rendering and Threads
    As the GaitTransition env (:class:`~gait_env.envs.gait_transition.GaitTransitionEnv`).

    ## Version History
    The GaitTransition envs' policy: an env id is a promise that a seeded episode stays the
    same (its profile, start, simulation, predicted costs, observations and rewards, to 1e-9);
    any change that alters one bumps the version. ``tests/test_gait_choice_golden.py`` pins
    seeded episodes of both ids and fails, saying so, when one changes.

    * v1: the first version (the controller of GaitTransition-v1). Frozen: its golden
      episodes are pinned.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(
        self,
        config: GaitChoiceConfig | str | os.PathLike[str] | None = None,
        *,
        choose_phase: bool | None = None,
        observe_costs: bool | None = None,
        energy_measure: str | None = None,
        energy_weight: float | None = None,
        episode_s: float | None = None,
        decision_period_s: float | None = None,
        record_timing: bool | None = None,
        render_mode: str | None = None,
    ) -> None:
        overrides = {
            "choose_phase": choose_phase,
            "observe_costs": observe_costs,
            "energy_measure": energy_measure,
            "energy_weight": energy_weight,
            "episode_s": episode_s,
            "decision_period_s": decision_period_s,
            "record_timing": record_timing,
        }
        EzPickle.__init__(self, config, render_mode=render_mode, **overrides)
        if config is None or isinstance(config, (str, os.PathLike)):
            config = load_choice_config(None if config is None else Path(config))
        elif not isinstance(config, GaitChoiceConfig):
            raise ConfigError(
                f"config must be a GaitChoiceConfig or a YAML path, got {type(config).__name__}"
            )
        config = apply_overrides(config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported; choose one of {self.metadata['render_modes']}"
            )
        if render_mode == "human" and not has_display():
            raise RuntimeError("render_mode='human' needs a display; use render_mode='rgb_array' headless")
        self.config = config
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": config.render.fps}
        self.gaits: tuple[Gait, ...] = tuple(get_gait(name) for name in config.gaits)
        self.num_gaits = len(self.gaits)
        self.num_candidates = config.num_candidates
        self._bands = config.bands()
        self._sim = ChoiceSimulator(config, self.gaits)
        self._mass_g = self.robot.total_mass() * GRAVITY_M_S2
        self.observation_space = observation_space(self.num_gaits, config.observe_costs)
        self.action_space = action_space(self.num_gaits, self.num_candidates, config.choose_phase)
        self._episode_over = True
        self._frame_callback: Callable[[GaitChoiceEnv], None] | None = None
        self._renderer = EnvRenderer(config.render)
        rescan_thread_pools()
        self._hook_frames()

    # ---- the Gymnasium API -----------------------------------------------------------------
    @one_blas_thread
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Draw a command profile and start the robot; the first decision is at t = 0.

        The env takes no reset ``options``; any key raises ``ValueError`` naming it.
        """
        self._start_episode(seed, options, "GaitChoiceEnv")
        return self._observation(), self._decision_info()

    @one_blas_thread
    def step(self, action: Any):
        """Keep the gait or switch (at eq. 16's phase, or the chosen one) and simulate one interval."""
        if self.profile is None or self._episode_over:
            raise RuntimeError("the episode is over (or was never started): call reset() first")
        gait_action, phase_index = check_action(
            action, self.num_gaits, self.num_candidates, self.config.choose_phase
        )
        start = time.perf_counter()
        point = self._sim.pending
        current = point.current
        gait_index = current if gait_action == KEEP else gait_action - 1
        applied = self._sim.apply(gait_index, phase_index)
        interval = self._sim.simulate()
        reward, terms = self._reward(interval)
        terminated = interval.fell
        truncated = interval.profile_end and not terminated
        self._episode_over = terminated or truncated
        info: dict[str, Any] = dict(terms)
        info.update(self._interval_info(interval))
        info.update(
            chosen_action=gait_action,
            chosen_gait=self.gaits[gait_index].name,
            switched=applied.switched,
            switched_from=self.gaits[current].name,
            switched_to=self.gaits[gait_index].name,
            chosen_phase=applied.phase,
            chosen_predicted_cost=applied.predicted_cost,
            candidate_failures=applied.candidate_failures,
        )
        info.update(self._decision_info())
        self._add_timing(info, interval.mpc_ms, start)
        return self._observation(), reward, terminated, truncated, info

    # ---- the decision, for selectors ---------------------------------------------------------
    @property
    def decision_pending(self) -> bool:
        """Whether a decision is pending (False at the episode's end)."""
        return self._sim.pending is not None and not self._episode_over

    @property
    def current_gait_index(self) -> int:
        """Index in ``gaits`` of the gait running."""
        return self._sim.current_index

    def gait_action(self, gait_index: int) -> int:
        """The gait action that runs gait ``gait_index`` from now (0, keep, if it runs)."""
        return KEEP if gait_index == self.current_gait_index else 1 + gait_index

    @one_blas_thread
    def gait_costs(self) -> np.ndarray:
        """(G,) each gait's predicted cost at the pending decision (the keep cost for the one
        running; inf where failed); scored now where the env has not (the ``Blind`` variant);
        all inf at the end."""
        if not self.decision_pending:
            return np.full(self.num_gaits, np.inf)
        self._sim.evaluate()
        return self._sim.pending.costs()

    @one_blas_thread
    def entry_phase_index(self, gait_index: int) -> int:
        """Eq. 16's entry phase (grid index) of gait ``gait_index`` at the pending decision
        (scored now if need be; 0 for the running gait, or if every candidate failed)."""
        if not self.decision_pending or gait_index == self.current_gait_index:
            return 0
        self._sim.evaluate(gait_index)
        return max(self._sim.pending.options[gait_index].best, 0)

    def snapshot(self) -> ChoiceSnapshot:
        """A copy of the whole simulation state (MuJoCo data, controller, counters, decision)."""
        return self._sim.snapshot()

    def restore(self, snap: ChoiceSnapshot) -> None:
        """Put the env back at ``snap`` (which stays usable for further restores)."""
        self._sim.restore(snap)

    @one_blas_thread
    def rollout_cost(self, action: Any, window_s: float | None = None) -> float:
        """Realized cost (minus the reward) of ``action`` at the pending decision, tried in a copy:
        the chosen gait run for ``window_s`` of simulated time (None: to a fall or the profile's
        end), no decision on the way, a fall charged as the reward charges it; then the env is
        restored exactly. The oracle selector calls this for every gait."""
        if not self.decision_pending:
            return 0.0
        gait_action, phase_index = check_action(
            action, self.num_gaits, self.num_candidates, self.config.choose_phase
        )
        gait_index = self.current_gait_index if gait_action == KEEP else gait_action - 1
        interval, time_left_s = self._sim.rollout(gait_index, phase_index, window_s)
        reward, _ = reward_terms(interval, self.config.reward, time_left_s)
        return -reward

    # ---- observation, reward, info ---------------------------------------------------------
    def _observation(self) -> np.ndarray:
        point = self._sim.pending
        costs = point.costs() if self.config.observe_costs and point is not None else None
        return observe(
            self.observation_space,
            self.robot,
            self.controller.scheduler,
            self.command_now(),
            self._sim.current_index,
            self.num_gaits,
            costs,
        )

    def _reward(self, interval: ChoiceInterval) -> tuple[float, dict[str, float]]:
        return reward_terms(interval, self.config.reward, self._sim.time_left_s())

    def _interval_info(self, interval: ChoiceInterval) -> dict[str, Any]:
        info = interval_info(interval, self.config.controller.mpc.dt_s, self._mass_g)
        info["joule_j"] = interval.joule_j
        info["electrical_energy_j"] = interval.energy_j + interval.joule_j
        return info

    def _decision_info(self) -> dict[str, Any]:
        point = self._sim.pending
        scheduler = self.controller.scheduler
        info: dict[str, Any] = {
            "time_s": self.robot.time,
            "decision": point is not None,
            "current_gait": scheduler.gait.name,
            "target_gait": scheduler.gait.name,
            "current_phase": scheduler.phase,
        }
        if point is None:
            return info
        if self.config.observe_costs:
            costs = point.costs()
            info["candidate_costs"] = np.concatenate([[costs[point.current]], costs])
            if self.config.record_timing:
                info["candidate_eval_ms"] = point.eval_ms
        info["entry_phases"] = np.array(
            [
                -1.0 if i == point.current or o.best < 0 else float(o.phases[o.best])
                for i, o in enumerate(point.options)
            ]
        )
        return info
