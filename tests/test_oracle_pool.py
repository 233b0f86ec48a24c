"""The oracle's tries over worker processes: the serial oracle's costs and choices to the bit."""

from __future__ import annotations

import json
import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from short_env import SHORT

from baselines.evaluation.evaluate import default_oracle_workers, evaluate, parse_policies, without_timings
from baselines.selection.oracle_pool import OraclePool, OracleWorkerError
from baselines.selection.selectors import OracleSelector, selector
from gait_env.cli import main
from gait_env.envs.gait_transition import GaitTransitionEnv
from gait_env.envs.portable_snapshot import export_snapshot, import_snapshot

WINDOW_S = 0.3  # short tries: the episode below takes a few seconds serial


def oracle_episode(workers: int, seed: int = 3) -> tuple[list[np.ndarray], list[int], list[float]]:
    """(each decision's realized costs (K,), the actions, the rewards) of one SHORT episode."""
    env = GaitTransitionEnv(SHORT)
    costs, actions, rewards = [], [], []
    with OracleSelector(env, window_s=WINDOW_S, workers=workers) as oracle:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            action, _ = oracle.predict(obs)
            if oracle.last_costs is not None:
                costs.append(oracle.last_costs.copy())
            obs, reward, terminated, truncated, _ = env.step(action)
            actions.append(int(action))
            rewards.append(float(reward))
            done = terminated or truncated
    return costs, actions, rewards


def test_a_portable_snapshot_continues_bit_for_bit_in_another_env() -> None:
    source, other = GaitTransitionEnv(SHORT), GaitTransitionEnv(SHORT)
    other.reset(seed=99)  # a history of its own: none of it may leak into the tries
    source.reset(seed=5)
    source.step(2)  # a decision past the first: a switch behind it, stats in the controller
    portable = pickle.loads(pickle.dumps(export_snapshot(source.snapshot(), source.robot)))
    assert len(portable.controller) < 64_000  # the MPC's tables stay home
    other.restore(import_snapshot(portable, other.robot, mujoco.MjData(other.robot.model)))
    expected = [source.rollout_cost(k, WINDOW_S) for k in range(source.num_candidates)]
    assert [other.rollout_cost(k, WINDOW_S) for k in range(other.num_candidates)] == expected


def test_the_parallel_oracle_gives_the_serial_oracles_costs_and_choices() -> None:
    serial, parallel = oracle_episode(1), oracle_episode(2)
    assert len(serial[0]) == len(parallel[0]) >= 2
    for one, two in zip(serial[0], parallel[0], strict=True):
        assert one.tobytes() == two.tobytes()  # exactly: every bit, inf included
    assert serial[1] == parallel[1] and serial[2] == parallel[2]


def test_a_dead_worker_is_a_clear_error_and_the_pool_closes() -> None:
    env = GaitTransitionEnv(SHORT)
    env.reset(seed=3)
    snapshot = export_snapshot(env.snapshot(), env.robot)
    pool = OraclePool(env.config, 2)
    try:
        assert pool.rollout_costs(snapshot, [0, 1], 0.05).shape == (2,)
        os.kill(next(iter(pool._executor._processes)), signal.SIGKILL)
        with pytest.raises(OracleWorkerError, match="died"):
            pool.rollout_costs(snapshot, range(env.num_candidates), 0.05)
        assert pool.closed
        with pytest.raises(OracleWorkerError, match="closed"):
            pool.rollout_costs(snapshot, [0], 0.05)
    finally:
        pool.close()
    assert not multiprocessing.active_children()


def test_bad_worker_counts_are_refused() -> None:
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="at least 1"):
            selector("oracle", workers=bad)
    with pytest.raises(ValueError, match="at least 2"):
        OraclePool(SHORT, 1)


def test_the_default_leaves_the_oracle_serial_when_the_episodes_use_every_core(monkeypatch) -> None:
    monkeypatch.setattr("baselines.evaluation.evaluate.available_cores", lambda: 2)
    assert default_oracle_workers(1) == 2
    assert default_oracle_workers(2) == default_oracle_workers(3) == 1
    assert default_oracle_workers(1, backend="ray") == 1


# The shortest episodes SHORT allows: two decisions each.
EVAL_KWARGS = {"config": SHORT, "episode_s": 1.8}


@pytest.fixture(scope="module")
def serial_evaluation() -> dict:
    return evaluate(parse_policies("oracle"), episodes=2, seed=100, env_kwargs=EVAL_KWARGS, progress=False)


def test_evaluate_with_oracle_workers_gives_the_serial_results_and_leaves_no_process(
    serial_evaluation,
) -> None:
    pooled = evaluate(
        parse_policies("oracle"),
        episodes=2,
        seed=100,
        env_kwargs=EVAL_KWARGS,
        progress=False,
        oracle_workers=2,
    )
    assert serial_evaluation["policies"]["oracle"]["summary"]["decisions"] >= 2
    assert (serial_evaluation["timing"]["oracle_workers"], pooled["timing"]["oracle_workers"]) == (1, 2)
    assert json.dumps(without_timings(pooled), sort_keys=True) == json.dumps(
        without_timings(serial_evaluation), sort_keys=True
    )
    assert not multiprocessing.active_children()  # the oracle's pool went with its worker


def test_oracle_pools_inside_episode_workers_give_the_serial_results_and_let_them_exit(
    serial_evaluation,
) -> None:
    # Each episode worker keeps its oracle (and its pool) for all its episodes; when the episode
    # pool shuts down, those workers must close their own pools before their exit joins the
    # children (it hung once). In a child process, so that a hang fails the test, not the run.
    code = (
        "import json, sys\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_oracle_pool import EVAL_KWARGS\n"
        "from baselines.evaluation.evaluate import evaluate, parse_policies, without_timings\n"
        "result = evaluate(parse_policies('oracle'), episodes=2, seed=100, env_kwargs=EVAL_KWARGS,\n"
        "                  progress=False, workers=2, oracle_workers=2)\n"
        "assert result['timing']['oracle_workers'] == 2\n"
        "print(json.dumps(without_timings(result), sort_keys=True))\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = child.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)  # the child and every worker under it
        child.communicate()
        pytest.fail("evaluate --workers 2 --oracle-workers 2 did not finish in 300 s")
    assert child.returncode == 0, err
    assert out.strip() == json.dumps(without_timings(serial_evaluation), sort_keys=True)


def test_the_command_refuses_a_bad_oracle_worker_count(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["evaluate", "--oracle-workers", "0", "--out", str(out)]) == 2
    assert "--oracle-workers must be at least 1" in capsys.readouterr().err
    assert not out.exists()


def test_the_oracle_bench_times_both_oracles_at_the_same_decisions() -> None:
    from gait_env.bench.oracle_timing import oracle_bench

    result = oracle_bench(decisions=2, config=SHORT, window_s=0.1)
    bench = result["oracle_bench"]
    assert bench["same_costs"] and len(bench["serial_s"]) == len(bench["pooled_s"]) == 2
    for key in ("oracle_serial_s_per_decision", "oracle_workers2_s_per_decision", "oracle_workers2_speedup"):
        assert result[key] > 0  # figures only: no timing is asserted
    assert len(bench["load_average"]) == 2 and not multiprocessing.active_children()
