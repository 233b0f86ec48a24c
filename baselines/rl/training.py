"""Train a PPO or DQN agent on a GaitTransition or GaitChoice env with Stable-Baselines3.

Readable top to bottom.

::

    gait-env train --algo ppo --env GaitTransition-v1 --seed 0 --out runs/ppo_v1
    gait-env train --algo dqn --env GaitTransition-v1 --seeds 0,1,2 --out runs/dqn_v1
    gait-env train --algo ppo --env GaitChoice-v1 --seeds 0,1,2 --out runs/ppo_choice_v1

One env step is one decision (a gait transition's entry phase; on GaitChoice, the gait for the
next 0.26 s), so ``timesteps`` counts decisions. The steps:

1. the hyperparameters of the env id from ``configs/<algo>.yaml`` (:mod:`baselines.rl.hyperparams`;
   an unknown key is an error naming the key and the file), then the command line's overrides
   (timesteps, number of envs); the number of envs, unless the YAML or ``--n-envs`` gives one,
   is :func:`baselines.rl.throughput.default_n_envs` (the count that measured fastest here);
2. a probe env checks the env id and the env settings (``--env-config``: an ``EnvConfig`` YAML,
   or a ``GaitChoiceConfig`` one for the GaitChoice ids) before anything is written;
3. optionally (``throughput_probe_s`` > 0) one env steps alone in this process for that long,
   with random actions: the decisions per second of one env process, measured back to back
   with the run's own, for ``summary.json``;
4. training envs (``SubprocVecEnv`` for more than one, else ``DummyVecEnv``) on the training
   split's seeds (env i of run seed s: ``configs/evaluation.yaml``'s ``train.start + 100 s + i``),
   ``VecMonitor``, a step timer (:class:`baselines.rl.throughput.VecStepTimer`), optionally
   ``VecNormalize``; with PPO's ``collector: async``, an
   :class:`baselines.rl.async_rollouts.AsyncRolloutCollector` (one worker process per core, each
   stepping its own envs a whole rollout, counting and timing like the above) and ``AsyncPPO``;
5. the model learns with a checkpoint callback, the validation callback
   (:class:`baselines.rl.validation.ValidationCallback`: the policy on the first ``eval_episodes``
   validation episodes every ``eval_freq`` decisions against argmin's, or on GaitChoice the speed
   schedule's, the best kept in ``OUT/best``) and a
   progress bar; tensorboard logs go to ``OUT/tb``; after every rollout (PPO) or log interval
   (DQN) the log table shows ``time/decisions_per_s`` and ``time/env_decisions_per_s``;
6. the run directory ``OUT`` receives (each file written to a temporary name, then renamed)::

       OUT/model.zip             the final model
       OUT/vecnormalize.pkl      the final normalization statistics (if normalize is on)
       OUT/best/best_model.zip   the model of the best validation return ...
       OUT/best/vecnormalize.pkl ... with the statistics of that moment
       OUT/checkpoints/          periodic checkpoints (<algo>_<steps>_steps.zip, with statistics)
       OUT/validation.json       the learning curve (decisions, wall time, validation returns)
       OUT/tb/                   tensorboard logs
       OUT/config.yaml           the resolved configuration (args, hyperparameters, env settings)
       OUT/summary.json          wall time, n_envs, decisions per second (run, env steps, one process)

Seeding is deterministic for a given number of envs: a run with another ``--n-envs`` trains on
other episode streams.

``gait-env evaluate --policies ppo:OUT`` (``dqn:OUT``) loads ``OUT/model.zip`` with
``OUT/vecnormalize.pkl``; ``ppo:OUT/best`` loads the best model with its own statistics.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import platform
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium
import torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor, VecNormalize
from threadpoolctl import threadpool_limits

from baselines.rl.async_rollouts import AsyncPPO, AsyncRolloutCollector
from baselines.rl.hyperparams import (
    ALGOS,
    Activation,
    DQNHyperparams,
    Hyperparams,
    PPOHyperparams,
    default_hyperparams_file,
    load_hyperparams,
)
from baselines.rl.run_files import MODEL_FILE, VECNORMALIZE_FILE, atomic_save
from baselines.rl.throughput import (
    DecisionRateCallback,
    VecStepTimer,
    available_cores,
    default_n_envs,
    single_process_rate,
)
from baselines.rl.validation import VALIDATION_FILE, ValidationCallback
from gait_env.config_loader import to_dict, write_resolved
from gait_env.errors import ConfigError
from gait_env.io import source_commit

DEFAULT_HYPERPARAMS_FILE = default_hyperparams_file("ppo")
ACTIVATIONS = {Activation.TANH: torch.nn.Tanh, Activation.RELU: torch.nn.ReLU}
ALGORITHMS = {"ppo": PPO, "dqn": DQN}


@dataclass(frozen=True)
class TrainArgs:
    """The arguments of a training run (``gait-env train``)."""

    out_dir: Path
    """the run directory: model, statistics, logs, resolved config."""
    algo: str = "ppo"
    """the learner: ppo or dqn."""
    env_id: str = "GaitTransition-v1"
    """the env to train on (a GaitTransition or GaitChoice id)."""
    hyperparams_file: Path | None = None
    """YAML of hyperparameters keyed by env id (None: configs/<algo>.yaml)."""
    env_config: Path | None = None
    """YAML of env settings (EnvConfig, or GaitChoiceConfig for a GaitChoice id; None: the defaults)."""
    total_timesteps: int | None = None
    """training budget in decisions (None: n_timesteps of the hyperparameters)."""
    n_envs: int | None = None
    """parallel training envs (None: n_envs of the hyperparameters; the default if that is None)."""
    seed: int = 0
    """seed of the learner and of the training envs' streams (the train split)."""
    eval_freq: int = 10_000
    """validate every this many decisions (over all envs); 0: no validation callback."""
    eval_episodes: int = 30
    """validation episodes per evaluation (the first of the validation split)."""
    checkpoint_freq: int = 20_000
    """save a checkpoint every this many decisions (over all envs); 0: none."""
    throughput_probe_s: float = 0.0
    """seconds of one env stepping alone before training (0: no probe)."""
    splits_file: Path | None = None
    """the seed splits (None: configs/evaluation.yaml)."""
    progress_bar: bool = True
    """show SB3's progress bar (tqdm + rich)."""
    verbose: int = 1
    """SB3's verbosity: 0 quiet, 1 a table of the logged values after every rollout."""


