"""PPO whose rollouts are collected without lockstep: each worker process steps its own envs.

A decision simulates 0.05 to 2.9 s (and an episode's end adds a reset), so a synchronous vec env
(``SubprocVecEnv``) waits for its slowest env at every step. Here:

- :class:`AsyncRolloutCollector` (a ``VecEnv`` for SB3's wrappers and bookkeeping, but it does not
  step in lockstep) holds W worker processes, each owning a contiguous group of the n_envs envs.
  At the start of a rollout the main process sends every worker the policy's parameters and the
  observation statistics; each worker then steps its own envs ``n_steps`` times on its own
  copy of the policy (sampling actions, values and log-probs itself), and returns the arrays of
  a :class:`Rollout`. Nobody waits for anybody until the rollout's end.
- :class:`AsyncPPO` (a ``PPO``) fills the ``RolloutBuffer`` from those arrays in time order and
  replays, per virtual vec step, what ``VecNormalize`` and SB3's ``collect_rollouts`` would have
  done: the observation statistics updated with the step's raw observations, the rewards
  normalized by the running discounted return, the value of the terminal observation added to
  a truncated episode's last reward, ``num_timesteps``, ``ep_info_buffer`` and one
  ``callback.on_step()`` (so checkpoints, the progress bar and the validation callback work).

The one difference from lockstep collection: the observation statistics the workers normalize
with are FROZEN for the duration of one rollout (those of the rollout's start); the main process
updates them afterwards with every raw observation, in time order, exactly as ``VecNormalize``
would have. Reward normalization is exact (it runs in the main process, step by step).

Env i gets ``seed + i`` at the first reset after ``seed(seed)`` (as SB3's vec envs), and later
resets continue the env's own generator. A worker's action sampling is seeded from its envs'
seeds, so a run is deterministic for a given seed, W and the split of the envs.

The model saves as a plain ``PPO`` (``PPO.load`` reads its zip) and ``get_vec_normalize_env()``
returns the ``VecNormalize`` wrapping the collector.
"""

from __future__ import annotations

import multiprocessing as mp
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper

from baselines.rl.throughput import available_cores

# ---- what travels between the processes -------------------------------------------------------


@dataclass(frozen=True)
class ObsStats:
    """Frozen observation statistics of ``VecNormalize`` (``obs_rms`` and its settings).

    Attributes:
        mean: running mean, the observation's shape, float64.
        var: running variance, the observation's shape, float64.
        clip: normalized observations are clipped to +- this.
        epsilon: added to ``var`` before the square root.
    """

    mean: np.ndarray
    var: np.ndarray
    clip: float
    epsilon: float

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """(..., *obs_shape) raw -> normalized float32: ``VecNormalize._normalize_obs``'s formula."""
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip, self.clip).astype(
            np.float32
        )


def obs_stats(norm: VecNormalize | None) -> ObsStats | None:
    """A copy of ``norm``'s observation statistics (None: the observations are not normalized)."""
    if norm is None or not norm.norm_obs:
        return None
    return ObsStats(
        norm.obs_rms.mean.copy(), norm.obs_rms.var.copy(), float(norm.clip_obs), float(norm.epsilon)
    )


@dataclass
class Episode:
    """A completed episode: the step ``t`` of the rollout and env ``env`` where it ended, its
    return (sum of raw rewards), its length (decisions) and the wall clock (``time.time()``, s)."""

    t: int
    env: int
    ret: float
    length: int
    wall: float


