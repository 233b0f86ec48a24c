"""The GaitChoice baselines (speed, cot, argmin, oracle, random) and their way through ``evaluate``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from baselines.evaluation.evaluate import evaluate, parse_policies
from baselines.selection.choice_selectors import (
    COT_HYSTERESIS_M_S,
    ChoiceSelectorName,
    CotScheduleSelector,
    SpeedScheduleSelector,
    choice_selector,
    cot_schedule,
)
from baselines.selection.policies import make_policy
from gait_env.cli import main
from gait_env.core.planning.candidates import SpeedGaitSchedule
from gait_env.envs.choice.choice_spaces import KEEP
from gait_env.envs.choice.gait_choice import GaitChoiceEnv
from gait_env.envs.gait_transition import GaitTransitionEnv
from gait_env.errors import UsageError

SHORT_S = 2.0


def make_short(**kwargs) -> GaitChoiceEnv:
    return GaitChoiceEnv(episode_s=SHORT_S, **kwargs)


def episode_actions(env, policy, seed: int) -> tuple[list[np.ndarray], list[dict]]:
    policy.reset(seed)
    obs, info = env.reset(seed=seed)
    actions, infos = [], [info]
    done = False
    while not done:
        action, _ = policy.predict(obs)
        assert env.action_space.contains(action)
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        done = terminated or truncated
    return actions, infos


@pytest.mark.parametrize("name", [n.value for n in ChoiceSelectorName if n is not ChoiceSelectorName.ORACLE])
@pytest.mark.parametrize("kwargs", [{}, {"observe_costs": False}, {"choose_phase": True}])
def test_every_selector_acts_validly(name, kwargs):
    env = make_short(**kwargs)
    actions, _ = episode_actions(env, choice_selector(name, env), seed=3)
    assert len(actions) >= 2


def test_speed_schedule_is_the_gaittransition_schedule_on_the_reference_speed():
    env = make_short()
    policy = SpeedScheduleSelector(env)
    schedule = SpeedGaitSchedule()
    assert policy.schedule == schedule
    obs, _ = env.reset(seed=11)
    names = [g.name for g in env.gaits]
    for _ in range(8):
        speed = float(env.controller.reference.vel_body[0])
        desired = schedule.desired_gait(speed, names[env.current_gait_index])
        action, _ = policy.predict(obs)
        assert int(action) == env.gait_action(names.index(desired))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break


def test_cot_schedule_follows_the_measured_crossovers():
    mechanical = cot_schedule(measure="mechanical")
    assert mechanical.gaits == ("trot", "pronk", "gallop")
    assert mechanical.hysteresis_m_s == COT_HYSTERESIS_M_S == 0.1
    assert 1.0 < mechanical.upper_speeds_m_s[0] < mechanical.upper_speeds_m_s[1] < 1.5
    assert mechanical.desired_gait(0.5) == "trot" and mechanical.desired_gait(3.0) == "gallop"
    # Hysteresis: the trot is kept up to 0.1 m/s past the crossover.
    assert mechanical.desired_gait(mechanical.upper_speeds_m_s[0] + 0.05, "trot") == "trot"
    assert cot_schedule(measure="electrical").gaits == ("trot", "gallop")
    electric = CotScheduleSelector(make_short(energy_measure="electrical"))
    assert electric.schedule.gaits == ("trot", "gallop")  # the env's measure by default
    env = make_short()
    policy = CotScheduleSelector(env)
    obs, _ = env.reset(seed=12)
    names = [g.name for g in env.gaits]
    action, _ = policy.predict(obs)
    desired = mechanical.desired_gait(float(env.command_now()[0]), names[env.current_gait_index])
    assert int(action) == env.gait_action(names.index(desired))


def test_cot_schedule_needs_the_table(tmp_path):
    assert cot_schedule() == cot_schedule(measure="mechanical")  # the packaged schedule by default
    with pytest.raises(UsageError, match="not found"):
        cot_schedule(tmp_path / "cot.json")
    (tmp_path / "bad.json").write_text(json.dumps({"least": []}))
    with pytest.raises(UsageError, match="crossovers"):
        cot_schedule(tmp_path / "bad.json")


def test_argmin_takes_the_least_predicted_cost_keeping_on_a_tie():
    env = make_short(choose_phase=True)
    policy = choice_selector("argmin", env)
    obs, info = env.reset(seed=5)
    costs = info["candidate_costs"]
    action, _ = policy.predict(obs)
    best = int(np.argmin(costs))  # np.argmin takes the first: keep (0) before 1 + current
    assert int(action[0]) == best
    gait = env.current_gait_index if best == KEEP else best - 1
    assert int(action[1]) == env.entry_phase_index(gait)


def test_oracle_tries_every_gait_and_leaves_the_env_alone():
    env = make_short()
    oracle = choice_selector("oracle", env, window_s=0.3)
    obs, _ = env.reset(seed=6)
    action, _ = oracle.predict(obs)
    costs = oracle.last_costs  # indexed as the actions: 0 keeps, 1 + i runs gait i
    current = env.current_gait_index
    assert costs.shape == (1 + env.num_gaits,) and np.all(np.isfinite(costs))
    assert costs[KEEP] == costs[1 + current] == env.rollout_cost(KEEP, 0.3)
    assert int(action) == int(np.argmin(costs))
    assert costs[2] == env.rollout_cost(2, 0.3)
    after = env.step(action)
    env.reset(seed=6)
    plain = env.step(action)
    np.testing.assert_array_equal(after[0], plain[0])
    assert after[1] == plain[1]


def test_random_is_seeded():
    env = make_short(choose_phase=True)
    first, _ = episode_actions(env, choice_selector("random", env), seed=2)
    again, _ = episode_actions(env, choice_selector("random", env), seed=2)
    assert [a.tolist() for a in first] == [a.tolist() for a in again]


def test_a_policy_that_does_not_fit_the_env_is_an_error_naming_it():
    choice, transition = make_short(), GaitTransitionEnv()
    (fixed,) = parse_policies("fixed")
    with pytest.raises(UsageError, match="policy 'fixed' does not fit GaitChoiceEnv"):
        make_policy(fixed, choice)
    for name in ("speed", "cot"):
        (spec,) = parse_policies(name)
        with pytest.raises(UsageError, match=f"policy '{name}' is a GaitChoice selector"):
            make_policy(spec, transition)
    with pytest.raises(UsageError, match="unknown policy 'schedule'"):
        parse_policies("speed,schedule")
    with pytest.raises(TypeError, match="not a GaitChoice env"):
        choice_selector("speed", transition)


def test_evaluate_runs_the_baselines_on_gaitchoice(tmp_path):
    specs = parse_policies("speed,cot,argmin,random")
    result = evaluate(
        specs, "GaitChoice-v1", episodes=1, seed=100, env_kwargs={"episode_s": SHORT_S}, progress=False
    )
    assert list(result["policies"]) == ["speed", "cot", "argmin", "random"]
    for entry in result["policies"].values():
        summary = entry["summary"]
        assert summary["episodes"] == 1 and summary["decisions"] >= 7
        assert summary["return"]["mean"] < 0 and summary["cost_of_transport"]["mean"] > 0
    out = tmp_path / "out"
    assert main(["evaluate", "--env", "GaitChoice-v1", "--policies", "speed,fixed", "--out", str(out)]) == 2
    assert not out.exists()
