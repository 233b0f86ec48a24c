"""Tests of the asynchronous PPO rollouts (:mod:`baselines.rl.async_rollouts`) on short episodes.

One small run (3 envs in 2 workers: groups of 2 and 1, 2 rollouts of 4 steps) is recorded once
per module: every rollout as the workers returned it, the reset's raw observations, and a copy
of the buffer at each rollout's end. The checks replay those records independently: the policy's
own evaluation of the stored observations and actions, and SB3's ``VecNormalize`` stepped on the
same observations and rewards.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import torch as th
from short_env import SHORT
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from baselines.evaluation.evaluate import PolicySpec, evaluate, resolve_model_path
from baselines.rl.async_rollouts import AsyncPPO, AsyncRolloutCollector, Rollout, normalize_step_rewards
from baselines.rl.hyperparams import PPOHyperparams
from baselines.rl.training import make_env
from gait_env.cli import main
from gait_env.config_loader import to_dict
from gait_env.errors import ConfigError

ENV_ID = "GaitTransition-v1"
N_ENVS, N_WORKERS, N_STEPS, ROLLOUTS, GAMMA = 3, 2, 4, 2, 0.9


class BufferSnapshots(BaseCallback):
    """A copy of the rollout buffer's arrays at each rollout's end (before the update), and the
    number of ``on_step`` calls."""

    def __init__(self) -> None:
        super().__init__()
        self.snapshots: list[dict[str, np.ndarray]] = []
        self.steps = 0

    def _on_step(self) -> bool:
        self.steps += 1
        return True

    def _on_rollout_end(self) -> None:
        buf = self.model.rollout_buffer
        names = ("observations", "actions", "rewards", "episode_starts", "values", "log_probs", "returns")
        snapshot = {name: getattr(buf, name).copy() for name in names}
        # The policy that collected this rollout (the update comes after this hook), evaluated here.
        steps, n_envs = buf.rewards.shape
        obs = th.as_tensor(buf.observations.reshape(steps * n_envs, -1))
        actions = th.as_tensor(buf.actions.reshape(-1))
        with th.no_grad():
            values, log_probs, _ = self.model.policy.evaluate_actions(obs, actions)
        snapshot["policy_values"] = values.numpy().reshape(steps, n_envs)
        snapshot["policy_log_probs"] = log_probs.numpy().reshape(steps, n_envs)
        self.snapshots.append(snapshot)


def run(seed: int) -> dict[str, Any]:
    """A tiny AsyncPPO run with everything recorded (see the module docstring)."""
    th.set_num_threads(1)
    collector = AsyncRolloutCollector(
        [functools.partial(make_env, ENV_ID, SHORT) for _ in range(N_ENVS)], n_workers=N_WORKERS
    )
    rollouts: list[Rollout] = []
    resets: list[np.ndarray] = []
    collect, reset = collector.collect, collector.reset
    collector.collect = lambda *a: rollouts.append(collect(*a)) or rollouts[-1]  # type: ignore[method-assign]
    collector.reset = lambda: resets.append(reset()) or resets[-1]  # type: ignore[method-assign]
    venv = VecNormalize(collector, gamma=GAMMA)
    model = AsyncPPO(
        "MlpPolicy",
        venv,
        n_steps=N_STEPS,
        batch_size=6,
        n_epochs=2,
        gamma=GAMMA,
        seed=seed,
        device="cpu",
        policy_kwargs={"net_arch": [16, 16]},
    )
    snapshots = BufferSnapshots()
    model.learn(N_STEPS * N_ENVS * ROLLOUTS, callback=snapshots)
    venv.close()
    return {"model": model, "norm": venv, "rollouts": rollouts, "resets": resets, "snap": snapshots}


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    return run(seed=7)


def test_the_envs_split_into_workers_and_the_buffer_has_the_rollouts_shape(recorded):
    model, snap = recorded["model"], recorded["snap"]
    assert model.num_timesteps == N_STEPS * N_ENVS * ROLLOUTS
    assert snap.steps == N_STEPS * ROLLOUTS  # one on_step per virtual vec step
    assert len(snap.snapshots) == ROLLOUTS and len(recorded["rollouts"]) == ROLLOUTS
    obs_dim = model.observation_space.shape[0]
    for buf in snap.snapshots:
        assert buf["observations"].shape == (N_STEPS, N_ENVS, obs_dim)
        assert buf["actions"].shape == (N_STEPS, N_ENVS, 1)
        assert all(buf[k].shape == (N_STEPS, N_ENVS) for k in ("rewards", "values", "log_probs"))
        assert np.all((buf["actions"] >= 0) & (buf["actions"] < model.action_space.n))
    first = recorded["rollouts"][0]
    assert first.episode_starts[0].all()  # the reset's observations
    # 3 s episodes (about 3 decisions): every env ends episodes, some by truncation (profile end).
    assert all(r.dones.any(axis=0).all() for r in recorded["rollouts"])
    assert any(r.truncated.any() for r in recorded["rollouts"])
    assert len(model.ep_info_buffer) == sum(len(r.episodes) for r in recorded["rollouts"])


def test_env_i_starts_from_seed_plus_i_and_the_episode_flags_follow_the_dones(recorded):
    # PPO(seed=7) seeds its env with 7 (SB3's set_random_seed): env i's first reset gets 7 + i.
    for i in range(N_ENVS):
        env = make_env(ENV_ID, SHORT)
        np.testing.assert_array_equal(recorded["resets"][0][i], env.reset(seed=7 + i)[0])
        env.close()
    first, second = recorded["rollouts"]
    for rollout in (first, second):
        np.testing.assert_array_equal(rollout.episode_starts[1:], rollout.dones[:-1])
        np.testing.assert_array_equal(rollout.last_episode_starts, rollout.dones[-1])
    np.testing.assert_array_equal(second.episode_starts[0], first.dones[-1])


def test_stored_values_and_log_probs_are_the_policys_own(recorded):
    # The workers' copies computed them; the main process's policy (the same parameters, before
    # the update) re-evaluates the stored observations and actions.
    for buf, rollout in zip(recorded["snap"].snapshots, recorded["rollouts"], strict=True):
        np.testing.assert_array_equal(buf["observations"], rollout.obs)
        np.testing.assert_array_equal(buf["actions"][..., 0], rollout.actions)
        np.testing.assert_allclose(buf["policy_values"], buf["values"], atol=1e-5)
        np.testing.assert_allclose(buf["policy_log_probs"], buf["log_probs"], atol=1e-5)
    # The second rollout ran on the updated parameters (sent to the workers again).
    first, second = recorded["snap"].snapshots
    assert not np.allclose(first["values"], 0.0) and not np.allclose(second["values"], 0.0)


def rows_of(rollouts: list[Rollout]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The virtual vec steps of ``rollouts`` in time order: (raw obs, raw rewards, dones)."""
    return [(r.next_raw_obs[t], r.rewards[t], r.dones[t]) for r in rollouts for t in range(len(r.dones))]


