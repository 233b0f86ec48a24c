"""Tests of PPO and DQN training (``gait-env train``, :mod:`baselines.rl.training`) on short
GaitTransition and GaitChoice episodes."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import gymnasium
import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from short_env import SHORT

from baselines.evaluation.evaluate import PolicySpec, evaluate, parse_policies, resolve_model_path
from baselines.rl.hyperparams import PPOHyperparams, load_hyperparams
from baselines.rl.training import DEFAULT_HYPERPARAMS_FILE, TrainArgs, validate
from gait_env.cli import main
from gait_env.config_loader import to_dict
from gait_env.core.planning.candidates import SwitchConfig
from gait_env.envs import ALL_ENV_IDS, ENV_IDS
from gait_env.envs.env_spaces import normalized_costs
from gait_env.envs.gait_transition import GaitTransitionEnv
from gait_env.errors import ConfigError


@pytest.fixture()
def short_env_yaml(tmp_path: Path) -> Path:
    path = tmp_path / "short_env.yaml"
    path.write_text(yaml.safe_dump(to_dict(SHORT)))
    return path


def train_cli(out: Path, *extra: str) -> int:
    return main(
        [
            "train",
            "--algo",
            "ppo",
            "--no-progress",
            "--quiet",
            "--throughput-probe",
            "0",
            "--out",
            str(out),
            *extra,
        ]
    )


def test_repo_hyperparams_cover_the_trained_env_ids():
    for env_id in (*ENV_IDS, "GaitChoice-v1"):
        hyper = load_hyperparams(env_id, DEFAULT_HYPERPARAMS_FILE)
        assert isinstance(hyper, PPOHyperparams)
        assert hyper.n_envs is None  # one env per core
        assert hyper.batch_size <= hyper.n_steps  # so it fits a rollout for any number of envs


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("GaitTransition-v1:\n  n_stepz: 8\n", "n_stepz"),
        ("GaitTransition-v1:\n  policy_kwargs: {net_arch: [8], width: 3}\n", "width"),
        ("GaitTransition-v1:\n  gamma: 1.5\n", "gamma"),
        ("GaitTransition-v1:\n  batch_size: 512\n  n_steps: 64\n  n_envs: 2\n", "batch_size"),
        ("CartPole-v1:\n  n_steps: 8\n", "CartPole-v1"),
        ("GaitTransitionBlind-v1:\n  n_steps: 8\n", "no section"),
    ],
)
def test_bad_hyperparams_name_key_and_file(tmp_path: Path, content: str, message: str):
    path = tmp_path / "bad_ppo.yaml"
    path.write_text(content)
    with pytest.raises(ConfigError) as info:
        load_hyperparams("GaitTransition-v1", path)
    assert message in str(info.value) and "bad_ppo.yaml" in str(info.value)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--algo", "sac"], "unknown algorithm 'sac'"),
        (["--env", "CartPole-v1"], "unknown env id 'CartPole-v1'"),
        (["--timesteps", "0"], "timesteps must be positive"),
        (["--timesteps", "-5"], "timesteps must be positive"),
        (["--n-envs", "0"], "n-envs must be positive"),
        (["--config", "BAD_PPO"], "learning_rat"),
        (["--env-config", "BAD_ENV"], "duration_z"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(tmp_path: Path, capsys, extra: list[str], message: str):
    bad_ppo = tmp_path / "bad_ppo.yaml"
    bad_ppo.write_text("GaitTransition-v1:\n  learning_rat: 0.1\n")
    bad_env = tmp_path / "bad_env.yaml"
    bad_env.write_text("episode:\n  duration_z: 3.0\n")
    extra = [str(bad_ppo) if a == "BAD_PPO" else str(bad_env) if a == "BAD_ENV" else a for a in extra]
    out = tmp_path / "run"
    code = main(["train", "--no-progress", "--quiet", "--out", str(out), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("gait-env: error:") and message in err[0], err
    assert not out.exists()


def test_nonempty_out_is_refused(tmp_path: Path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "model.zip").write_text("not mine")
    assert train_cli(out) == 2
    assert "not an empty directory" in capsys.readouterr().err
    assert (out / "model.zip").read_text() == "not mine"


def test_tiny_training_writes_run_and_the_evaluator_loads_it(tmp_path: Path, short_env_yaml: Path):
    out = tmp_path / "run"
    code = train_cli(
        out,
        *("--timesteps", "16", "--n-envs", "1", "--seed", "3", "--env-config", str(short_env_yaml)),
        *("--eval-freq", "8", "--eval-episodes", "1", "--checkpoint-freq", "8"),
    )
    assert code == 0
    for name in ("model.zip", "vecnormalize.pkl", "config.yaml", "summary.json", "best/best_model.zip"):
        assert (out / name).is_file(), name
    assert any((out / "tb").rglob("events.out.tfevents.*"))
    assert any((out / "checkpoints").glob("ppo_*_steps.zip"))
    assert not list(out.rglob("*.tmp*"))
    resolved = yaml.safe_load((out / "config.yaml").read_text())
    assert resolved["env_id"] == "GaitTransition-v1"
    assert resolved["hyperparams"]["n_timesteps"] == 16
    assert resolved["env_config"]["episode"]["duration_s"] == SHORT.episode.duration_s
    # ppo:OUT resolves to the final model (and its statistics next to it).
    assert resolve_model_path(str(out)) == out / "model.zip"
    result = evaluate(
        [
            PolicySpec("ppo", path=resolve_model_path(str(out))),
            PolicySpec("best", path=out / "best/best_model.zip"),
        ],
        "GaitTransition-v1",
        episodes=1,
        seed=10_000,
        env_kwargs={"config": SHORT},
        progress=False,
    )
    for label in ("ppo", "best"):
        summary = result["policies"][label]["summary"]
        assert summary["episodes"] == 1 and summary["decisions"] >= 1


def test_two_envs_train_in_subprocesses(tmp_path: Path, short_env_yaml: Path, capsys):
    out = tmp_path / "run2"
    args = ("--timesteps", "8", "--n-envs", "2", "--env-config", str(short_env_yaml))
    extra = ("--eval-freq", "0", "--checkpoint-freq", "0")
    # Not quiet: the progress table must show the decision rates.
    assert main(["train", "--algo", "ppo", "--no-progress", "--out", str(out), *args, *extra]) == 0
    printed = capsys.readouterr().out
    assert "decisions_per_s" in printed and "env_decisions_per_s" in printed
    resolved = yaml.safe_load((out / "config.yaml").read_text())
    assert resolved["hyperparams"]["n_envs"] == 2
    assert (out / "model.zip").is_file() and not (out / "best").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_envs"] == 2 and summary["timesteps"] == 8
    # The env steps are part of the run's wall time, so their rate can only be the higher.
    assert summary["env_decisions_per_s"] >= summary["decisions_per_s"] > 0


def test_the_default_env_count_follows_the_collector(tmp_path: Path, short_env_yaml: Path, monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda _pid: {0, 2, 5}, raising=False)
    hyper, _ = validate(TrainArgs(out_dir=tmp_path / "run", env_config=short_env_yaml))
    assert hyper.collector == "async" and hyper.n_envs == 3  # one per core: each worker steps its own
    lockstep = tmp_path / "lockstep.yaml"
    lockstep.write_text("GaitTransition-v1:\n  collector: lockstep\n")
    hyper, _ = validate(
        TrainArgs(out_dir=tmp_path / "run", env_config=short_env_yaml, hyperparams_file=lockstep)
    )
    assert hyper.n_envs == 6  # two per core fill the lockstep's idle time
    assert hyper.batch_size <= hyper.n_steps * hyper.n_envs
    hyper, _ = validate(TrainArgs(out_dir=tmp_path / "run", env_config=short_env_yaml, n_envs=1))
    assert hyper.n_envs == 1


# ---- identity-style test: one candidate is plainly best, PPO must find it ------------------------
IDENTITY_GRID = 4
# A decision's best candidate is plainly best if the runner-up's normalized cost is at least this.
PLAIN_MARGIN = 0.1


class PlainlyBestCandidate(gymnasium.Wrapper):
    """The real env, with the reward tied to one candidate: minus its normalized predicted cost.

    The candidate the observation marks 0 (the argmin of the predicted MPC costs, eq. 16) earns
    0, the worst earns -1: one candidate is plainly best at every decision, and the observation
    says which. The simulation, the decisions and the observations are the real env's.
    """

    def step(self, action):
        base = self.env.unwrapped
        scores = None
        if base.pending_decision is not None:
            scores = normalized_costs(base.candidate_costs())
        obs, _, terminated, truncated, info = self.env.step(action)
        reward = 0.0 if scores is None else -float(scores[int(action)])
        return obs, reward, terminated, truncated, info


def identity_env() -> PlainlyBestCandidate:
    config = dataclasses.replace(SHORT, transition=SwitchConfig(grid_size=IDENTITY_GRID))
    return PlainlyBestCandidate(gymnasium.wrappers.TimeLimit(GaitTransitionEnv(config), 64))


@pytest.mark.slow
def test_identity_ppo_learns_the_plainly_best_candidate():
    import torch
    from stable_baselines3 import PPO
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    env = identity_env()
    with threadpool_limits(1):
        env.reset(seed=0)
        model = PPO(
            "MlpPolicy",
            env,
            n_steps=64,
            batch_size=32,
            n_epochs=10,
            learning_rate=3e-3,
            gamma=0.0,  # a bandit: each decision's reward is its own
            ent_coef=0.0,
            seed=0,
            device="cpu",
        )
        model.learn(1536)

        plain, plain_hits, decisions, regret = 0, 0, 0, 0.0
        for seed in range(50_000, 50_030):  # held-out episodes
            obs, info = env.reset(seed=seed)
            done = False
            while not done:
                action, _ = model.predict(obs, deterministic=True)
                if info["decision"]:
                    scores = normalized_costs(info["candidate_costs"])
                    decisions += 1
                    regret += float(scores[int(action)])
                    # Plainly best: every other candidate is at least PLAIN_MARGIN worse (normalized).
                    if np.sort(scores)[1] >= PLAIN_MARGIN:
                        plain += 1
                        plain_hits += int(action) == int(np.argmin(scores))
                obs, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
    report = (
        f"{decisions} decisions, mean regret {regret / decisions:.3f}; "
        f"best candidate in {plain_hits} of {plain} decisions where it is plainly best"
    )
    assert decisions >= 20 and plain >= 10, report
    # A uniformly random choice: regret about 0.5, and the best candidate 1 in 4.
    assert regret / decisions <= 0.1, report
    assert plain_hits / plain >= 0.8, report


def test_tiny_dqn_training_writes_run_and_the_evaluator_loads_it(tmp_path: Path, short_env_yaml: Path):
    out = tmp_path / "dqn"
    args = [
        "train",
        "--algo",
        "dqn",
        "--no-progress",
        "--quiet",
        "--throughput-probe",
        "0",
        "--out",
        str(out),
    ]
    extra = ["--timesteps", "16", "--n-envs", "2", "--env-config", str(short_env_yaml), "--eval-freq", "8"]
    assert main([*args, *extra, "--eval-episodes", "1", "--checkpoint-freq", "0"]) == 0
    resolved = yaml.safe_load((out / "config.yaml").read_text())
    assert resolved["algo"] == "dqn" and resolved["hyperparams"]["learning_starts"] <= 8
    from stable_baselines3 import DQN

    # SB3 divides the interval by the env count itself: the model holds the YAML's value.
    model = DQN.load(out / "model.zip", device="cpu")
    assert model.target_update_interval == resolved["hyperparams"]["target_update_interval"]
    curve = json.loads((out / "validation.json").read_text())
    assert curve["points"][0]["decisions"] == 0 and curve["argmin"]["returns"]
    (spec,) = parse_policies(f"dqn:{out}")
    assert spec.algo == "DQN"
    result = evaluate(
        [spec], "GaitTransition-v1", episodes=1, seed=3, env_kwargs={"config": SHORT}, progress=False
    )
    assert result["policies"][spec.label]["summary"]["decisions"] >= 1


def test_tiny_gaitchoice_training_is_measured_against_the_speed_schedule(tmp_path: Path):
    """On GaitChoice the curve's reference is the speed schedule: its validation returns are the
    ones ``evaluate`` gives the ``speed`` selector on the same episode, and each point pairs the
    learner with them."""
    from gait_env.envs.choice.gait_choice_config import load_choice_config
    from gait_env.envs.seed_splits import load_splits

    choice_yaml = tmp_path / "choice.yaml"
    choice_yaml.write_text("episode:\n  duration_s: 1.56\n")  # 6 decisions
    out = tmp_path / "choice"
    code = train_cli(
        out,
        *("--env", "GaitChoice-v1", "--timesteps", "12", "--n-envs", "1", "--env-config", str(choice_yaml)),
        *("--eval-freq", "6", "--eval-episodes", "1", "--checkpoint-freq", "0"),
    )
    assert code == 0
    resolved = yaml.safe_load((out / "config.yaml").read_text())
    assert resolved["env_id"] == "GaitChoice-v1"
    assert resolved["hyperparams"]["gamma"] == load_hyperparams("GaitChoice-v1").gamma
    assert resolved["env_config"]["episode"]["duration_s"] == 1.56
    curve = json.loads((out / "validation.json").read_text())
    assert curve["reference"] == "speed" and "argmin" not in curve
    (seed,) = curve["seeds"]
    assert seed == load_splits().validation.seeds(1)[0]
    config = load_choice_config(choice_yaml)
    # speed on the same episode, and the best model, saved with its statistics at its evaluation.
    result = evaluate(
        parse_policies(f"speed,ppo:{out}/best"),
        "GaitChoice-v1",
        episodes=1,
        seed=seed,
        env_kwargs={"config": config},
        progress=False,
    )
    speed_return = result["policies"]["speed"]["episodes"][0]["return"]
    assert curve["speed"]["returns"] == pytest.approx([speed_return], abs=1e-9)
    assert [p["decisions"] for p in curve["points"]] == [0, 6, 12]
    for point in curve["points"]:
        assert point["paired_vs_speed"] == pytest.approx(point["returns"][0] - speed_return, abs=1e-9)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["validation"]["reference"] == "speed"
    assert summary["validation"]["speed_mean_return"] == pytest.approx(speed_return, abs=1e-9)
    (best_label,) = set(result["policies"]) - {"speed"}
    best_return = result["policies"][best_label]["episodes"][0]["return"]
    assert best_return == pytest.approx(curve["best"]["mean_return"], abs=1e-9)


def test_an_unknown_env_id_names_every_trainable_id(tmp_path: Path, capsys):
    assert train_cli(tmp_path / "bad", "--env", "GaitChoice-v9") == 2
    err = capsys.readouterr().err
    assert "GaitChoice-v9" in err and all(env_id in err for env_id in ALL_ENV_IDS)
    assert not (tmp_path / "bad").exists()
