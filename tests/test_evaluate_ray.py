"""``evaluate --backend ray``: on a local Ray with 2 CPUs, the serial run's results, seed for seed
(timings aside); a bad ``--address`` or ``--workers`` is one error line, and nothing is written.

Each test that starts Ray leaves none running, whether it passes or fails (``no_ray_left``).
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from short_env import SHORT

from baselines.evaluation.evaluate import evaluate, parse_policies, without_timings
from baselines.evaluation.ray_actor import EpisodeActor, code_fingerprint
from gait_env.cli import main
from gait_env.config_loader import to_dict

ray = pytest.importorskip("ray")

# The reduced run of test_evaluate_workers.py: two policies, two 3 s episodes each.
POLICIES, EPISODES, SEED = "argmin,random", 2, 100
ARGV = ["evaluate", "--policies", POLICIES, "--episodes", str(EPISODES), "--seed", str(SEED), "--no-progress"]


@pytest.fixture(scope="module")
def config_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("config") / "short.yaml"
    path.write_text(yaml.safe_dump(to_dict(SHORT)))
    return path


@pytest.fixture(scope="module")
def serial(config_file, tmp_path_factory) -> dict:
    """The command's JSON with one worker and no Ray: what every Ray run must reproduce."""
    out = tmp_path_factory.mktemp("serial")
    assert main([*ARGV, "--config", str(config_file), "--out", str(out)]) == 0
    return json.loads((out / "evaluation.json").read_text())


@pytest.fixture
def no_ray_left():
    yield
    ray.shutdown()  # a no-op unless the test failed with its Ray up, or started one itself


def bare(evaluation: dict) -> dict:
    """The results without timings and without how the env settings were given (a file on the
    command line, an EnvConfig in the API), through JSON as the command writes them."""
    result = json.loads(json.dumps(without_timings(evaluation)))
    result.pop("env_kwargs")
    return result


def test_the_command_on_a_local_ray_gives_the_serial_results(serial, config_file, tmp_path, no_ray_left):
    out = tmp_path / "ray"
    argv = [*ARGV, "--config", str(config_file), "--backend", "ray", "--workers", "2", "--out", str(out)]
    assert main(argv) == 0
    assert not ray.is_initialized()  # the command started a local Ray and shut it down
    on_ray = json.loads((out / "evaluation.json").read_text())
    assert on_ray["timing"]["backend"] == "ray" and on_ray["timing"]["workers"] == 2
    assert serial["timing"]["backend"] == "process" and serial["timing"]["workers"] == 1
    assert without_timings(on_ray) == without_timings(serial)
    for entry in on_ray["policies"].values():
        assert [e["seed"] for e in entry["episodes"]] == [100, 101]  # by seed, not completion
        assert all(e["decisions"] >= 1 for e in entry["episodes"])


def test_a_running_ray_is_used_and_left_running(serial, config_file, tmp_path, capsys, no_ray_left):
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    specs = parse_policies(POLICIES)
    on_ray = evaluate(specs, episodes=EPISODES, seed=SEED, env_kwargs={"config": SHORT}, progress=False,
                      workers=None, backend="ray")  # fmt: skip
    assert ray.is_initialized()  # not this run's to shut down
    assert on_ray["timing"]["workers"] == 2  # one actor per CPU
    assert bare(on_ray) == bare(serial)
    # A third actor would never get a CPU and its episodes would wait forever: refused instead.
    out = tmp_path / "out"
    argv = [*ARGV, "--config", str(config_file), "--backend", "ray", "--workers", "3", "--out", str(out)]
    assert main(argv) == 2
    assert "--workers 3: the Ray cluster has 2 CPUs" in capsys.readouterr().err
    assert not out.exists() and ray.is_initialized()


def closed_port() -> int:
    """A local TCP port nothing listens on (just released by the OS)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    ("address", "message"),
    [("127.0.0.1:{port}", "no Ray cluster answers there (Connection refused)"),
     ("ray://127.0.0.1:{port}", "no Ray cluster answers there (Connection refused)"),
     ("no-such-host.invalid:6379", "no Ray cluster answers there"),
     ("HEAD", "expected HOST:PORT"), ("HEAD:port", "expected HOST:PORT"), ("HEAD:0", "expected HOST:PORT")],
)  # fmt: skip
def test_a_bad_address_is_one_error_line_naming_it(address, message, tmp_path, capsys) -> None:
    address = address.format(port=closed_port())
    out = tmp_path / "out"
    argv = ["evaluate", "--policies", "argmin", "--backend", "ray", "--address", address, "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"gait-env: error: --address {address}: ") and err.count("\n") == 1
    assert message in err
    assert not out.exists() and not ray.is_initialized()


def test_an_actor_on_a_node_with_other_gait_env_code_says_so_and_builds_nothing() -> None:
    worker_args = pickle.dumps(("GaitTransition-v1", {"config": SHORT}, parse_policies("argmin")))
    assert EpisodeActor(worker_args, code_fingerprint()).problem() is None
    other = EpisodeActor(worker_args, ("0" * 16, "/elsewhere/gait_env"))
    problem = other.problem()
    assert problem.startswith("the Ray worker on ") and "\n" not in problem
    assert "other gait_env code" in problem and "/elsewhere/gait_env" in problem
    assert other.worker is None


def test_an_actor_whose_worker_args_do_not_unpickle_says_so_in_one_line() -> None:
    """As on a node without gait_env: the specs, pickled by reference, name a missing module."""
    missing = b"cgait_env_not_installed\nPolicySpec\n."  # pickle protocol 0: a global's reference
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(missing)
    actor = EpisodeActor(missing, code_fingerprint())
    problem = actor.problem()
    assert problem.startswith("the Ray worker on ") and "\n" not in problem
    assert "cannot import gait_env (No module named 'gait_env_not_installed')" in problem
    assert actor.worker is None


def test_a_copy_of_the_packages_has_the_same_fingerprint(tmp_path) -> None:
    """As a wheel installs them: real folders (gait_env/configs is a link in the checkout)."""
    import baselines
    import gait_env

    for package in (gait_env, baselines):
        source = Path(package.__file__).parent
        shutil.copytree(source, tmp_path / source.name, ignore=shutil.ignore_patterns("__pycache__"))
    assert not (tmp_path / "gait_env" / "configs").is_symlink()
    code = "from baselines.evaluation.ray_actor import code_fingerprint; print(code_fingerprint()[0])"
    environ = {**os.environ, "PYTHONPATH": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=environ, capture_output=True,
                          text=True, check=True, timeout=120)  # fmt: skip
    assert done.stdout.strip() == code_fingerprint()[0]