def validate(args: TrainArgs) -> tuple[Hyperparams, Any]:
    """The hyperparameters with the overrides, and the env settings; bad input is a ConfigError.

    The returned ``n_envs`` is always a number. Nothing is written. A probe env is made, so a
    bad env id or env setting fails here.
    """
    from gait_env.envs import ALL_ENV_IDS, load_settings, register_envs
    from gait_env.envs.seed_splits import load_splits

    register_envs()
    if args.algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {args.algo!r}; known: {', '.join(ALGOS)}")
    if args.env_id not in ALL_ENV_IDS:
        raise ConfigError(f"unknown env id {args.env_id!r}; known: {', '.join(ALL_ENV_IDS)}")
    hyper = load_hyperparams(args.env_id, args.hyperparams_file, args.algo)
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
        overrides["n_envs"] = default_n_envs(getattr(hyper, "collector", "lockstep"))
    if overrides and isinstance(hyper, PPOHyperparams):
        # A budget smaller than one rollout shrinks the rollout (a smoke run), keeping batch_size <= it.
        n_envs = overrides.get("n_envs", hyper.n_envs)
        budget = overrides.get("n_timesteps", hyper.n_timesteps)
        n_steps = min(hyper.n_steps, max(2, -(-budget // n_envs)))
        overrides["n_steps"] = n_steps
        overrides["batch_size"] = min(hyper.batch_size, n_steps * n_envs)
    if overrides and isinstance(hyper, DQNHyperparams):
        budget = overrides.get("n_timesteps", hyper.n_timesteps)
        overrides["learning_starts"] = min(hyper.learning_starts, max(0, budget // 2))
    hyper = dataclasses.replace(hyper, **overrides)
    if args.seed < 0:
        raise ConfigError(f"seed must be non-negative, got {args.seed}")
    splits = load_splits(args.splits_file)
    splits.training_env_seed(args.seed, hyper.n_envs - 1)  # the run's streams fit the train split
    for name in ("eval_freq", "checkpoint_freq"):
        if getattr(args, name) < 0:
            raise ConfigError(f"{name} must be non-negative, got {getattr(args, name)}")
    if args.eval_episodes < 1:
        raise ConfigError(f"eval_episodes must be positive, got {args.eval_episodes}")
    splits.validation.seeds(args.eval_episodes)  # there are that many validation episodes
    if args.throughput_probe_s < 0:
        raise ConfigError(f"throughput_probe_s must be non-negative, got {args.throughput_probe_s}")
    if args.out_dir.exists() and (not args.out_dir.is_dir() or any(args.out_dir.iterdir())):
        raise ConfigError(f"out {args.out_dir} exists and is not an empty directory")
    env_config = load_settings(args.env_id, args.env_config)
    probe = gymnasium.make(args.env_id, config=env_config)
    probe.close()
    return hyper, env_config


def make_env(env_id: str, env_config: Any) -> Any:
    """One env (in a worker process, with BLAS limited to one thread: 2-core machines)."""
    from gait_env.envs import register_envs

    threadpool_limits(1)
    register_envs()
    return gymnasium.make(env_id, config=env_config)


def make_vec_env(
    env_id: str, env_config: Any, n_envs: int, seed: int, collector: str = "lockstep"
) -> VecStepTimer | AsyncRolloutCollector:
    """``n_envs`` envs seeded seed .. seed + n_envs - 1, in processes if more than one, monitored,
    their steps timed; ``collector`` "async": an :class:`AsyncRolloutCollector` instead (one
    worker process per core, for :class:`AsyncPPO`; it counts its episodes and times its rollouts)."""
    factories = [functools.partial(make_env, env_id, env_config) for _ in range(n_envs)]
    if collector == "async":
        collector_env = AsyncRolloutCollector(factories)
        collector_env.seed(seed)
        return collector_env
    venv = SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)
    venv.seed(seed)
    return VecStepTimer(VecMonitor(venv))


def normalized(venv: Any, hyper: Hyperparams) -> Any:
    """``venv`` wrapped in ``VecNormalize`` as ``hyper.normalize`` says (unwrapped if it is off)."""
    norm = hyper.normalize
    if not norm.enabled:
        return venv
    return VecNormalize(
        venv,
        norm_obs=norm.obs,
        norm_reward=norm.reward,
        clip_obs=norm.clip_obs,
        clip_reward=norm.clip_reward,
        gamma=hyper.gamma,
    )


def sb3_policy_kwargs(hyper: Hyperparams) -> dict[str, Any]:
    """SB3's ``policy_kwargs`` of the hyperparameters' networks."""
    return {
        "net_arch": list(hyper.policy_kwargs.net_arch),
        "activation_fn": ACTIVATIONS[hyper.policy_kwargs.activation],
    }


def build_model(algo: str, hyper: Hyperparams, venv: Any, out: Path, seed: int, verbose: int) -> Any:
    """The SB3 learner of ``algo`` with ``hyper`` on ``venv`` (CPU, tensorboard logs in ``out/tb``)."""
    policy_kwargs = sb3_policy_kwargs(hyper)
    common = {"tensorboard_log": str(out / "tb"), "seed": seed, "device": "cpu", "verbose": verbose}
    if isinstance(hyper, PPOHyperparams):
        return (AsyncPPO if hyper.collector == "async" else PPO)(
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
            policy_kwargs=policy_kwargs,
            **common,
        )
    return DQN(
        "MlpPolicy",
        venv,
        learning_rate=hyper.learning_rate,
        buffer_size=hyper.buffer_size,
        learning_starts=hyper.learning_starts,
        batch_size=hyper.batch_size,
        gamma=hyper.gamma,
        train_freq=hyper.train_freq,
        gradient_steps=hyper.gradient_steps,
        # In env steps over all envs: SB3 divides it by the env count itself.
        target_update_interval=hyper.target_update_interval,
        exploration_fraction=hyper.exploration_fraction,
        exploration_initial_eps=hyper.exploration_initial_eps,
        exploration_final_eps=hyper.exploration_final_eps,
        max_grad_norm=hyper.max_grad_norm,
        policy_kwargs=policy_kwargs,
        **common,
    )


def train(args: TrainArgs) -> dict[str, Any]:
    """Validate, train, save; returns the summary (also written to ``OUT/summary.json``)."""
    from gait_env.envs.seed_splits import load_splits

    # -- 1, 2: the configuration, checked before anything is written ----------------------------
    hyper, env_config = validate(args)
    splits = load_splits(args.splits_file)
    torch.set_num_threads(1)
    threadpool_limits(1)
    out = args.out_dir
    out.mkdir(parents=True, exist_ok=True)
    resolved = {
        "algo": args.algo,
        "env_id": args.env_id,
        "args": {k: str(v) if isinstance(v, Path) else v for k, v in dataclasses.asdict(args).items()},
        "hyperparams": to_dict(hyper),
        "env_config": to_dict(env_config),
        "train_seeds": [splits.training_env_seed(args.seed, i) for i in range(hyper.n_envs)],
        "commit": source_commit(),
    }
    write_resolved(resolved, out / "config.yaml")

    # -- 3: one env process alone, back to back with the run ----------------------------------------
    single = None
    if args.throughput_probe_s > 0:
        # A training stream of its own (the last env index of the run's stride, beyond n_envs).
        probe_seed = splits.training_env_seed(args.seed, 99)
        single = single_process_rate(make_env(args.env_id, env_config), args.throughput_probe_s, probe_seed)

    # -- 4: the training envs -------------------------------------------------------------------------
    collector = getattr(hyper, "collector", "lockstep")  # DQN: always lockstep
    train_seed = splits.training_env_seed(args.seed, 0)
    venv = timer = make_vec_env(args.env_id, env_config, hyper.n_envs, train_seed, collector)
    norm = hyper.normalize
    venv = normalized(venv, hyper)
    rate = DecisionRateCallback(timer)
    callbacks: list[BaseCallback] = [rate]
    if args.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, args.checkpoint_freq // hyper.n_envs),
                save_path=str(out / "checkpoints"),
                name_prefix=args.algo,
                save_vecnormalize=norm.enabled,
            )
        )
    validation = None
    if args.eval_freq > 0:
        validation = ValidationCallback(
            args.env_id,
            env_config,
            splits.validation.seeds(args.eval_episodes),
            args.eval_freq,
            out,
            verbose=args.verbose,
        )
        callbacks.append(validation)

    # -- 5: learn -------------------------------------------------------------------------------------
    model = build_model(args.algo, hyper, venv, out, args.seed, args.verbose)
    # SB3 seeds the env with the learner's seed (env i: seed + i) when it builds the model; the
    # training streams are the train split's, set again here (they take effect at learn's reset).
    venv.seed(train_seed)
    start = time.perf_counter()
    try:
        model.learn(
            total_timesteps=hyper.n_timesteps,
            callback=callbacks,
            progress_bar=args.progress_bar,
            tb_log_name=f"{args.env_id}__{args.algo}__{args.seed}",
        )
        wall_s = time.perf_counter() - start
        rates = rate.rates()

        # -- 6: save ----------------------------------------------------------------------------------
        atomic_save(model.save, out / MODEL_FILE)
        if norm.enabled:
            atomic_save(venv.save, out / VECNORMALIZE_FILE)
    finally:
        venv.close()
    validation_s = 0.0 if validation is None else validation.validation_s
    train_wall_s = wall_s - validation_s
    summary: dict[str, Any] = {
        "algo": args.algo,
        "env_id": args.env_id,
        "seed": args.seed,
        "timesteps": int(model.num_timesteps),
        "n_envs": hyper.n_envs,
        "wall_s": wall_s,
        "validation_s": validation_s,
        "train_wall_s": train_wall_s,
        # The run's decisions over its wall time without the validation episodes (updates included).
        "decisions_per_s": model.num_timesteps / train_wall_s,
        # Inside the training env's steps only (no updates, no validation): the vec env's throughput.
        "env_decisions_per_s": rates["env_decisions_per_s"],
        "single_process_decisions_per_s": single,
        "env_speedup_over_one_process": None if single is None else rates["env_decisions_per_s"] / single,
        "run_speedup_over_one_process": None
        if single is None
        else model.num_timesteps / train_wall_s / single,
        "cores": available_cores(),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine()},
        "model": str(out / MODEL_FILE),
    }
    if validation is not None:
        curve = validation.summary()
        ref = curve["reference"]
        summary["validation"] = {
            "file": str(out / VALIDATION_FILE),
            "reference": ref,
            f"{ref}_mean_return": curve[ref]["mean_return"],
            "best": curve["best"],
            f"first_at_{ref}": curve[f"first_at_{ref}"],
        }
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2))
    tmp.replace(out / "summary.json")
    return summary