class _Replay(VecEnv):
    """A vec env replaying recorded raw observations, rewards and dones (one row per step)."""

    def __init__(self, reset_obs: np.ndarray, rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        import gymnasium

        self.reset_obs = reset_obs
        self.rows = rows
        space = gymnasium.spaces.Box(-np.inf, np.inf, reset_obs.shape[1:], np.float32)
        super().__init__(reset_obs.shape[0], space, gymnasium.spaces.Discrete(10))
        self.t = 0

    def reset(self):
        return self.reset_obs

    def step_async(self, actions):
        pass

    def step_wait(self):
        obs, rewards, dones = self.rows[self.t]
        self.t += 1
        return obs, rewards, dones, [{} for _ in dones]

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [None] * self.num_envs

    def set_attr(self, attr_name, value, indices=None):
        pass

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [None] * self.num_envs

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * self.num_envs


def test_normalization_matches_vecnormalize_stepped_on_the_same_data(recorded):
    reference = VecNormalize(_Replay(recorded["resets"][0], rows_of(recorded["rollouts"])), gamma=GAMMA)
    reference.reset()
    for rollout, buf in zip(recorded["rollouts"], recorded["snap"].snapshots, strict=True):
        for t in range(N_STEPS):
            _, rewards, _, _ = reference.step(np.zeros(N_ENVS, dtype=np.int64))
            truncated = rollout.truncated[t]
            rewards[truncated] += GAMMA * rollout.terminal_values[t, truncated]  # SB3's bootstrap
            np.testing.assert_allclose(buf["rewards"][t], rewards, rtol=1e-6, atol=1e-6)
    norm = recorded["norm"]
    np.testing.assert_allclose(norm.obs_rms.mean, reference.obs_rms.mean, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(norm.obs_rms.var, reference.obs_rms.var, rtol=1e-12, atol=1e-12)
    assert norm.obs_rms.count == reference.obs_rms.count
    np.testing.assert_allclose(norm.ret_rms.var, reference.ret_rms.var, rtol=1e-12)
    np.testing.assert_array_equal(norm.returns, reference.returns)


def test_reward_scaling_step_by_step_equals_vecnormalize_on_a_reward_sequence():
    rng = np.random.default_rng(0)
    steps, n = 50, 3
    obs = np.zeros((steps, n, 2), dtype=np.float32)
    rewards, dones = rng.normal(-2.0, 3.0, (steps, n)), rng.random((steps, n)) < 0.2
    rows = [(obs[t], rewards[t], dones[t]) for t in range(steps)]
    reference = VecNormalize(_Replay(obs[0], rows), gamma=GAMMA, clip_reward=2.0)
    reference.reset()
    mine = VecNormalize(_Replay(obs[0], rows), gamma=GAMMA, clip_reward=2.0)
    mine.reset()
    for t in range(steps):
        expected = reference.step(np.zeros(n, dtype=np.int64))[1]
        np.testing.assert_array_equal(normalize_step_rewards(mine, rewards[t], dones[t]), expected)
    np.testing.assert_array_equal(mine.returns, reference.returns)
    assert mine.ret_rms.var == reference.ret_rms.var


def test_the_same_seed_gives_the_same_parameters(recorded):
    again = run(seed=7)
    first, second = recorded["model"].policy.state_dict(), again["model"].policy.state_dict()
    assert first.keys() == second.keys()
    for name in first:
        assert th.equal(first[name], second[name]), name
    np.testing.assert_array_equal(recorded["norm"].obs_rms.mean, again["norm"].obs_rms.mean)


def test_an_unknown_collector_is_a_config_error():
    with pytest.raises(ConfigError, match="collector"):
        PPOHyperparams(collector="threads")


def test_async_training_run_saves_a_plain_ppo_that_the_evaluator_loads(tmp_path: Path):
    env_yaml = tmp_path / "short_env.yaml"
    env_yaml.write_text(yaml.safe_dump(to_dict(SHORT)))
    hyper_yaml = tmp_path / "ppo.yaml"
    hyper_yaml.write_text(
        f"{ENV_ID}:\n  collector: async\n  n_steps: 4\n  batch_size: 4\n  n_epochs: 1\n"
        "  policy_kwargs: {net_arch: [16]}\n"
    )
    out = tmp_path / "run"
    code = main(
        [
            "train",
            *("--algo", "ppo", "--no-progress", "--quiet", "--throughput-probe", "0"),
            *("--config", str(hyper_yaml), "--env-config", str(env_yaml), "--out", str(out)),
            *("--timesteps", "8", "--n-envs", "2", "--eval-freq", "0", "--checkpoint-freq", "4"),
        ]
    )
    assert code == 0
    assert yaml.safe_load((out / "config.yaml").read_text())["hyperparams"]["collector"] == "async"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timesteps"] == 8
    assert summary["env_decisions_per_s"] >= summary["decisions_per_s"] > 0
    assert any((out / "checkpoints").glob("ppo_*_steps.zip"))
    model = PPO.load(out / "model.zip", device="cpu")
    assert type(model) is PPO
    result = evaluate(
        [PolicySpec("ppo", path=resolve_model_path(str(out)))],
        ENV_ID,
        episodes=1,
        seed=10_000,
        env_kwargs={"config": SHORT},
        progress=False,
    )
    assert result["policies"]["ppo"]["summary"]["decisions"] >= 1
