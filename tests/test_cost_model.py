"""The learned cost model: its features, a known answer it must learn, saving, and acting in the env."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sklearn")

from short_env import SHORT

from baselines.evaluation.evaluate import evaluate, parse_policies
from baselines.selection.cost_model import (
    CostModel,
    CostModelParams,
    argmin_choices,
    candidate_features,
    decision_scores,
    search,
)
from baselines.selection.decision_data import DecisionData, decisions_from_evaluation, state_width
from gait_env.cli import main
from gait_env.envs.env_spaces import normalized_costs

K = 10
G = 3


def synthetic(n: int, seed: int) -> DecisionData:
    """Decisions where eq. 16 is misled in a learnable way: the candidate a quarter cycle after the
    current phase 'falls' (realized 150) while its predicted cost is the least; otherwise the
    realized cost is the predicted one plus noise."""
    rng = np.random.default_rng(seed)
    width = state_width(G)
    obs = rng.uniform(-1, 1, (n, width))
    phase = rng.uniform(0, 1, n)
    i = 12 + 2 * G
    obs[:, i], obs[:, i + 1] = np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)
    predicted = rng.uniform(10, 20, (n, K))
    trap = np.round((phase + 0.25) * K).astype(int) % K
    predicted[np.arange(n), trap] = 5.0
    realized = predicted + rng.normal(0, 0.3, (n, K))
    realized[np.arange(n), trap] = 150.0
    return DecisionData(obs, predicted, realized, np.arange(n), np.array(["trot->bound"] * n))


def test_features_have_one_row_per_candidate_and_the_envs_normalization():
    data = synthetic(5, 0)
    data.predicted[2, 4] = np.inf  # a failed evaluation
    x = candidate_features(data.observations, data.predicted, G)
    width = state_width(G)
    assert x.shape == (5 * K, width + K + 8)
    # The context's normalized costs are the observation's (failed = 1).
    np.testing.assert_allclose(x[2 * K, width : width + K], normalized_costs(data.predicted[2]), atol=1e-12)
    # The failed candidate's log-cost features are missing values, not numbers.
    assert np.isnan(x[2 * K + 4, width + K + 4])
    assert np.isfinite(x[2 * K + 3, width + K + 4])


def test_the_model_learns_the_trap_that_eq16_falls_into():
    train, validation = synthetic(1500, 1), synthetic(400, 2)
    model, results = search(train, validation, [CostModelParams(max_iter=100)], G, progress=False)
    ours = decision_scores(model.choose(validation.observations, validation.predicted), validation)
    eq16 = decision_scores(argmin_choices(validation), validation)
    assert eq16["falling_pick_share"] == 1.0  # eq. 16 takes the trap every time
    assert ours["falling_pick_share"] < 0.05
    assert ours["mean_regret"] < 0.05 * eq16["mean_regret"]
    assert results[0]["validation"] == ours


def test_saved_model_predicts_the_same(tmp_path):
    data = synthetic(300, 3)
    model = CostModel.fit(data, CostModelParams(max_iter=20), G)
    model.save(tmp_path / "cm", {"kind": "costmodel"})
    loaded = CostModel.load(tmp_path / "cm")
    np.testing.assert_array_equal(
        loaded.predict_regrets(data.observations, data.predicted),
        model.predict_regrets(data.observations, data.predicted),
    )


def test_costmodel_policy_collects_and_acts_in_the_env(tmp_path):
    # Two oracle episodes of the short env give real decisions ...
    evaluation = evaluate(
        parse_policies("oracle"), "GaitTransition-v1", 2, 7, {"config": SHORT}, progress=False
    )
    data = decisions_from_evaluation(evaluation)
    assert len(data) == evaluation["policies"]["oracle"]["summary"]["decisions"] > 0
    assert data.realized.shape == data.predicted.shape == (len(data), 10)
    assert (data.realized.min(axis=1) >= 0).all()
    # ... a model fitted on them acts through costmodel:PATH, and refuses an env of another shape.
    model = CostModel.fit(data, CostModelParams(max_iter=5, min_samples_leaf=2), num_gaits=2)
    model.save(tmp_path / "cm", {"kind": "costmodel"})
    result = evaluate(
        parse_policies(f"costmodel:{tmp_path / 'cm'}"),
        "GaitTransition-v1",
        1,
        11,
        {"config": SHORT},
        progress=False,
    )
    (summary,) = [p["summary"] for p in result["policies"].values()]
    assert summary["decisions"] >= 1
    out = tmp_path / "eval"
    assert (
        main(["evaluate", "--policies", f"costmodel:{tmp_path / 'cm'}", "--out", str(out), "--no-progress"])
        == 2
    )
    assert not out.exists()


def test_collect_and_fit_refuse_bad_input(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["collect", "--out", str(out)]) == 2
    assert "one of --split and --from-evaluation" in capsys.readouterr().err
    assert (
        main(
            [
                "fit-costmodel",
                "--train",
                str(tmp_path / "none"),
                "--validation",
                str(tmp_path),
                "--out",
                str(out),
            ]
        )
        == 2
    )
    assert "no decisions file" in capsys.readouterr().err
    assert not out.exists()
