"""``gait-env trace`` and :mod:`gait_env.studies.episode_trace`: every leg tick sampled, the episode
unchanged by the sampling, the MPC's forces inside its friction pyramid, and one-line errors."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from short_env import SHORT

from baselines.evaluation.evaluate import make_policy, parse_policies
from gait_env.cli import main
from gait_env.envs import register_envs
from gait_env.studies.episode_trace import TRACE_FPS, friction_use, record_episode

SEED = 4


def _env(fps: float) -> gymnasium.Env:
    register_envs()
    return gymnasium.make("GaitTransition-v1", config=replace(SHORT, render=replace(SHORT.render, fps=fps)))


def _argmin_actions(env: gymnasium.Env) -> tuple[list[int], list[float], float]:
    """An independent rollout: argmin's actions, the decision times and the return."""
    _obs, info = env.reset(seed=SEED)
    actions, times, total, done = [], [], 0.0, False
    while not done:
        action = int(np.argmin(info["candidate_costs"])) if info["decision"] else 0
        if info["decision"]:
            actions.append(action)
            times.append(info["time_s"])
        _obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        done = terminated or truncated
    return actions, times, total


def test_trace_samples_every_tick_and_leaves_the_episode_as_it_is() -> None:
    env = _env(TRACE_FPS)
    trace = record_episode(env, make_policy(parse_policies("argmin")[0], env), SEED)
    env.close()
    # One sample per 2 ms leg tick, from the first to the episode's end (the MPC step at or
    # just after its duration, 0.026 s).
    np.testing.assert_allclose(np.diff(trace.time_s), 0.002, atol=1e-9)
    assert trace.time_s[-1] == pytest.approx(SHORT.episode.duration_s, abs=0.026) or trace.fell
    # The same decisions as a rollout without a frame callback (30 frames a second, unused).
    plain = _env(30.0)
    actions, times, _ = _argmin_actions(plain)
    plain.close()
    assert [d.time_s for d in trace.decisions] == pytest.approx(times)
    phases = [d.phase for d in trace.decisions]
    assert phases == pytest.approx([(a / 10) for a in actions])
    assert trace.decisions, "the short env's episodes always decide"
    n = len(trace.time_s)
    assert trace.planned.shape == trace.touching.shape == (n, 4) and trace.forces_n.shape == (n, 4, 3)
    # Invariants the controller keeps: forces inside the MPC's pyramid (world axes), torques
    # within their limits (clipped into ctrl).
    assert np.nanmax(trace.friction_use) <= 1.0 + 1e-6
    assert trace.torque_use.max() <= 1.0 + 1e-9
    assert np.isfinite(trace.friction_use).any()
    window = trace.window(trace.time_s[-1] - 0.5, trace.time_s[-1])
    assert 240 <= len(window.time_s) <= 251 and window.time_s[0] >= trace.time_s[-1] - 0.5


def test_friction_use_is_the_pyramids_share() -> None:
    forces = np.array([[[4.0, -2.0, 20.0], [0.0, 0.0, 0.0], [-8.0, 8.0, 20.0], [1.0, 0.0, 0.5]]])
    use = friction_use(forces, 0.4)
    np.testing.assert_allclose(use[0, [0, 2]], [0.5, 1.0])
    assert np.isnan(use[0, 1]) and np.isnan(use[0, 3])  # no force; under 1 N


def test_trace_command_writes_json_and_figure(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "trace"
    assert main(["trace", "--seed", "1", "--window", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    data = json.loads((out / "trace.json").read_text())
    assert (out / "trace.png").stat().st_size > 0
    times = np.array(data["time_s"])
    assert times[-1] - times[0] <= 1.0 + 1e-9 and len(times) >= 490
    assert data["policy"] == "argmin" and data["seed"] == 1 and data["decisions"]
    assert {"planned", "touching", "friction_use", "torque_use", "rpy_deg", "fell"} <= set(data)
    assert "wrote" in printed and "decisions" in printed


@pytest.mark.parametrize(
    ("extra", "named"),
    [(["--window", "0"], "--window"), (["--seed", "-1"], "--seed"), (["--policy", "nope"], "nope")],
)
def test_trace_bad_input_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], named: str
) -> None:
    out = tmp_path / "trace"
    assert main(["trace", *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err
    assert not out.exists()
