"""Train a PPO agent on a GaitTransition env with Stable-Baselines3 (readable top to bottom).

::

    gait-env train --algo ppo --env GaitTransition-v0 --timesteps 8192 --seed 0 --out runs/ppo_v0
    gait-env train --algo ppo --env GaitTransitionBlind-v0 --out runs/ppo_blind

One env step is one gait-transition decision, so ``timesteps`` counts decisions. The steps:

1. the hyperparameters of the env id from ``configs/ppo.yaml`` (rl-baselines3-zoo style: one
   section per env id; an unknown key is an error naming the key and the file), then the
   command line's overrides (timesteps, number of envs); the number of envs, unless the YAML
   or ``--n-envs`` gives one, is one per core (:func:`baselines.throughput.default_n_envs`);
2. a probe env checks the env id and the env settings before anything is written;
3. training envs (``SubprocVecEnv`` for more than one, else ``DummyVecEnv``), ``VecMonitor``,
   a step timer (:class:`baselines.throughput.VecStepTimer`, for the env's decisions per second),
   optionally ``VecNormalize`` (observations, rewards); an evaluation env of the same kind on
   held-out seeds (reseeded before every evaluation, so every evaluation meets the same episodes);
4. ``PPO("MlpPolicy")`` learns with a checkpoint callback, the evaluation callback and a
   progress bar; tensorboard logs go to ``OUT/tb``; after every rollout the log table shows
   ``time/decisions_per_s`` (the run's) and ``time/env_decisions_per_s`` (inside env steps);
5. the run directory ``OUT`` receives (each file written to a temporary name, then renamed)::

       OUT/model.zip             the final model (PPO.save)
       OUT/vecnormalize.pkl      the final normalization statistics (if normalize is on)
       OUT/best/best_model.zip   the best model of the evaluation callback ...
       OUT/best/vecnormalize.pkl ... with the statistics of that moment
       OUT/checkpoints/          periodic checkpoints (ppo_<steps>_steps.zip, with statistics)
       OUT/eval/evaluations.npz  the evaluation callback's log
       OUT/tb/                   tensorboard logs
       OUT/config.yaml           the resolved configuration (args, hyperparameters, env settings)
       OUT/summary.json          wall time, n_envs, decisions per second (run, env steps)

Seeding is deterministic for a given number of envs (env i is seeded seed + i): a run on a
machine with another core count trains on other episode streams unless ``--n-envs`` fixes it.

``gait-env evaluate --policies ppo:OUT`` loads ``OUT/model.zip`` with ``OUT/vecnormalize.pkl``;
``ppo:OUT/best`` loads the best model with its own statistics.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor, VecNormalize
from threadpoolctl import threadpool_limits

from baselines.throughput import DecisionRateCallback, VecStepTimer, available_cores, default_n_envs
from gait_env.config_loader import check_range, from_dict, packaged_config, read_yaml, to_dict, write_resolved
from gait_env.errors import ConfigError

DEFAULT_HYPERPARAMS_FILE = packaged_config("ppo.yaml")
MODEL_FILE = "model.zip"  # baselines.policies.PPO_MODEL_FILES
VECNORMALIZE_FILE = "vecnormalize.pkl"  # baselines.policies.VECNORMALIZE_FILE
BEST_DIR = "best"
BEST_MODEL_FILE = "best_model.zip"  # the name SB3's EvalCallback gives it
# Seeds of the evaluation callback's episodes: far from the training seeds (seed .. seed + n_envs - 1,
# whose generators then draw every later training episode) and from the evaluator's defaults.
EVAL_SEED_OFFSET = 1_000_000


class Activation(str, enum.Enum):
    """Activation of the policy and value networks."""

    TANH = "tanh"
    RELU = "relu"


@dataclass(frozen=True)
class PolicyKwargs:
    """``policy_kwargs`` of ``PPO("MlpPolicy")``.

    Attributes:
        net_arch: hidden layer sizes, shared shape for the policy and the value network.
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
    """The hyperparameters of one env id (a section of ``configs/ppo.yaml``).

    Attributes:
        n_timesteps: training budget, env steps (= decisions) over all envs.
        n_envs: parallel training envs (processes if more than one); None: one per core.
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

    def __post_init__(self) -> None:
        check_range("n_timesteps", self.n_timesteps, 1, 10**9)
        if self.n_envs is not None:
            check_range("n_envs", self.n_envs, 1, 64)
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


def load_hyperparams(env_id: str, path: str | Path | None = None) -> PPOHyperparams:
    """The section ``env_id`` of the YAML file ``path`` (default ``configs/ppo.yaml``).

    Every top-level key must be a registered GaitTransition env id; a missing section, an
    unknown key or a value out of range is a ConfigError naming the key and the file.
    """
    from gait_env.envs import ENV_IDS

    path = Path(DEFAULT_HYPERPARAMS_FILE if path is None else path)
    content = read_yaml(path)
    unknown = sorted(set(content) - set(ENV_IDS))
    if unknown:
        raise ConfigError(
            f"{path}: unknown env id{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))}; "
            f"known: {', '.join(ENV_IDS)}"
        )
    if env_id not in content:
        raise ConfigError(f"{path}: no section for env id {env_id!r}")
    section = content[env_id] or {}
    if not isinstance(section, dict):
        raise ConfigError(f"{path}: {env_id}: expected a mapping of hyperparameters")
    try:
        return from_dict(PPOHyperparams, section)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {env_id}: {exc}") from None


@dataclass(frozen=True)
class TrainArgs:
    """The arguments of a training run (``gait-env train``)."""

    out_dir: Path
    """the run directory: model, statistics, logs, resolved config."""
    env_id: str = "GaitTransition-v0"
    """the env to train on (a registered GaitTransition id)."""
    hyperparams_file: Path | None = None
    """YAML of hyperparameters keyed by env id (None: configs/ppo.yaml)."""
    env_config: Path | None = None
    """YAML of env settings (gait_env.envs.env_config.EnvConfig; None: the defaults)."""
    total_timesteps: int | None = None
    """training budget in decisions (None: n_timesteps of the hyperparameters)."""
    n_envs: int | None = None
    """parallel training envs (None: n_envs of the hyperparameters; one per core if that is None)."""
    seed: int = 0
    """seed of PPO, of the training envs (seed + i) and of the evaluation envs (+ 1e6)."""
    eval_freq: int = 1024
    """evaluate every this many decisions (over all envs); 0: no evaluation callback."""
    eval_episodes: int = 5
    """episodes per evaluation (the same held-out seeds every time)."""
    checkpoint_freq: int = 2048
    """save a checkpoint every this many decisions (over all envs); 0: none."""
    progress_bar: bool = True
    """show SB3's progress bar (tqdm + rich)."""
    verbose: int = 1
    """SB3's verbosity: 0 quiet, 1 a table of the logged values after every rollout."""


