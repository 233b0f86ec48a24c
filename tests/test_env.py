"""Contract tests of the GaitTransition env (short episodes, gaits that hold: trot <-> trot_running)."""

from __future__ import annotations

import dataclasses
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from rollouts import assert_same_rollouts, fixed_rollout
from short_env import SHORT

from gait_env.core.planning.candidates import CandidateMode, SpeedGaitSchedule, SwitchConfig
from gait_env.envs import ENV_IDS, register_envs
from gait_env.envs.env_config import DEFAULT_ENV_CONFIG_FILE, EnvConfig, load_env_config
from gait_env.envs.env_spaces import normalized_costs
from gait_env.envs.episodes import EpisodeConfig, generate_profile, speed_bands
from gait_env.envs.gait_transition import GaitTransitionEnv
from gait_env.errors import ConfigError
from gait_env.sim.headless_gl import HEADLESS_BACKENDS, loadable_backends

TIMING_KEYS = ("mpc_ms_median", "step_wall_ms", "candidate_eval_ms")


def make_short(**kwargs) -> GaitTransitionEnv:
    return GaitTransitionEnv(SHORT, **kwargs)


def make_short_blind() -> GaitTransitionEnv:
    return GaitTransitionEnv(SHORT, observe_costs=False)


def rollout(env, seed: int, actions=(3, 7, 0, 5, 9, 1)):
    """(observations, rewards, infos) of one episode with a fixed action sequence."""
    return fixed_rollout(env, seed, actions)


def test_registration_and_make():
    register_envs()
    register_envs()  # idempotent
    for env_id in ENV_IDS:
        spec = gymnasium.spec(env_id)
        assert spec.max_episode_steps is not None and spec.max_episode_steps > 0
    env = gymnasium.make("gait_env.envs:GaitTransitionBlind-v1", config=SHORT)
    assert env.unwrapped.observation_space.shape[0] < make_short().observation_space.shape[0]
    env.close()


def test_gymnasium_check_env():
    from gymnasium.utils.env_checker import check_env

    check_env(make_short(), skip_render_check=True)


def test_sb3_check_env():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(make_short(), warn=True)
    sb3_checker.check_env(make_short_blind(), warn=True)


def test_same_seed_same_episode():
    first, second = rollout(make_short(), 5), rollout(make_short(), 5)
    assert len(first[0]) == len(second[0]) >= 2
    assert_same_rollouts(first, second)
    other = rollout(make_short(), 6)
    assert not np.array_equal(first[0][0], other[0][0])


def test_reset_again_replays_the_episode():
    env = make_short()
    first = rollout(env, 11)
    again = rollout(env, 11)
    assert first[1] == again[1]


def test_reward_is_the_sum_of_its_terms_and_info_is_complete():
    env = make_short(record_timing=True)
    _observations, rewards, infos = rollout(env, 2)
    for reward, info in zip(rewards, infos[1:], strict=True):
        terms = info["reward_tracking"] + info["reward_force"] + info["reward_fall"]
        assert reward == pytest.approx(terms, rel=1e-12, abs=1e-12)
        assert info["reward_tracking"] <= 0 and info["reward_force"] < 0
        assert info["reward_tracking"] == pytest.approx(-info["cost_tracking"])
        for key in (
            "chosen_phase",
            "cost_of_transport",
            "mpc_failures",
            "mpc_solves",
            "energy_j",
            *TIMING_KEYS[:2],
        ):
            assert key in info, key
    assert infos[0]["decision"] and infos[0]["candidate_costs"].shape == (SHORT.num_candidates,)
    assert "candidate_eval_ms" in infos[0]


def test_truncated_at_the_profile_end_or_terminated_on_a_fall():
    env = make_short()
    for seed in range(3):
        _, _, infos = rollout(env, seed)
        last = infos[-1]
        assert last["profile_end"] or last["fell"]
        assert not last["decision"]
        if not last["fell"]:
            assert last["time_s"] == pytest.approx(SHORT.episode.duration_s, abs=0.03)


def test_observation_in_space_and_not_shared():
    env = make_short()
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    costs = obs[-SHORT.num_candidates :]
    assert costs.min() == 0.0 and costs.max() == pytest.approx(1.0)
    obs2, *_ = env.step(0)
    assert env.observation_space.contains(obs2)
    assert not np.shares_memory(obs, obs2)
    blind = make_short_blind()
    assert blind.observation_space.shape[0] == env.observation_space.shape[0] - SHORT.num_candidates
    obs_b, info_b = blind.reset(seed=0)
    assert blind.observation_space.contains(obs_b)
    np.testing.assert_array_equal(obs_b, obs[: -SHORT.num_candidates])
    assert "candidate_costs" not in info_b


