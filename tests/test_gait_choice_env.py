"""Contract tests of the GaitChoice env (short episodes through ``episode_s``)."""

from __future__ import annotations

import pickle

import gymnasium
import numpy as np
import pytest
from rollouts import assert_same_rollouts, fixed_rollout

from gait_env.envs import CHOICE_ENV_IDS, register_envs
from gait_env.envs.choice.choice_spaces import KEEP
from gait_env.envs.choice.gait_choice import GaitChoiceEnv
from gait_env.envs.choice.gait_choice_config import (
    CHOICE_GAITS,
    DEFAULT_ENERGY_WEIGHT,
    EnergyMeasure,
    GaitChoiceConfig,
    load_choice_config,
)
from gait_env.errors import ConfigError

SHORT_S = 2.0  # two simulated seconds: 8 decisions


def make_short(**kwargs) -> GaitChoiceEnv:
    return GaitChoiceEnv(episode_s=SHORT_S, **kwargs)


def rollout(env, seed: int, actions=(0, 2, 5, 0, 4, 1, 0)):
    """(observations, rewards, infos) of one episode with a fixed sequence of gait actions."""

    def to_action(action, k):
        return np.array([action, k % env.num_candidates]) if env.config.choose_phase else action

    return fixed_rollout(env, seed, actions, to_action)


def test_registration_spaces_and_defaults():
    register_envs()
    register_envs()  # idempotent
    for env_id in CHOICE_ENV_IDS:
        assert gymnasium.spec(env_id).max_episode_steps >= 47  # a 12 s episode's decisions
    full = gymnasium.make("GaitChoice-v1")
    blind = gymnasium.make("GaitChoiceBlind-v1")
    g = len(CHOICE_GAITS)
    assert full.observation_space.shape == (18 + 2 * g,)
    assert blind.observation_space.shape == (18 + g,)
    assert full.action_space == gymnasium.spaces.Discrete(1 + g)
    phased = GaitChoiceEnv(choose_phase=True)
    assert phased.action_space == gymnasium.spaces.MultiDiscrete([1 + g, 10])
    cfg = full.unwrapped.config
    assert (cfg.episode.speed_min_m_s, cfg.episode.speed_max_m_s) == (0.3, 3.5)
    assert cfg.decision_mpc_steps == 10 and cfg.reward.energy_measure is EnergyMeasure.MECHANICAL
    assert cfg.reward.effective_energy_weight == DEFAULT_ENERGY_WEIGHT[EnergyMeasure.MECHANICAL]
    bands = cfg.bands()
    assert bands[0, 0] == 0.3 and bands[-1, 1] == 3.5 and np.all(bands[1:, 0] == bands[:-1, 1])
    full.close()
    blind.close()


def test_gymnasium_check_env():
    from gymnasium.utils.env_checker import check_env

    check_env(make_short(), skip_render_check=True)
    check_env(make_short(choose_phase=True), skip_render_check=True)


def test_sb3_check_env():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(make_short(), warn=True)
    sb3_checker.check_env(make_short(observe_costs=False), warn=True)
    sb3_checker.check_env(make_short(choose_phase=True), warn=True)


def test_same_seed_same_episode_bit_for_bit():
    first, second = rollout(make_short(), 5), rollout(make_short(), 5)
    assert len(first[0]) == len(second[0]) >= 4
    assert_same_rollouts(first, second)
    env = make_short()
    again = rollout(env, 5)
    assert rollout(env, 5)[1] == again[1] == first[1]  # reset(seed) again replays it
    other = rollout(make_short(), 6)
    assert not np.array_equal(first[0][0], other[0][0])


def test_an_episode_does_not_depend_on_what_the_env_ran_before():
    """The first decision (t = 0, before any MPC step) scores its switches as in a fresh env: the
    scheduler's stance limit of the last episode is not carried over (seeds where it was)."""
    fresh_obs, fresh_info = make_short().reset(seed=30000001)
    env = make_short()
    rollout(env, 30000002)
    obs, info = env.reset(seed=30000001)
    np.testing.assert_array_equal(obs, fresh_obs)
    np.testing.assert_array_equal(info["candidate_costs"], fresh_info["candidate_costs"])
    np.testing.assert_array_equal(info["entry_phases"], fresh_info["entry_phases"])
    assert rollout(env, 30000001)[1] == rollout(make_short(), 30000001)[1]


def test_cadence_reward_terms_and_info():
    env = make_short()
    _, rewards, infos = rollout(env, 2)
    assert infos[0]["time_s"] == 0.0 and infos[0]["decision"]
    times = [info["time_s"] for info in infos]
    np.testing.assert_allclose(np.diff(times)[:-1], 0.26, atol=1e-9)
    weight = DEFAULT_ENERGY_WEIGHT[EnergyMeasure.MECHANICAL]
    for reward, info in zip(rewards, infos[1:], strict=True):
        terms = info["reward_tracking"] + info["reward_energy"] + info["reward_fall"]
        assert reward == pytest.approx(terms, rel=1e-12, abs=1e-12)
        assert info["reward_tracking"] == pytest.approx(-info["cost_tracking"])
        assert info["reward_energy"] == pytest.approx(-weight * info["energy_j"])
        assert info["joule_j"] > 0 and info["electrical_energy_j"] == pytest.approx(
            info["energy_j"] + info["joule_j"]
        )
        for key in ("chosen_gait", "switched", "chosen_phase", "chosen_predicted_cost", "cost_of_transport"):
            assert key in info, key
    # Electrical: the same episode (the reward does not steer it), the energy term with Joule losses.
    electric = make_short(energy_measure="electrical")
    _, _, infos_e = rollout(electric, 2)
    weight_e = DEFAULT_ENERGY_WEIGHT[EnergyMeasure.ELECTRICAL]
    for a, b in zip(infos[1:], infos_e[1:], strict=True):
        assert a["cost_tracking"] == b["cost_tracking"]
        assert b["reward_energy"] == pytest.approx(-weight_e * b["electrical_energy_j"])