def validate(args: TrainArgs) -> tuple[PPOHyperparams, Any]:
    """The hyperparameters with the overrides, and the env settings; bad input is a ConfigError.

    The returned ``n_envs`` is always a number (one per core if neither the YAML nor the
    arguments give one). Nothing is written. A probe env is made, so a bad env id or env setting fails here.
    """
    from gait_env.envs import ENV_IDS, register_envs
    from gait_env.envs.env_config import load_env_config

    register_envs()
    if args.env_id not in ENV_IDS:
        raise ConfigError(f"unknown env id {args.env_id!r}; known: {', '.join(ENV_IDS)}")
    hyper = load_hyperparams(args.env_id, args.hyperparams_file)
    overrides: dict[str, Any] = {}
    if args.total_timesteps is not None:
        if args.total_timesteps < 1:
            raise ConfigError(f"timesteps must be positive, got {args.total_timesteps}")
        overrides["n_timesteps"] = args.total_timesteps
    if args.n_envs is not None:
        if args.n_envs < 1:
            raise ConfigError(f"n-envs must be positive, got {args.n_envs}")
        overrides["n_envs"] = args.n_envs
    if hyper.n_envs is None and "n_envs" not in overrides:
        overrides["n_envs"] = default_n_envs()
    if overrides:
        # A budget smaller than one rollout shrinks the rollout (a smoke run), keeping batch_size <= it.
        n_envs = overrides.get("n_envs", hyper.n_envs)
        budget = overrides.get("n_timesteps", hyper.n_timesteps)
        n_steps = min(hyper.n_steps, max(2, -(-budget // n_envs)))
        overrides["n_steps"] = n_steps
        overrides["batch_size"] = min(hyper.batch_size, n_steps * n_envs)
        hyper = dataclasses.replace(hyper, **overrides)
    if args.seed < 0:
        raise ConfigError(f"seed must be non-negative, got {args.seed}")
    for name in ("eval_freq", "checkpoint_freq"):
        if getattr(args, name) < 0:
            raise ConfigError(f"{name} must be non-negative, got {getattr(args, name)}")
    if args.eval_episodes < 1:
        raise ConfigError(f"eval_episodes must be positive, got {args.eval_episodes}")
    if args.out_dir.exists() and (not args.out_dir.is_dir() or any(args.out_dir.iterdir())):
        raise ConfigError(f"out {args.out_dir} exists and is not an empty directory")
    env_config = load_env_config(args.env_config)
    probe = gymnasium.make(args.env_id, config=env_config)
    probe.close()
    return hyper, env_config


def make_env(env_id: str, env_config: Any) -> Any:
    """One env (in a worker process, with BLAS limited to one thread: 2-core machines)."""
    from gait_env.envs import register_envs

    threadpool_limits(1)
    register_envs()
    return gymnasium.make(env_id, config=env_config)


def make_vec_env(env_id: str, env_config: Any, n_envs: int, seed: int) -> VecStepTimer:
    """``n_envs`` envs seeded seed .. seed + n_envs - 1, in processes if more than one, monitored,
    their steps timed (the training and evaluation envs get the same wrappers: SB3 syncs
    VecNormalize statistics wrapper by wrapper)."""
    factories = [functools.partial(make_env, env_id, env_config) for _ in range(n_envs)]
    venv = SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)
    venv.seed(seed)
    return VecStepTimer(VecMonitor(venv))


def atomic_save(save: Any, path: Path) -> None:
    """``save(tmp)`` then rename to ``path`` (never a half-written file at ``path``)."""
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    save(str(tmp))
    os.replace(tmp, path)


def train(args: TrainArgs) -> dict[str, Any]:
    """Validate, train, save; returns the summary (also written to ``OUT/summary.json``)."""
    # -- 1, 2: the configuration, checked before anything is written ----------------------------
    hyper, env_config = validate(args)
    torch.set_num_threads(1)
    threadpool_limits(1)
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    resolved = {
        "algo": "ppo",
        "env_id": args.env_id,
        "args": {k: str(v) if isinstance(v, Path) else v for k, v in dataclasses.asdict(args).items()},
        "hyperparams": to_dict(hyper),
        "env_config": to_dict(env_config),
    }
    write_resolved(resolved, out / "config.yaml")

    # -- 3: the training and evaluation envs --------------------------------------------------------
    venv = timer = make_vec_env(args.env_id, env_config, hyper.n_envs, args.seed)
    eval_env = None
    norm = hyper.normalize
    if norm.enabled:
        venv = VecNormalize(
            venv,
            norm_obs=norm.obs,
            norm_reward=norm.reward,
            clip_obs=norm.clip_obs,
            clip_reward=norm.clip_reward,
            gamma=hyper.gamma,
        )
    rate = DecisionRateCallback(timer)
    callbacks: list[BaseCallback] = [rate]
    if args.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, args.checkpoint_freq // hyper.n_envs),
                save_path=str(out / "checkpoints"),
                name_prefix="ppo",
                save_vecnormalize=norm.enabled,
            )
        )
    if args.eval_freq > 0:
        eval_seed = args.seed + EVAL_SEED_OFFSET
        on_best = SaveVecNormalize(out / BEST_DIR / VECNORMALIZE_FILE) if norm.enabled else None
        eval_env = make_vec_env(args.env_id, env_config, 1, eval_seed)
        if norm.enabled:
            # Statistics are copied from the training env before every evaluation (EvalCallback).
            eval_env = VecNormalize(
                eval_env, training=False, norm_obs=norm.obs, norm_reward=False, clip_obs=norm.clip_obs
            )
        callbacks.append(
            SeededEvalCallback(
                eval_seed,
                eval_env,
                callback_on_new_best=on_best,
                n_eval_episodes=args.eval_episodes,
                eval_freq=max(1, args.eval_freq // hyper.n_envs),
                log_path=str(out / "eval"),
                best_model_save_path=str(out / BEST_DIR),
                deterministic=True,
                verbose=args.verbose,
            )
        )

    # -- 4: learn ---------------------------------------------------------------------------------
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=hyper.n_steps,
        batch_size=hyper.batch_size,
        n_epochs=hyper.n_epochs,
        learning_rate=hyper.learning_rate,
        gamma=hyper.gamma,
        gae_lambda=hyper.gae_lambda,
        ent_coef=hyper.ent_coef,
        vf_coef=hyper.vf_coef,
        clip_range=hyper.clip_range,
        max_grad_norm=hyper.max_grad_norm,
        policy_kwargs={
            "net_arch": list(hyper.policy_kwargs.net_arch),
            "activation_fn": {Activation.TANH: torch.nn.Tanh, Activation.RELU: torch.nn.ReLU}[
                hyper.policy_kwargs.activation
            ],
        },
        tensorboard_log=str(out / "tb"),
        seed=args.seed,
        device="cpu",
        verbose=args.verbose,
    )
    start = time.perf_counter()
    try:
        model.learn(
            total_timesteps=hyper.n_timesteps,
            callback=callbacks,
            progress_bar=args.progress_bar,
            tb_log_name=f"{args.env_id}__ppo__{args.seed}",
        )
        wall_s = time.perf_counter() - start
        rates = rate.rates()

        # -- 5: save ----------------------------------------------------------------------------------
        atomic_save(model.save, out / MODEL_FILE)
        if norm.enabled:
            atomic_save(venv.save, out / VECNORMALIZE_FILE)
    finally:
        venv.close()
        if eval_env is not None:
            eval_env.close()
    summary = {
        "env_id": args.env_id,
        "timesteps": int(model.num_timesteps),
        "n_envs": hyper.n_envs,
        "wall_s": wall_s,
        "decisions_per_s": model.num_timesteps / wall_s,
        # Inside the training env's steps only (no updates, no evaluations): the env's throughput.
        "env_decisions_per_s": rates["env_decisions_per_s"],
        "cores": available_cores(),
        "model": str(out / MODEL_FILE),
    }
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2))
    tmp.replace(out / "summary.json")
    return summary


class SeededEvalCallback(EvalCallback):
    """SB3's EvalCallback, with the evaluation env reseeded before every evaluation (same episodes)."""

    def __init__(self, eval_seed: int, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.eval_seed = eval_seed

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(self.eval_seed)
        return super()._on_step()


class SaveVecNormalize(BaseCallback):
    """On a new best model: save the training env's normalization statistics next to it."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        atomic_save(self.model.get_vec_normalize_env().save, self.path)
        return True
