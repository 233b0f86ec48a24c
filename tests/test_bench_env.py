"""Tests of the env throughput bench (:mod:`gait_env.envs.bench_env`); no timings are asserted."""

from __future__ import annotations

import numpy as np
import pytest

from gait_env.envs.bench_env import env_bench, sync_ratio_bound


def test_sync_ratio_bound_is_the_work_over_the_slowest_workers_time():
    # Even steps parallelize fully; one worker idle half the time caps the speedup at 1.5.
    assert sync_ratio_bound(np.array([[1.0, 1.0], [2.0, 2.0]])) == pytest.approx(2.0)
    assert sync_ratio_bound(np.array([[2.0, 1.0], [1.0, 2.0]])) == pytest.approx(6.0 / 4.0)
    assert sync_ratio_bound(np.array([[3.0, 0.0]])) == pytest.approx(1.0)


def test_every_variant_of_the_bench_sees_the_same_episodes():
    pytest.importorskip("stable_baselines3")
    result = env_bench(decisions=4, rounds=1)
    assert result["env_vec_same_episodes"] is True
    assert result["env_workload"]["decisions"] == 4
    for key in ("env_decisions_per_s", "env_subproc2_decisions_per_s", "env_async2_decisions_per_s"):
        assert result[key] > 0
    assert 1.0 <= result["env_sync2_ratio_bound"] <= 2.0