@dataclass
class Rollout:
    """One rollout of n_envs envs, n_steps each: arrays (n_steps, n_envs, ...) in time order.

    Attributes:
        obs: observations the policy acted on, normalized with the rollout's frozen statistics,
            (T, N, *obs_shape).
        next_raw_obs: the raw observation each step returned (after an episode's end: the reset's
            observation, as a vec env returns it), (T, N, *obs_shape); they update the statistics.
        actions: sampled actions, (T, N, *action_shape).
        rewards: raw rewards, (T, N) float64.
        episode_starts: the observation at t is an episode's first, (T, N) bool.
        values: V(obs), (T, N) float32.
        log_probs: log pi(action | obs), (T, N) float32.
        dones: the step ended an episode (terminated or truncated), (T, N) bool.
        truncated: the episode was truncated, not terminated (TimeLimit.truncated), (T, N) bool.
        terminal_values: V(normalized terminal observation) where truncated, else 0, (T, N) float32.
        episodes: the completed episodes (env indices of this rollout's env axis).
        last_raw_obs: the raw observation after the last step, (N, *obs_shape).
        last_episode_starts: it is an episode's first, (N,) bool.
    """

    obs: np.ndarray
    next_raw_obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    episode_starts: np.ndarray
    values: np.ndarray
    log_probs: np.ndarray
    dones: np.ndarray
    truncated: np.ndarray
    terminal_values: np.ndarray
    episodes: list[Episode] = field(default_factory=list)
    last_raw_obs: np.ndarray | None = None
    last_episode_starts: np.ndarray | None = None

    ENV_AXIS_ARRAYS = (
        "obs",
        "next_raw_obs",
        "actions",
        "rewards",
        "episode_starts",
        "values",
        "log_probs",
        "dones",
        "truncated",
        "terminal_values",
    )

    @classmethod
    def concat(cls, parts: Sequence[Rollout]) -> Rollout:
        """The rollouts of consecutive env groups side by side (env axis in group order)."""
        arrays = {
            name: np.concatenate([getattr(p, name) for p in parts], axis=1) for name in cls.ENV_AXIS_ARRAYS
        }
        episodes, offset = [], 0
        for part in parts:
            episodes += [Episode(e.t, e.env + offset, e.ret, e.length, e.wall) for e in part.episodes]
            offset += part.dones.shape[1]
        return cls(
            **arrays,
            episodes=episodes,
            last_raw_obs=np.concatenate([p.last_raw_obs for p in parts], axis=0),
            last_episode_starts=np.concatenate([p.last_episode_starts for p in parts], axis=0),
        )


# ---- the worker side ---------------------------------------------------------------------------


def env_actions(policy: ActorCriticPolicy, actions: np.ndarray, space: spaces.Space) -> np.ndarray:
    """The sampled actions as the env takes them (SB3's ``collect_rollouts``: Box actions clipped
    or unscaled; others unchanged)."""
    if isinstance(space, spaces.Box):
        if policy.squash_output:
            return policy.unscale_action(actions)
        return np.clip(actions, space.low, space.high)
    return actions


