"""``evaluate --workers N``: the results of one worker, seed for seed, timings aside; bad values refused."""

from __future__ import annotations

import json

import pytest
import yaml
from short_env import SHORT

from baselines.evaluation.evaluate import TIMING_KEYS, evaluate, parse_policies, without_timings
from gait_env.cli import main
from gait_env.config_loader import to_dict


@pytest.fixture(scope="module")
def one_and_two() -> tuple[dict, dict]:
    specs = parse_policies("argmin,random")
    runs = [
        evaluate(specs, episodes=2, seed=100, env_kwargs={"config": SHORT}, progress=False, workers=n)
        for n in (1, 2)
    ]
    return runs[0], runs[1]


def test_two_workers_give_the_results_of_one(one_and_two) -> None:
    one, two = one_and_two
    assert (one["timing"]["workers"], two["timing"]["workers"]) == (1, 2)
    assert one["timing_keys"] == two["timing_keys"] == list(TIMING_KEYS)
    bare_one, bare_two = (json.dumps(without_timings(r), sort_keys=True) for r in (one, two))
    assert bare_one == bare_two
    for result in (one, two):
        assert list(result["policies"]) == ["argmin", "random"]
        for entry in result["policies"].values():
            assert [e["seed"] for e in entry["episodes"]] == [100, 101]  # by seed, not completion
            assert all(e["decisions"] >= 1 for e in entry["episodes"])


def test_without_timings_drops_only_the_timings(one_and_two) -> None:
    one, _ = one_and_two
    bare = without_timings(one)
    assert "timing" not in bare and "timing" in one
    summary, episode = bare["policies"]["argmin"]["summary"], bare["policies"]["argmin"]["episodes"][0]
    assert not set(TIMING_KEYS) & (set(summary) | set(episode))
    assert {"return", "tracking_cost", "falls", "actions"} <= set(episode)


def test_the_command_runs_with_two_workers(tmp_path) -> None:
    config = tmp_path / "short.yaml"
    config.write_text(yaml.safe_dump(to_dict(SHORT)))
    out = tmp_path / "eval"
    argv = ["evaluate", "--policies", "argmin", "--episodes", "2", "--seed", "100", "--config", str(config)]
    assert main([*argv, "--workers", "2", "--no-progress", "--out", str(out)]) == 0
    data = json.loads((out / "evaluation.json").read_text())
    assert data["timing"]["workers"] == 2 and data["seeds"] == [100, 101]


@pytest.mark.parametrize(
    ("value", "message"),
    [("0", "--workers must be at least 1"), ("-2", "--workers must be at least 1"),
     ("1.5", "invalid int value"), ("two", "invalid int value")],
)  # fmt: skip
def test_bad_workers_are_a_usage_error_and_write_nothing(value, message, tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["evaluate", "--policies", "argmin", "--workers", value, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gait-env: error:") and message in err
    assert not out.exists()


def test_evaluate_refuses_a_bad_worker_count() -> None:
    with pytest.raises(ValueError, match="--workers"):
        evaluate(parse_policies("argmin"), episodes=1, workers=0, progress=False)


def test_a_ppo_policy_loads_in_every_worker(tmp_path) -> None:
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium

    env = gymnasium.make("gait_env:GaitTransition-v1", config=SHORT)
    sb3.PPO("MlpPolicy", env, n_steps=8, batch_size=8, seed=0, device="cpu").save(tmp_path / "model.zip")
    env.close()
    specs = parse_policies(f"argmin,ppo:{tmp_path / 'model.zip'}")
    one, two = (
        evaluate(specs, episodes=1, seed=200, env_kwargs={"config": SHORT}, progress=False, workers=n)
        for n in (1, 2)
    )  # two jobs (argmin and ppo, one seed): two workers, each loading the model
    assert without_timings(one) == without_timings(two)
    assert one["policies"][specs[1].label]["summary"]["decisions"] >= 1


def test_address_needs_the_ray_backend(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["evaluate", "--policies", "argmin", "--address", "ray://x:1", "--out", str(out)]) == 2
    assert "--address is for --backend ray" in capsys.readouterr().err
    assert main(["evaluate", "--policies", "argmin", "--backend", "dask", "--out", str(out)]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert not out.exists()


def test_the_ray_backend_without_ray_is_a_usage_error(tmp_path, capsys) -> None:
    import importlib.util

    if importlib.util.find_spec("ray") is not None:
        pytest.skip("ray is installed")
    out = tmp_path / "out"
    assert main(["evaluate", "--policies", "argmin", "--backend", "ray", "--out", str(out)]) == 2
    assert "pip install gait_env[ray]" in capsys.readouterr().err
    assert not out.exists()