def test_predicted_costs_in_observation_and_info():
    env = make_short()
    obs, info = env.reset(seed=3)
    g = env.num_gaits
    costs = info["candidate_costs"]
    assert costs.shape == (1 + g,) and np.all(np.isfinite(costs))
    current = env.current_gait_index
    assert costs[KEEP] == costs[1 + current]  # keep is a switch to the running gait
    np.testing.assert_array_equal(costs[1:], env.gait_costs())
    observed = obs[18 + g :]
    assert observed[int(np.argmin(costs[1:]))] == 0.0 and observed.max() == pytest.approx(1.0)
    phases = info["entry_phases"]
    assert phases[current] == -1.0 and np.all(np.delete(phases, current) >= 0.0)
    # Eq. 16's phase is taken on a switch, and its predicted cost is the observed one.
    target = (current + 1) % g
    _, _, _, _, step_info = env.step(1 + target)
    assert step_info["switched"] and step_info["switched_to"] == CHOICE_GAITS[target]
    assert step_info["chosen_phase"] == pytest.approx(phases[target])
    assert step_info["chosen_predicted_cost"] == pytest.approx(costs[1 + target])
    assert step_info["current_gait"] == CHOICE_GAITS[target]


def test_a_switch_to_the_running_gait_is_a_keep():
    env = make_short()
    env.reset(seed=4)
    current = env.current_gait_index
    kept = env.step(KEEP)
    env.reset(seed=4)
    same = env.step(1 + current)
    np.testing.assert_array_equal(kept[0], same[0])
    assert kept[1] == same[1] and not same[4]["switched"]


def test_chosen_phase_is_entered():
    env = make_short(choose_phase=True)
    env.reset(seed=7)
    target = (env.current_gait_index + 2) % env.num_gaits
    _, _, _, _, info = env.step(np.array([1 + target, 3]))
    assert info["switched"] and info["chosen_phase"] == pytest.approx(0.3)


def test_rollout_cost_restores_the_env_exactly():
    env = make_short()
    env.reset(seed=8)
    costs = [env.rollout_cost(a, window_s=0.5) for a in range(1 + env.num_gaits)]
    assert np.all(np.isfinite(costs)) and costs[KEEP] == costs[1 + env.current_gait_index]
    after = env.step(2)
    env.reset(seed=8)
    plain = env.step(2)
    np.testing.assert_array_equal(after[0], plain[0])
    assert after[1] == plain[1]


def test_blind_variant_runs_the_same_episode():
    """Costs are observed or not; a policy that ignores them meets the same episode."""
    full = rollout(make_short(), 9)
    blind = rollout(make_short(observe_costs=False), 9)
    assert full[1] == blind[1]
    np.testing.assert_array_equal(full[0][-1][: blind[0][-1].shape[0]], blind[0][-1])
    assert "candidate_costs" not in blind[2][0]


def test_bad_actions_options_and_settings_are_errors():
    env = make_short()
    env.reset(seed=1)
    for action in (-1, 7, 2.0, True, np.array([1, 2])):
        with pytest.raises(ValueError, match="invalid"):
            env.step(action)
    phased = make_short(choose_phase=True)
    phased.reset(seed=1)
    for action in (3, np.array([1, 10]), np.array([7, 0])):
        with pytest.raises(ValueError, match="invalid"):
            phased.step(action)
    with pytest.raises(ValueError, match="not supported"):
        env.reset(seed=1, options={"x": 1})
    with pytest.raises(ConfigError, match="decision_period_s"):
        GaitChoiceEnv(decision_period_s=0.1)
    with pytest.raises(ConfigError, match="energy_measure"):
        GaitChoiceEnv(energy_measure="thermal")
    with pytest.raises(ConfigError, match="start_gait"):
        GaitChoiceConfig(start_gait="stand")


def test_yaml_config_and_pickle(tmp_path):
    path = tmp_path / "choice.yaml"
    path.write_text("decision_period_s: 0.52\nreward:\n  energy_measure: electrical\n")
    config = load_choice_config(path)
    assert config.decision_mpc_steps == 20 and config.reward.energy_measure is EnergyMeasure.ELECTRICAL
    (tmp_path / "bad.yaml").write_text("reward:\n  energy_wieght: 1.0\n")
    with pytest.raises(ConfigError, match="energy_wieght"):
        load_choice_config(tmp_path / "bad.yaml")
    env = pickle.loads(pickle.dumps(GaitChoiceEnv(path, episode_s=SHORT_S)))
    assert env.config.decision_period_s == 0.52 and env.config.episode.duration_s == SHORT_S