class EnvGroup:
    """The envs of one worker and their running state (last observation, episode counters).

    Args:
        envs: gymnasium envs, stepped one after the other.
    """

    def __init__(self, envs: list[Any]) -> None:
        self.envs = envs
        self.obs: np.ndarray | None = None  # (E, *obs_shape) raw
        self.starts = np.ones(len(envs), dtype=bool)
        self.ep_ret = np.zeros(len(envs))
        self.ep_len = np.zeros(len(envs), dtype=np.int64)

    def reset(self, seeds: list[int | None], options: list[dict]) -> np.ndarray:
        """Reset every env (env e with ``seeds[e]``); the raw observations (E, *obs_shape).

        A worker's action sampling is seeded from its envs' seeds (when they are all given)."""
        if all(s is not None for s in seeds):
            th.manual_seed(int(np.random.SeedSequence([int(s) for s in seeds]).generate_state(1)[0]))
        obs = [
            env.reset(seed=s, **({"options": o} if o else {}))[0]
            for env, s, o in zip(self.envs, seeds, options, strict=True)
        ]
        self.obs = np.stack(obs)
        self.starts[:] = True
        self.ep_ret[:] = 0.0
        self.ep_len[:] = 0
        return self.obs

    def rollout(self, policy: ActorCriticPolicy, stats: ObsStats | None, n_steps: int) -> Rollout:
        """Step every env ``n_steps`` times under ``policy`` (observations normalized by ``stats``)."""
        assert self.obs is not None, "reset() before the first rollout"
        n_envs = len(self.envs)
        space = self.envs[0].action_space

        def normalize(obs: np.ndarray) -> np.ndarray:
            return obs if stats is None else stats.normalize(obs)

        first = normalize(self.obs)
        out = Rollout(
            obs=np.zeros((n_steps, *first.shape), dtype=first.dtype),
            next_raw_obs=np.zeros((n_steps, *self.obs.shape), dtype=self.obs.dtype),
            actions=np.zeros((n_steps, n_envs, *space.shape), dtype=space.dtype),
            rewards=np.zeros((n_steps, n_envs)),
            episode_starts=np.zeros((n_steps, n_envs), dtype=bool),
            values=np.zeros((n_steps, n_envs), dtype=np.float32),
            log_probs=np.zeros((n_steps, n_envs), dtype=np.float32),
            dones=np.zeros((n_steps, n_envs), dtype=bool),
            truncated=np.zeros((n_steps, n_envs), dtype=bool),
            terminal_values=np.zeros((n_steps, n_envs), dtype=np.float32),
        )
        for t in range(n_steps):
            obs = normalize(self.obs)
            with th.no_grad():
                actions, values, log_probs = policy(obs_as_tensor(obs, policy.device))
            actions = actions.cpu().numpy()
            out.obs[t], out.actions[t], out.episode_starts[t] = obs, actions, self.starts
            out.values[t], out.log_probs[t] = values.flatten().numpy(), log_probs.numpy()
            terminal = self._step_envs(t, env_actions(policy, actions, space), out)
            if terminal:
                # Truncated episodes: SB3 bootstraps their last reward with V(terminal obs).
                idx = list(terminal)
                with th.no_grad():
                    terminal_obs = normalize(np.stack(list(terminal.values())))
                    tv = policy.predict_values(obs_as_tensor(terminal_obs, policy.device))
                out.terminal_values[t, idx] = tv.flatten().numpy()
            self.obs, self.starts = out.next_raw_obs[t].copy(), out.dones[t].copy()
        out.last_raw_obs, out.last_episode_starts = self.obs.copy(), self.starts.copy()
        return out

    def _step_envs(self, t: int, actions: np.ndarray, out: Rollout) -> dict[int, np.ndarray]:
        """Step each env once, auto-resetting at an episode's end (as SB3's vec envs); fills row t
        of ``out``; returns the raw terminal observations of the truncated episodes by env."""
        terminal: dict[int, np.ndarray] = {}
        for e, env in enumerate(self.envs):
            obs, reward, terminated, truncated, _ = env.step(actions[e])
            self.ep_ret[e] += reward
            self.ep_len[e] += 1
            done = terminated or truncated
            out.rewards[t, e], out.dones[t, e] = reward, done
            if done:
                out.truncated[t, e] = truncated and not terminated
                if out.truncated[t, e]:
                    terminal[e] = obs
                out.episodes.append(Episode(t, e, float(self.ep_ret[e]), int(self.ep_len[e]), time.time()))
                self.ep_ret[e], self.ep_len[e] = 0.0, 0
                obs, _ = env.reset()
            out.next_raw_obs[t, e] = obs
        return terminal

    def close(self) -> None:
        for env in self.envs:
            env.close()


class _WorkerState:
    """What a worker holds: its envs and its copy of the policy (built on the first rollout)."""

    def __init__(self, group: EnvGroup) -> None:
        self.group = group
        self.policy: ActorCriticPolicy | None = None

    def rollout(self, spec: Any, params: dict[str, np.ndarray], stats: ObsStats | None, n_steps: int) -> Any:
        """The policy (re)built if ``spec`` (class, constructor kwargs) is given, ``params`` loaded,
        then :meth:`EnvGroup.rollout`."""
        if spec is not None:
            policy_class, kwargs = spec
            # The weights come from the main process: no initialization needed.
            self.policy = policy_class(**{**kwargs, "ortho_init": False})
            self.policy.set_training_mode(False)
        assert self.policy is not None, "the first rollout brings the policy's constructor"
        self.policy.load_state_dict({k: th.as_tensor(v) for k, v in params.items()})
        return self.group.rollout(self.policy, stats, n_steps)

    def handle(self, cmd: str, data: Any) -> Any:
        """The answer to one command of the main process."""
        envs = self.group.envs
        if cmd == "rollout":
            return self.rollout(*data)
        if cmd == "reset":
            return self.group.reset(*data)
        if cmd == "get_spaces":
            return envs[0].observation_space, envs[0].action_space
        if cmd == "get_attr":
            name, local = data
            return [envs[i].get_wrapper_attr(name) for i in local]
        if cmd == "set_attr":
            name, value, local = data
            return [setattr(envs[i], name, value) for i in local]
        if cmd == "env_method":
            name, args, kwargs, local = data
            return [envs[i].get_wrapper_attr(name)(*args, **kwargs) for i in local]
        if cmd == "is_wrapped":
            from stable_baselines3.common.env_util import is_wrapped

            wrapper, local = data
            return [is_wrapped(envs[i], wrapper) for i in local]
        raise ValueError(f"unknown command {cmd!r}")


