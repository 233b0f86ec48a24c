"""``train --seeds --backend ray``: on a local Ray with 2 CPUs, the serial runs' models, tensor for
tensor; bad combinations of options are one error line; a node's problem is one line naming it.

Each test that starts Ray leaves none running, whether it passes or fails (``no_ray_left``).
"""

from __future__ import annotations

import pickle
import socket
from pathlib import Path

import pytest
import yaml
from short_env import SHORT

from baselines.rl import ray_training
from baselines.rl.training import TrainArgs
from gait_env.cli import main
from gait_env.config_loader import to_dict

ray = pytest.importorskip("ray")
pytest.importorskip("stable_baselines3")

SEEDS = (0, 1)
# A tiny budget: one 16-decision rollout per run, no validation, no checkpoints, no probe.
TINY = ["--timesteps", "16", "--n-envs", "1", "--eval-freq", "0", "--checkpoint-freq", "0"]
QUIET = ["--throughput-probe", "0", "--no-progress", "--quiet"]


@pytest.fixture(scope="module")
def short_env_yaml(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("env") / "short_env.yaml"
    path.write_text(yaml.safe_dump(to_dict(SHORT)))
    return path


@pytest.fixture
def no_ray_left():
    yield
    ray.shutdown()  # a no-op unless the test failed with its Ray up


def train_cli(out: Path, env_yaml: Path, *extra: str) -> int:
    argv = ["train", "--algo", "ppo", *TINY, *QUIET, "--env-config", str(env_yaml), "--out", str(out)]
    return main([*argv, *extra])


def parameters(run_dir: Path) -> dict:
    """Every tensor of the saved policy."""
    from stable_baselines3 import PPO

    return PPO.load(run_dir / "model.zip", device="cpu").policy.state_dict()


def test_ray_runs_give_the_serial_models(short_env_yaml, tmp_path, monkeypatch, no_ray_left):
    monkeypatch.setattr(ray_training, "available_cores", lambda: 2)  # a 2-CPU Ray on any machine
    seeds = ",".join(map(str, SEEDS))
    assert train_cli(tmp_path / "ray", short_env_yaml, "--seeds", seeds, "--backend", "ray") == 0
    assert not ray.is_initialized()  # the command started a local Ray and shut it down
    assert train_cli(tmp_path / "serial", short_env_yaml, "--seeds", seeds) == 0
    models = {}
    for seed in SEEDS:
        on_ray = parameters(tmp_path / "ray" / f"seed{seed}")
        serial = parameters(tmp_path / "serial" / f"seed{seed}")
        assert on_ray.keys() == serial.keys()
        for name, tensor in on_ray.items():
            assert tensor.equal(serial[name]), f"seed {seed}: {name} differs from the serial run's"
        models[seed] = on_ray
    first, second = (models[s] for s in SEEDS)
    assert any(not first[name].equal(second[name]) for name in first), "the two seeds trained the same model"


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--backend", "ray"], "--backend ray needs --seeds"),
     (["--seeds", "0,1", "--address", "HEAD:6379"], "--address is for --backend ray")],
)  # fmt: skip
def test_bad_option_combinations_are_one_error_line(extra, message, short_env_yaml, tmp_path, capsys):
    out = tmp_path / "out"
    assert train_cli(out, short_env_yaml, *extra) == 2
    err = capsys.readouterr().err
    assert err == f"gait-env: error: {message}\n"
    assert not out.exists() and not ray.is_initialized()


def test_a_closed_address_is_one_error_line_naming_it(short_env_yaml, tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        address = f"127.0.0.1:{s.getsockname()[1]}"  # just released: nothing listens there
    out = tmp_path / "out"
    assert train_cli(out, short_env_yaml, "--seeds", "0", "--backend", "ray", "--address", address) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"gait-env: error: --address {address}: no Ray cluster answers there")
    assert err.count("\n") == 1 and not out.exists() and not ray.is_initialized()


def test_a_node_with_other_gait_env_code_says_so_and_trains_nothing(tmp_path):
    """The task's body, run here without Ray: a fingerprint other than this code's."""
    run = TrainArgs(out_dir=tmp_path / "run")
    outcome = ray_training.train_task(pickle.dumps(run), ("0" * 16, "/elsewhere/gait_env"))
    assert outcome["node"] == socket.gethostname() and "summary" not in outcome
    assert "other gait_env code" in outcome["problem"] and "\n" not in outcome["problem"]
    assert not run.out_dir.exists()


def test_the_node_gets_absolute_paths_and_the_drivers_default_envs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    node_run = ray_training.for_the_node(TrainArgs(out_dir=Path("runs/seed0"), env_config=Path("env.yaml")))
    assert node_run.out_dir == tmp_path / "runs/seed0" and node_run.env_config == tmp_path / "env.yaml"
    assert node_run.n_envs == ray_training.default_n_envs("async")  # ppo.yaml: the machine's, async
    assert ray_training.for_the_node(TrainArgs(out_dir=tmp_path, n_envs=3)).n_envs == 3


def test_a_run_this_machine_cannot_see_is_named_with_its_node(tmp_path):
    seen, unseen = TrainArgs(out_dir=tmp_path / "seen"), TrainArgs(out_dir=tmp_path / "unseen")
    seen.out_dir.mkdir()
    (seen.out_dir / "model.zip").write_bytes(b"")
    outcomes = [{"node": "a", "summary": {}}, {"node": "b", "summary": {}}]
    assert ray_training.unseen_runs([seen, unseen], outcomes) == [f"b:{unseen.out_dir}"]
