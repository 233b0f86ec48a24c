"""Hyperparameters of the learners, one section per env id in ``configs/<algo>.yaml``.

rl-baselines3-zoo style: ``configs/ppo.yaml`` holds :class:`PPOHyperparams`, ``configs/dqn.yaml``
:class:`DQNHyperparams`, each keyed by an env id of the package (GaitTransition or GaitChoice).
A key left out keeps its default; an unknown key or env id, or a value out of range, is a
ConfigError naming the key and the file.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path

from gait_env.config_loader import check_range, from_dict, packaged_config, read_yaml
from gait_env.errors import ConfigError

ALGOS: tuple[str, ...] = ("ppo", "dqn")
# How PPO collects its rollouts: "lockstep" (SB3's SubprocVecEnv, every env one step at a time)
# or "async" (baselines.rl.async_rollouts: each worker process steps its own envs a whole rollout).
COLLECTORS: tuple[str, ...] = ("lockstep", "async")


class Activation(str, enum.Enum):
    """Activation of the hidden layers."""

    TANH = "tanh"
    RELU = "relu"


@dataclass(frozen=True)
class PolicyKwargs:
    """``policy_kwargs`` of the SB3 ``MlpPolicy``.

    Attributes:
        net_arch: hidden layer sizes (PPO: the policy's and the value network's, each; DQN: the
            Q network's).
        activation: activation function of the hidden layers.
    """

    net_arch: tuple[int, ...] = (64, 64)
    activation: Activation = Activation.TANH

    def __post_init__(self) -> None:
        if not self.net_arch:
            raise ConfigError("net_arch needs at least one layer")
        for size in self.net_arch:
            check_range("net_arch", size, 1, 4096)


@dataclass(frozen=True)
class NormalizeConfig:
    """``VecNormalize`` of the training env (running mean and variance).

    Attributes:
        obs: normalize the observations.
        reward: scale the rewards by the running spread of the discounted return.
        clip_obs: normalized observations are clipped to +- this.
        clip_reward: scaled rewards are clipped to +- this.
    """

    obs: bool = True
    reward: bool = True
    clip_obs: float = 10.0
    clip_reward: float = 10.0

    def __post_init__(self) -> None:
        check_range("clip_obs", self.clip_obs, 0.1, 1e6)
        check_range("clip_reward", self.clip_reward, 0.1, 1e6)

    @property
    def enabled(self) -> bool:
        return self.obs or self.reward


@dataclass(frozen=True)
class PPOHyperparams:
    """PPO's hyperparameters of one env id (a section of ``configs/ppo.yaml``).

    Attributes:
        n_timesteps: training budget, env steps (= decisions) over all envs.
        n_envs: parallel training envs (processes if more than one); None: the default of
            :func:`baselines.rl.throughput.default_n_envs`.
        n_steps: steps per env between updates (the rollout is n_steps x n_envs).
        batch_size: minibatch size of the updates.
        n_epochs: passes over each rollout.
        learning_rate: Adam step size (constant).
        gamma: discount per decision.
        gae_lambda: GAE's lambda.
        ent_coef: weight of the entropy bonus.
        vf_coef: weight of the value loss.
        clip_range: PPO's clipping of the probability ratio.
        max_grad_norm: gradient clipping norm.
        policy_kwargs: the networks.
        normalize: observation and reward normalization.
        collector: how the rollouts are collected, one of :data:`COLLECTORS` ("lockstep": SB3's
            synchronous vec env; "async": :mod:`baselines.rl.async_rollouts`, one worker process per
            core stepping its own envs, observation statistics frozen during a rollout).
    """

    n_timesteps: int = 8192
    n_envs: int | None = None
    n_steps: int = 256
    batch_size: int = 64
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.9
    gae_lambda: float = 0.95
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    clip_range: float = 0.2
    max_grad_norm: float = 0.5
    policy_kwargs: PolicyKwargs = field(default_factory=PolicyKwargs)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    collector: str = "lockstep"

    def __post_init__(self) -> None:
        check_range("n_timesteps", self.n_timesteps, 1, 10**9)
        if self.n_envs is not None:
            check_range("n_envs", self.n_envs, 1, 64)
        if self.collector not in COLLECTORS:
            raise ConfigError(f"collector must be one of {', '.join(COLLECTORS)}, got {self.collector!r}")
        check_range("n_steps", self.n_steps, 2, 10**6)
        check_range("batch_size", self.batch_size, 2, 10**6)
        check_range("n_epochs", self.n_epochs, 1, 1000)
        check_range("learning_rate", self.learning_rate, 1e-8, 1.0)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_range("gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_range("ent_coef", self.ent_coef, 0.0, 10.0)
        check_range("vf_coef", self.vf_coef, 0.0, 10.0)
        check_range("clip_range", self.clip_range, 1e-4, 10.0)
        check_range("max_grad_norm", self.max_grad_norm, 1e-6, 1e6)
        if self.n_envs is not None and self.batch_size > self.n_steps * self.n_envs:
            raise ConfigError(
                f"batch_size = {self.batch_size} exceeds the rollout n_steps x n_envs = "
                f"{self.n_steps * self.n_envs}"
            )


@dataclass(frozen=True)
class DQNHyperparams:
    """DQN's hyperparameters of one env id (a section of ``configs/dqn.yaml``).

    Attributes:
        n_timesteps: training budget, env steps (= decisions) over all envs.
        n_envs: parallel training envs; None: :func:`baselines.rl.throughput.default_n_envs`.
        learning_rate: Adam step size (constant).
        buffer_size: replay buffer capacity, transitions.
        learning_starts: transitions collected before the first update.
        batch_size: minibatch size of an update.
        gamma: discount per decision.
        train_freq: vec-env steps between updates (each step brings n_envs transitions).
        gradient_steps: gradient steps per update.
        target_update_interval: env steps (over all envs) between target network copies.
        exploration_fraction: share of the budget over which epsilon falls to its final value.
        exploration_initial_eps: epsilon at the start.
        exploration_final_eps: epsilon after ``exploration_fraction`` of the budget.
        max_grad_norm: gradient clipping norm.
        policy_kwargs: the Q network.
        normalize: observation and reward normalization.
    """

    n_timesteps: int = 8192
    n_envs: int | None = None
    learning_rate: float = 5e-4
    buffer_size: int = 100_000
    learning_starts: int = 2000
    batch_size: int = 64
    gamma: float = 0.9
    train_freq: int = 1
    gradient_steps: int = 2
    target_update_interval: int = 1000
    exploration_fraction: float = 0.2
    exploration_initial_eps: float = 1.0
    exploration_final_eps: float = 0.02
    max_grad_norm: float = 10.0
    policy_kwargs: PolicyKwargs = field(default_factory=lambda: PolicyKwargs(activation=Activation.RELU))
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)

    def __post_init__(self) -> None:
        check_range("n_timesteps", self.n_timesteps, 1, 10**9)
        if self.n_envs is not None:
            check_range("n_envs", self.n_envs, 1, 64)
        check_range("learning_rate", self.learning_rate, 1e-8, 1.0)
        check_range("buffer_size", self.buffer_size, 1, 10**8)
        check_range("learning_starts", self.learning_starts, 0, 10**9)
        check_range("batch_size", self.batch_size, 1, 10**6)
        check_range("gamma", self.gamma, 0.0, 1.0)
        check_range("train_freq", self.train_freq, 1, 10**6)
        check_range("gradient_steps", self.gradient_steps, 1, 10**4)
        check_range("target_update_interval", self.target_update_interval, 1, 10**9)
        check_range("exploration_fraction", self.exploration_fraction, 0.0, 1.0)
        check_range("exploration_initial_eps", self.exploration_initial_eps, 0.0, 1.0)
        check_range("exploration_final_eps", self.exploration_final_eps, 0.0, 1.0)
        check_range("max_grad_norm", self.max_grad_norm, 1e-6, 1e6)


Hyperparams = PPOHyperparams | DQNHyperparams
HYPERPARAMS: dict[str, type] = {"ppo": PPOHyperparams, "dqn": DQNHyperparams}


def default_hyperparams_file(algo: str) -> Path:
    """``configs/<algo>.yaml`` (the packaged copy)."""
    return packaged_config(f"{algo}.yaml")


def load_hyperparams(env_id: str, path: str | Path | None = None, algo: str = "ppo") -> Hyperparams:
    """The section ``env_id`` of the YAML file ``path`` (default ``configs/<algo>.yaml``).

    Every top-level key must be an env id of the package; a missing section, an
    unknown key or a value out of range is a ConfigError naming the key and the file.
    """
    from gait_env.envs import ALL_ENV_IDS

    if algo not in HYPERPARAMS:
        raise ConfigError(f"unknown algorithm {algo!r}; known: {', '.join(ALGOS)}")
    path = Path(default_hyperparams_file(algo) if path is None else path)
    content = read_yaml(path)
    unknown = sorted(set(content) - set(ALL_ENV_IDS))
    if unknown:
        raise ConfigError(
            f"{path}: unknown env id{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"known: {', '.join(ALL_ENV_IDS)}"
        )
    if env_id not in content:
        raise ConfigError(f"{path}: no section for env id {env_id!r}")
    section = content[env_id] or {}
    if not isinstance(section, dict):
        raise ConfigError(f"{path}: {env_id}: expected a mapping of hyperparameters")
    try:
        return from_dict(HYPERPARAMS[algo], section)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {env_id}: {exc}") from None