@pytest.mark.parametrize("action", [-1, 10, 2.0, "3", np.array([1, 2]), True])
def test_invalid_action_is_a_clear_error(action):
    env = make_short()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"invalid action .*\[0, 9\]"):
        env.step(action)


def test_step_after_the_end_needs_a_reset():
    env = make_short()
    rollout(env, 0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_pickles():
    env = make_short()
    clone = pickle.loads(pickle.dumps(env))
    assert clone.config == env.config
    a, b = rollout(env, 4), rollout(clone, 4)
    assert a[1] == b[1]


def test_snapshot_restore_replays_bit_for_bit():
    env = make_short()
    env.reset(seed=3)
    cost = env.rollout_cost(4)
    _obs, reward, *_ = env.step(4)
    assert -reward == pytest.approx(cost, rel=1e-12)


def test_sb3_subproc_vec_env():
    vec_env_module = pytest.importorskip("stable_baselines3.common.vec_env")
    vec = vec_env_module.SubprocVecEnv([make_short, make_short])
    try:
        vec.seed(0)
        obs = vec.reset()
        assert obs.shape == (2, *make_short().observation_space.shape)
        for _ in range(4):
            obs, rewards, _dones, _infos = vec.step(np.array([1, 8]))
        assert np.all(np.isfinite(rewards))
    finally:
        vec.close()


def test_gymnasium_async_vector_env():
    vec = gymnasium.vector.AsyncVectorEnv([make_short, make_short_blind][:1] * 2)
    try:
        obs, _ = vec.reset(seed=[0, 1])
        assert obs.shape[0] == 2
        for _ in range(4):
            obs, rewards, _terminated, _truncated, _ = vec.step(np.array([2, 5]))
        assert np.all(np.isfinite(rewards))
    finally:
        vec.close()


VEC_SEEDS = (0, 1)
VEC_ACTIONS = np.array([[3, 8], [0, 5], [9, 1], [4, 4], [7, 2], [2, 6], [5, 0], [1, 9], [6, 3], [8, 7]])


def in_process_streams(make, seeds=VEC_SEEDS, actions=VEC_ACTIONS):
    """(steps, n) observations and rewards of n envs stepped one after the other in this process,
    reset on an episode's end the way SB3's vec envs (and gymnasium's same-step autoreset) do:
    the first reset with its seed, the later ones continuing the env's own generator."""
    envs = [gymnasium.wrappers.TimeLimit(make(), 64) for _ in seeds]
    observations, rewards, ends = [], [], 0
    first = [env.reset(seed=seed)[0] for env, seed in zip(envs, seeds, strict=True)]
    for row in actions:
        obs_row, reward_row = [], []
        for env, action in zip(envs, row, strict=True):
            obs, reward, terminated, truncated, _ = env.step(int(action))
            if terminated or truncated:
                obs, _ = env.reset()
                ends += 1
            obs_row.append(obs)
            reward_row.append(reward)
        observations.append(obs_row)
        rewards.append(reward_row)
    return np.array(first), np.array(observations), np.array(rewards), ends


def test_vec_env_workers_give_the_in_process_episodes_bit_for_bit():
    vec_env_module = pytest.importorskip("stable_baselines3.common.vec_env")
    first, expected_obs, expected_rewards, ends = in_process_streams(make_short)
    assert ends >= 1, "the actions should cross an episode's end (an autoreset) in some env"
    sb3 = vec_env_module.SubprocVecEnv([make_short, make_short])
    try:
        sb3.seed(VEC_SEEDS[0])
        assert np.array_equal(sb3.reset(), first)
        for k, row in enumerate(VEC_ACTIONS):
            obs, rewards, _dones, _infos = sb3.step(row)
            assert np.array_equal(obs, expected_obs[k]), k
            assert np.array_equal(rewards, expected_rewards[k].astype(rewards.dtype)), k
    finally:
        sb3.close()
    same_step = gymnasium.vector.AutoresetMode.SAME_STEP
    gym_vec = gymnasium.vector.AsyncVectorEnv([make_short, make_short], autoreset_mode=same_step)
    try:
        obs, _ = gym_vec.reset(seed=list(VEC_SEEDS))
        assert np.array_equal(obs, first)
        for k, row in enumerate(VEC_ACTIONS):
            obs, rewards, _terminated, _truncated, _ = gym_vec.step(row)
            assert np.array_equal(obs, expected_obs[k]), k
            assert np.array_equal(rewards, expected_rewards[k]), k
    finally:
        gym_vec.close()


class ThreadRecordingEnv(GaitTransitionEnv):
    """The short env, reporting in ``info`` the most threads any BLAS/OpenMP pool had mid-step."""

    def _interval_info(self, interval):
        from threadpoolctl import threadpool_info

        info = super()._interval_info(interval)
        info["pool_threads"] = max(lib["num_threads"] for lib in threadpool_info())
        return info


def make_two_thread_worker() -> ThreadRecordingEnv:
    """A worker whose process asks every pool for two threads, as numpy does on two cores."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(2)
    return ThreadRecordingEnv(SHORT)


def test_the_env_steps_at_one_blas_thread_in_a_worker_and_restores_the_callers():
    from threadpoolctl import threadpool_info, threadpool_limits

    vec_env_module = pytest.importorskip("stable_baselines3.common.vec_env")
    vec = vec_env_module.SubprocVecEnv([make_two_thread_worker])
    try:
        vec.seed(0)
        vec.reset()
        _obs, _rewards, _dones, infos = vec.step(np.array([4]))
        assert infos[0]["pool_threads"] == 1
    finally:
        vec.close()
    env = ThreadRecordingEnv(SHORT)
    with threadpool_limits(2):
        env.reset(seed=0)
        *_, info = env.step(4)
        assert info["pool_threads"] == 1
        assert max(lib["num_threads"] for lib in threadpool_info()) == 2


def test_profiles_cross_a_threshold_every_episode():
    bands = speed_bands(SpeedGaitSchedule().upper_speeds_m_s, 0.1, EpisodeConfig())
    for seed in range(50):
        profile = generate_profile(np.random.default_rng(seed), bands, EpisodeConfig(), 2.0)
        assert len(set(profile.bands.tolist())) >= 2
        assert profile.times_s[-1] >= profile.duration_s
        assert np.all(np.diff(profile.times_s) >= 0)
        vx = profile.values[:, 0]
        assert np.all((vx >= bands[profile.bands, 0]) & (vx <= bands[profile.bands, 1]))


def test_normalized_costs():
    np.testing.assert_allclose(
        normalized_costs(np.array([2.0, 4.0, np.inf, 3.0])), [0.0, 1.0, 1.0, 0.5], atol=1e-8
    )
    np.testing.assert_array_equal(normalized_costs(np.full(3, np.inf)), np.ones(3))


def test_config_file_holds_the_defaults_and_errors_name_the_key(tmp_path):
    assert load_env_config(DEFAULT_ENV_CONFIG_FILE) == EnvConfig()
    bad = tmp_path / "env.yaml"
    bad.write_text("episode:\n  duration_s: 1.0e9\n")
    with pytest.raises(ConfigError, match=r"env.yaml.*duration_s"):
        load_env_config(bad)
    bad.write_text("episod: {}\n")
    with pytest.raises(ConfigError, match="episod"):
        load_env_config(bad)
    with pytest.raises(ConfigError, match="too short"):
        GaitTransitionEnv(SHORT, episode_s=1.0)
    with pytest.raises(ConfigError, match="grid"):
        dataclasses.replace(SHORT, transition=SwitchConfig(candidates=CandidateMode.OFFSETS))


def test_constructor_overrides():
    env = GaitTransitionEnv(SHORT, grid_size=6, episode_s=4.0)
    assert env.action_space.n == 6 and env.config.episode.duration_s == 4.0
    _obs, info = env.reset(seed=0)
    assert info["candidate_phases"].shape == (6,)


@pytest.mark.parametrize("backend", ["auto", *HEADLESS_BACKENDS])
def test_rgb_array_rendering_headless(backend: str):
    """Offscreen rendering in a fresh interpreter (MuJoCo reads MUJOCO_GL at import), with the
    backend gait_env picks ("auto": MUJOCO_GL unset, no display) and with each one set by hand."""
    loadable = loadable_backends()
    if not (loadable if backend == "auto" else backend in loadable):
        what = "headless backend" if backend == "auto" else backend
        pytest.skip(f"no {what} loads here (without one: test_headless_gl)")
    code = textwrap.dedent(
        f"""
        import os, sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from test_env import make_short
        env = make_short(render_mode="rgb_array")
        env.reset(seed=0)
        frames = []
        env.unwrapped.set_frame_callback(lambda e: frames.append(e.render()))
        env.step(0)
        frame = env.render()
        assert frame.shape == (360, 480, 3) and frame.dtype.name == "uint8", frame.shape
        assert frame.std() > 5, "blank frame"
        assert len(frames) > 3
        env.close(); env.close()
        print("ok", os.environ["MUJOCO_GL"], len(frames))
        """
    )
    environ = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    if backend != "auto":
        environ["MUJOCO_GL"] = backend
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environ)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.split()[:2] == ["ok", loadable[0] if backend == "auto" else backend]


def test_a_fall_costs_its_penalty_plus_the_profile_time_left():
    env = make_short()
    env.reset(seed=3)
    # Knock the robot over: roll the trunk by 80 degrees; the next interval ends in a fall.
    qpos, qvel = env.robot.get_state()
    qpos[3:7] = [np.cos(0.7), np.sin(0.7), 0.0, 0.0]
    env.robot.set_state(qpos, qvel)
    time_left_s = env.profile.duration_s - env.robot.time
    _, reward, terminated, _, info = env.step(0)
    assert terminated and info["fell"]
    cfg = env.config.reward
    # The fall is seen within a few MPC steps of the push, so the time left is nearly the same.
    expected = -(cfg.fall_penalty + cfg.fall_penalty_per_s * time_left_s)
    assert info["reward_fall"] == pytest.approx(expected, abs=cfg.fall_penalty_per_s * 0.2)
    assert reward == pytest.approx(info["reward_tracking"] + info["reward_force"] + info["reward_fall"])
    env.close()


def test_a_fall_before_the_first_decision_pays_the_fall_penalty(monkeypatch):
    """An episode that ends in a fall before any decision must not score 0 (better than running on)."""
    import gait_env.control.closed_loop as module

    monkeypatch.setattr(module, "fall_reason", lambda robot: "tilt")
    env = make_short()
    _obs, info = env.reset(seed=0)
    assert info["decision"] is False
    _, reward, terminated, truncated, info = env.step(0)
    cfg = env.config.reward
    expected = -(cfg.fall_penalty + cfg.fall_penalty_per_s * SHORT.episode.duration_s)
    assert terminated and not truncated and info["fell"] and info["fall_reason"] == "tilt"
    assert reward == pytest.approx(expected) and info["reward_fall"] == pytest.approx(expected)
    assert reward == pytest.approx(info["reward_tracking"] + info["reward_force"] + info["reward_fall"])
    assert info["candidate_failures"] == 0


def test_unsupported_reset_options_raise_and_name_the_keys():
    env = make_short()
    with pytest.raises(ValueError, match="'start_speed'"):
        env.reset(seed=0, options={"start_speed": 1.0})
    env.reset(seed=0, options={})  # nothing asked: fine (SB3's VecEnv passes {})
    env.reset(seed=0, options=None)


@pytest.mark.parametrize("grid_size", [2.7, 4.0, "6", True])
def test_a_non_integer_grid_size_raises(grid_size):
    with pytest.raises(ConfigError, match="grid_size"):
        GaitTransitionEnv(SHORT, grid_size=grid_size)
    assert GaitTransitionEnv(SHORT, grid_size=np.int64(4)).action_space.n == 4


def test_candidate_failures_are_counted_in_info(monkeypatch):
    from gait_env.core.mpc.daqp_dense import DaqpDense

    env = make_short()
    env.reset(seed=1)
    _, _, _, _, info = env.step(0)
    assert info["candidate_failures"] == 0
    # The blind env evaluates the candidates on request: ask once every QP fails.
    env = make_short_blind()
    _obs, info = env.reset(seed=1)
    assert info["decision"]
    monkeypatch.setattr(DaqpDense, "solve", lambda *a, **k: None)  # daqp, the default solver, fails
    assert np.isinf(env.candidate_costs()).all()
    _, _, _, _, info = env.step(0)
    assert info["candidate_failures"] == env.num_candidates


def test_a_bug_in_candidate_evaluation_raises_from_the_env(monkeypatch):
    from gait_env.core.planning.candidates import SharedCondensation

    def bug(*args, **kwargs):
        raise TypeError("a programming error")

    monkeypatch.setattr(SharedCondensation, "score", bug)  # all the candidates' QPs, together
    with pytest.raises(TypeError, match="programming error"):
        make_short().reset(seed=0)


def test_the_readme_states_the_fall_penalty_the_code_charges():
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    cfg = EnvConfig().reward
    stated = (
        f"on a fall, minus {cfg.fall_penalty:g} plus {cfg.fall_penalty_per_s:g} for every second "
        "of the command profile left"
    )
    assert stated in readme