def _worker(remote: Any, parent_remote: Any, env_fns: CloudpickleWrapper) -> None:
    """A worker process: builds its envs, then answers commands until "close". A failure is sent
    back as ("error", traceback) (the main process raises it)."""
    from threadpoolctl import threadpool_limits

    parent_remote.close()
    # One thread each: the workers share the machine's cores with each other.
    th.set_num_threads(1)
    threadpool_limits(1)
    try:
        state = _WorkerState(EnvGroup([fn() for fn in env_fns.var]))
    except Exception:
        remote.send(("error", traceback.format_exc()))  # the answer to the first command
        remote.close()
        return
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "close":
                state.group.close()
                remote.send(("ok", None))
                break
            try:
                remote.send(("ok", state.handle(cmd, data)))
            except Exception:
                remote.send(("error", traceback.format_exc()))
    except (KeyboardInterrupt, EOFError):  # Ctrl-C, or the main process went away
        pass
    remote.close()


# ---- the main process side ---------------------------------------------------------------------


def split_envs(n_envs: int, n_workers: int) -> list[list[int]]:
    """Contiguous groups of env indices, one per worker, sizes differing by at most one."""
    return [list(map(int, g)) for g in np.array_split(np.arange(n_envs), n_workers)]


class AsyncRolloutCollector(VecEnv):
    """n_envs envs in W worker processes, each worker stepping its own group a whole rollout at a
    time (see the module docstring). A ``VecEnv`` for SB3's wrappers (``VecNormalize``) and for
    seeding, reset and attribute access; ``step`` is not supported (use :class:`AsyncPPO`).

    Like :class:`baselines.rl.throughput.VecStepTimer` it counts ``step_s`` (wall seconds inside
    :meth:`collect`: the workers stepping, plus pickling and pipes) and ``decisions``.

    Args:
        env_fns: one factory per env (called in the workers).
        n_workers: worker processes (None: one per available core; at most one per env).
        start_method: multiprocessing start method (None: forkserver where there is one, else spawn,
            as ``SubprocVecEnv``).
    """

    def __init__(
        self, env_fns: list[Callable[[], Any]], n_workers: int | None = None, start_method: str | None = None
    ) -> None:
        n_workers = min(len(env_fns), n_workers or available_cores())
        self.groups = split_envs(len(env_fns), n_workers)
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(start_method)
        self.remotes, self.processes = [], []
        for group in self.groups:
            remote, child = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = ctx.Process(target=_worker, args=(child, remote, fns), daemon=True)
            process.start()
            child.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.closed = False
        self._policy_id: int | None = None
        self._policy_sent = [False] * n_workers
        observation_space, action_space = self._call(0, "get_spaces", None)
        super().__init__(len(env_fns), observation_space, action_space)
        self.step_s = 0.0
        self.decisions = 0
        self.t_start = time.time()

    @property
    def n_workers(self) -> int:
        return len(self.groups)

    # -- talking to the workers ----------------------------------------------------------------
    def _call(self, worker: int, cmd: str, data: Any) -> Any:
        self.remotes[worker].send((cmd, data))
        return self._receive(worker)

    def _receive(self, worker: int) -> Any:
        status, result = self.remotes[worker].recv()
        if status == "error":
            raise RuntimeError(f"async rollout worker {worker} failed:\n{result}")
        return result

    def _broadcast(self, make_data: Callable[[int, list[int]], Any], cmd: str) -> list[Any]:
        """Send ``cmd`` to every worker (``make_data(worker, its env indices)``), then gather."""
        for w, group in enumerate(self.groups):
            self.remotes[w].send((cmd, make_data(w, group)))
        return [self._receive(w) for w in range(self.n_workers)]

    def _by_worker(self, indices: Any) -> dict[int, list[tuple[int, int]]]:
        """Global env indices -> {worker: [(position in the answer, local index)]}."""
        where: dict[int, list[tuple[int, int]]] = {}
        for pos, i in enumerate(self._get_indices(indices)):
            w = next(w for w, g in enumerate(self.groups) if i in g)
            where.setdefault(w, []).append((pos, self.groups[w].index(i)))
        return where

    def _per_env(self, cmd: str, make_data: Callable[[list[int]], Any], indices: Any) -> list[Any]:
        """An answer per env of ``indices`` (in their order) from the workers holding them."""
        where = self._by_worker(indices)
        answers: list[Any] = [None] * sum(len(v) for v in where.values())
        for w, items in where.items():
            values = self._call(w, cmd, make_data([j for _, j in items]))
            for (pos, _), value in zip(items, values, strict=True):
                answers[pos] = value
        return answers

    # -- the rollout ---------------------------------------------------------------------------
    def collect(self, policy: ActorCriticPolicy, stats: ObsStats | None, n_steps: int) -> Rollout:
        """Every worker steps its envs ``n_steps`` times under a copy of ``policy``; the rollout of
        all envs, (n_steps, n_envs, ...)."""
        params = {k: v.detach().cpu().numpy() for k, v in policy.state_dict().items()}
        spec = (type(policy), policy._get_constructor_parameters())
        if id(policy) != self._policy_id:  # another policy: every worker builds its copy anew
            self._policy_id, self._policy_sent = id(policy), [False] * self.n_workers
        start = time.perf_counter()

        def data(w: int, _group: list[int]) -> Any:
            first = not self._policy_sent[w]
            self._policy_sent[w] = True
            return (spec if first else None, params, stats, n_steps)

        rollout = Rollout.concat(self._broadcast(data, "rollout"))
        self.step_s += time.perf_counter() - start
        self.decisions += n_steps * self.num_envs
        return rollout

    # -- VecEnv ----------------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Reset every env (with the seeds of :meth:`seed`, once); raw observations (n_envs, ...)."""
        seeds, options = self._seeds, self._options
        parts = self._broadcast(lambda _w, g: ([seeds[i] for i in g], [options[i] for i in g]), "reset")
        self._reset_seeds()
        self._reset_options()
        return np.concatenate(parts, axis=0)

    def step_async(self, actions: np.ndarray) -> None:
        raise NotImplementedError("AsyncRolloutCollector collects whole rollouts: train with AsyncPPO")

    def step_wait(self) -> Any:
        raise NotImplementedError("AsyncRolloutCollector collects whole rollouts: train with AsyncPPO")

    def close(self) -> None:
        if self.closed:
            return
        alive = []
        for remote in self.remotes:
            try:
                remote.send(("close", None))
                alive.append(remote)
            except OSError:  # a worker that is already gone
                pass
        for w, process in enumerate(self.processes):
            try:
                if self.remotes[w] in alive:
                    self._receive(w)
            except (EOFError, OSError, RuntimeError):
                pass
            process.join(timeout=10)
            if process.is_alive():
                process.terminate()
        self.closed = True

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return self._per_env("get_attr", lambda local: (attr_name, local), indices)

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        self._per_env("set_attr", lambda local: (attr_name, value, local), indices)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list:
        return self._per_env(
            "env_method", lambda local: (method_name, method_args, method_kwargs, local), indices
        )

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return self._per_env("is_wrapped", lambda local: (wrapper_class, local), indices)


