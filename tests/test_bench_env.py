"""Tests of the env throughput bench (:mod:`gait_env.envs.bench_env`); no timings are asserted."""

from __future__ import annotations

import numpy as np
import pytest

from gait_env.envs.bench_env import env_bench, sync_ratio_bound


def test_sync_ratio_bound_is_the_work_over_the_least_makespan():
    # 2 workers on 2 cores: even steps parallelize fully; one worker idle half the time caps it at 1.5.
    assert sync_ratio_bound(np.array([[1.0, 1.0], [2.0, 2.0]]), 2, 2) == pytest.approx(2.0)
    assert sync_ratio_bound(np.array([[2.0, 1.0], [1.0, 2.0]]), 2, 2) == pytest.approx(6.0 / 4.0)
    assert sync_ratio_bound(np.array([[3.0, 0.0]]), 2, 2) == pytest.approx(1.0)
    # Streams run 2 at a time: groups (0, 1) and (2, 3), each waiting for its slower worker.
    assert sync_ratio_bound(np.array([[2.0, 1.0, 1.0, 1.0]]), 2, 2) == pytest.approx(5.0 / 3.0)
    # 4 workers on 2 cores: a step lasts max(work / 2, longest step).
    assert sync_ratio_bound(np.array([[2.0, 1.0, 1.0, 1.0]]), 4, 2) == pytest.approx(5.0 / 2.5)
    assert sync_ratio_bound(np.array([[4.0, 1.0, 1.0, 0.0]]), 4, 2) == pytest.approx(6.0 / 4.0)
    # On one core nothing runs in parallel.
    assert sync_ratio_bound(np.array([[2.0, 1.0, 1.0, 1.0]]), 4, 1) == pytest.approx(1.0)


def test_every_variant_of_the_bench_sees_the_same_episodes():
    pytest.importorskip("stable_baselines3")
    result = env_bench(decisions=8, rounds=1)
    assert result["env_vec_same_episodes"] is True
    assert result["env_workload"]["decisions"] == 8
    for name in ("", "_subproc2", "_async2", "_subproc4"):
        assert result[f"env{name}_decisions_per_s"] > 0
    assert 1.0 <= result["env_sync2_ratio_bound"] <= 2.0
    assert result["env_sync2_ratio_bound"] <= result["env_sync4_ratio_bound"] + 1e-12
    # Every variant reports the cores its processes used (main + workers, from /proc on Linux).
    assert set(result["env_cores_used"]) == {"one", "subproc2", "async2", "subproc4"}
    assert all(used > 0 for used in result["env_cores_used"].values())
