"""The analytic selectors and the evaluator (short episodes)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_env import SHORT, make_short, make_short_blind

from baselines.evaluation.evaluate import evaluate, parse_policies, write_outputs
from baselines.selection.selectors import SelectorName, selector
from gait_env.cli import main
from gait_env.commands.evaluate import format_table, format_transitions
from gait_env.errors import UsageError


@pytest.mark.parametrize("name", [s.value for s in SelectorName])
@pytest.mark.parametrize("make", [make_short, make_short_blind])
def test_every_selector_predicts_a_valid_action(name, make):
    env = make()
    policy = selector(name, env, **({"window_s": 0.2} if name == "oracle" else {}))
    obs, _ = env.reset(seed=1)
    action, state = policy.predict(obs, state=None, episode_start=None, deterministic=True)
    assert state is None and action.shape == () and env.action_space.contains(int(action))
    env.step(action)


def test_argmin_picks_the_least_predicted_cost():
    env = make_short()
    obs, info = env.reset(seed=2)
    action, _ = selector("argmin", env).predict(obs)
    assert int(action) == int(np.argmin(info["candidate_costs"]))
    assert obs[-SHORT.num_candidates + int(action)] == 0.0


def test_fixed_keeps_the_gait_clock():
    env = make_short()
    env.reset(seed=2)
    action, _ = selector("fixed", env).predict(None)
    phases = env.candidate_phases()
    gap = np.abs((phases - env.current_phase + 0.5) % 1.0 - 0.5)
    assert gap[int(action)] == gap.min() <= 0.5 / SHORT.num_candidates + 1e-12


def test_oracle_takes_the_best_realized_cost_and_leaves_the_env_alone():
    env = make_short()
    obs, _ = env.reset(seed=3)
    costs = [env.rollout_cost(k, 0.3) for k in range(env.num_candidates)]
    action, _ = selector("oracle", env, window_s=0.3).predict(obs)
    assert int(action) == int(np.argmin(costs))
    # The tries did not move the env: the step is the one of a fresh env.
    _, reward, *_ = env.step(action)
    fresh = make_short()
    fresh.reset(seed=3)
    _, fresh_reward, *_ = fresh.step(action)
    assert reward == fresh_reward


def test_random_is_seeded():
    env = make_short()
    env.reset(seed=0)
    a = selector("random", env, seed=7)
    b = selector("random", env, seed=7)
    assert [int(a.predict(None)[0]) for _ in range(10)] == [int(b.predict(None)[0]) for _ in range(10)]


def test_unattached_selector_and_unknown_name():
    with pytest.raises(RuntimeError, match="attach"):
        selector("argmin").predict(np.zeros(3))
    with pytest.raises(ValueError, match="unknown selector"):
        selector("best")


def test_parse_policies_validates(tmp_path):
    assert [p.label for p in parse_policies("argmin, fixed")] == ["argmin", "fixed"]
    with pytest.raises(UsageError, match="unknown policy 'best'"):
        parse_policies("argmin,best")
    with pytest.raises(UsageError, match="model not found"):
        parse_policies(f"ppo:{tmp_path / 'missing'}")


def test_evaluator_smoke(tmp_path):
    specs = parse_policies("argmin,oracle,random,fixed")
    result = evaluate(
        specs, "GaitTransition-v1", episodes=1, seed=100, env_kwargs={"config": SHORT}, progress=False
    )
    assert list(result["policies"]) == ["argmin", "oracle", "random", "fixed"]
    for entry in result["policies"].values():
        summary = entry["summary"]
        assert summary["episodes"] == 1 and summary["decisions"] >= 1
        assert summary["return"]["mean"] < 0
        # Failed candidate evaluations are counted, per episode and in all.
        assert summary["candidate_failures"] == sum(e["candidate_failures"] for e in entry["episodes"]) == 0
    assert "argmin" in format_table(result)
    json_path, png_path = write_outputs(result, tmp_path / "eval")
    assert json.loads(json_path.read_text())["seeds"] == [100]
    assert png_path.stat().st_size > 1000


def test_evaluate_command_rejects_bad_input_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["evaluate", "--policies", "argmin,nope", "--out", str(out)]) == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err
    assert main(["evaluate", "--policies", f"ppo:{tmp_path / 'no.zip'}", "--out", str(out)]) == 2
    assert "model not found" in capsys.readouterr().err
    assert main(["evaluate", "--env", "Nope-v0", "--out", str(out)]) == 2
    assert not out.exists()


def test_the_oracle_records_every_candidates_realized_cost_and_the_spread_is_summed_from_them():
    specs = parse_policies("oracle,argmin")
    result = evaluate(
        specs, "GaitTransition-v1", episodes=2, seed=100, env_kwargs={"config": SHORT}, progress=False
    )
    oracle = result["policies"]["oracle"]
    costs = [c for e in oracle["episodes"] for c in e["realized_candidate_costs"]]
    picks = [i for e in oracle["episodes"] for i in e["predicted_argmin"]]
    actions = [a for e in oracle["episodes"] for a in e["actions"]]
    assert len(costs) == len(picks) == len(actions) == oracle["summary"]["decisions"]
    # The oracle took the least realized cost; at each episode's first decision (the same state
    # for both policies) eq. 16's pick is the one argmin took.
    assert actions == [int(np.argmin(c)) for c in costs]
    argmin_episodes = result["policies"]["argmin"]["episodes"]
    for own, other in zip(oracle["episodes"], argmin_episodes, strict=True):
        assert own["predicted_argmin"][0] == other["actions"][0]
    spread = oracle["summary"]["candidate_spread"]
    assert spread["decisions"] == len(costs)
    expected = np.mean([c[i] - min(c) for c, i in zip(costs, picks, strict=True)])
    assert spread["argmin_excess_mean"] == pytest.approx(expected) and spread["argmin_excess_mean"] >= 0
    assert spread["median_range"] == pytest.approx(np.median([max(c) - min(c) for c in costs]))
    # Policies that do not try the candidates record nothing and report no spread.
    assert "candidate_spread" not in result["policies"]["argmin"]["summary"]
    # Per switch: the decisions and falls add up, and the falling candidates recounted from the
    # realized costs (a fall costs at least the env's fall penalty).
    penalty = result["env_config"]["reward"]["fall_penalty"]
    for label, policy in result["policies"].items():
        table = policy["summary"]["by_transition"]
        assert sum(row["decisions"] for row in table.values()) == policy["summary"]["decisions"], label
        assert sum(row["falls"] for row in table.values()) <= policy["summary"]["fall_count"]
        for e in policy["episodes"]:
            assert len(e["transitions"]) == e["decisions"]
            assert all("->" in name for name in e["transitions"])
    names = [n for e in oracle["episodes"] for n in e["transitions"]]
    for name, row in oracle["summary"]["by_transition"].items():
        mine = [np.asarray(c) for c, n in zip(costs, names, strict=True) if n == name]
        assert row["with_falling_candidate"] == sum(bool((c >= penalty).any()) for c in mine)
        assert row["falling_candidate_share"] == pytest.approx(np.mean([c >= penalty for c in mine]))
        picked = [c[i] >= penalty for c, i, n in zip(costs, picks, names, strict=True) if n == name]
        assert row["argmin_candidate_falls"] == sum(picked)
    assert "switch" in format_transitions(
        result
    ) and "decisions with a falling candidate" in format_transitions(result)


class _ScriptedEnv:
    """An env that replays fixed infos: decisions trot->bound then bound->gallop, a fall after the
    second (``first_decision=False``: no decision at the reset, so the fall comes before any)."""

    STEPS = (
        ({"current_gait": "bound", "target_gait": "gallop", "decision": True}, False),
        ({"current_gait": "gallop", "target_gait": "gallop", "decision": False, "time_s": 3.0}, True),
    )

    def __init__(self, first_decision: bool = True) -> None:
        self.first_decision = first_decision

    def reset(self, seed=None):
        self._step = 0
        return np.zeros(1), {"current_gait": "trot", "target_gait": "bound", "decision": self.first_decision}

    def step(self, action):
        info, fell = self.STEPS[self._step]
        self._step += 1
        info = {**info, "cost_tracking": 1.0, "cost_force": 0.0, "energy_j": 0.0, "distance_m": 1.0}
        info |= {"mpc_failures": 0, "candidate_failures": 0, "fell": fell, "time_s": info.get("time_s", 1.0)}
        return np.zeros(1), -1.0, fell, False, info


class _FirstAction:
    def reset(self, seed=None):
        pass

    def predict(self, obs, deterministic=True):
        return 0, None


def test_a_fall_is_charged_to_the_switch_of_the_interval_it_ended():
    from baselines.evaluation.episode_runner import run_episode
    from baselines.evaluation.evaluation_report import by_transition

    result = run_episode(_ScriptedEnv(), _FirstAction(), seed=0)
    assert result.transitions == ["trot->bound", "bound->gallop"]
    assert result.fell and result.fall_transition == "bound->gallop"
    table = by_transition([result])
    assert table == {
        "trot->bound": {"decisions": 1, "falls": 0},
        "bound->gallop": {"decisions": 1, "falls": 1},
    }


def test_a_fall_before_any_decision_has_a_row_of_its_own():
    from baselines.evaluation.episode_runner import run_episode
    from baselines.evaluation.evaluation_report import BEFORE_FIRST_DECISION, by_transition

    class FallsAtOnce(_ScriptedEnv):
        STEPS = ((_ScriptedEnv.STEPS[1][0], True),)

    result = run_episode(FallsAtOnce(first_decision=False), _FirstAction(), seed=0)
    assert result.fell and result.transitions == [] and result.fall_transition is None
    assert by_transition([result]) == {BEFORE_FIRST_DECISION: {"decisions": 0, "falls": 1}}