def find_collector(env: VecEnv) -> AsyncRolloutCollector:
    """The :class:`AsyncRolloutCollector` under ``env``'s wrappers."""
    while not isinstance(env, AsyncRolloutCollector):
        if not hasattr(env, "venv"):
            raise TypeError("AsyncPPO needs an AsyncRolloutCollector (possibly under VecNormalize)")
        env = env.venv
    return env


def normalize_step_rewards(norm: VecNormalize, rewards: np.ndarray, dones: np.ndarray) -> np.ndarray:
    """One vec step of ``VecNormalize``'s reward scaling, in its order: the discounted return
    updated and its statistics (if training), the rewards scaled by its spread and clipped, the
    return reset where an episode ended. rewards, dones (n_envs,); the scaled rewards float32."""
    if norm.training:
        norm._update_reward(rewards)
    scaled = norm.normalize_reward(rewards)
    norm.returns[dones] = 0
    return scaled


class AsyncPPO(PPO):
    """PPO whose rollouts come from an :class:`AsyncRolloutCollector` (see the module docstring).

    The env passed to it is the collector or a ``VecNormalize`` around it. The observation
    statistics the workers normalize with are frozen during one rollout; the main process
    replays the updates afterwards, virtual vec step by virtual vec step.
    """

    def collect_rollouts(
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: RolloutBuffer, n_rollout_steps: int
    ) -> bool:
        """Collect ``n_rollout_steps`` per env asynchronously, then fill ``rollout_buffer`` in time
        order; False if a callback stopped training."""
        assert not self.use_sde, "AsyncPPO does not support gSDE"
        norm = self._vec_normalize_env
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        collector = find_collector(env)
        rollout = collector.collect(self.policy, obs_stats(norm), n_rollout_steps)
        episodes_at: dict[int, list[Episode]] = {}
        for ep in rollout.episodes:
            episodes_at.setdefault(ep.t, []).append(ep)
        for t in range(n_rollout_steps):
            dones = rollout.dones[t]
            rewards = self._step_rewards(norm, rollout, t)
            infos = self._step_infos(rollout, episodes_at.get(t, []), t, collector.t_start)
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            rollout_buffer.add(
                rollout.obs[t],
                rollout.actions[t],
                rewards,
                rollout.episode_starts[t],
                th.as_tensor(rollout.values[t]),
                th.as_tensor(rollout.log_probs[t]),
            )
        # The bootstrap value of the last observation, normalized with the updated statistics (as
        # a lockstep vec env would have returned it).
        new_obs = rollout.last_raw_obs if norm is None else norm.normalize_obs(rollout.last_raw_obs)
        self._last_obs, self._last_episode_starts = new_obs, rollout.last_episode_starts
        with th.no_grad():
            values = self.policy.predict_values(obs_as_tensor(new_obs, self.device))
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=rollout.last_episode_starts)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _step_rewards(self, norm: VecNormalize | None, rollout: Rollout, t: int) -> np.ndarray:
        """Virtual vec step t: the statistics updated (as ``VecNormalize.step_wait``) and the
        rewards to store (n_envs,) float32, truncations bootstrapped with gamma V(terminal obs)."""
        raw = rollout.rewards[t]
        if norm is None:
            rewards = raw.astype(np.float32)
        else:
            if norm.training and norm.norm_obs:
                norm.obs_rms.update(rollout.next_raw_obs[t])
            norm.old_obs, norm.old_reward = rollout.next_raw_obs[t], raw
            rewards = normalize_step_rewards(norm, raw, rollout.dones[t])
        truncated = rollout.truncated[t]
        rewards[truncated] += self.gamma * rollout.terminal_values[t, truncated]
        return rewards

    @staticmethod
    def _step_infos(rollout: Rollout, episodes: list[Episode], t: int, t_start: float) -> list[dict]:
        """Step t's infos as ``VecMonitor`` and SB3's vec envs give them (episode, truncation)."""
        infos: list[dict[str, Any]] = [{} for _ in range(rollout.dones.shape[1])]
        for e in np.flatnonzero(rollout.dones[t]):
            infos[e]["TimeLimit.truncated"] = bool(rollout.truncated[t, e])
        for ep in episodes:
            infos[ep.env]["episode"] = {"r": ep.ret, "l": ep.length, "t": round(ep.wall - t_start, 6)}
        return infos
