"""``gait-env compare`` and :mod:`baselines.analysis.comparison` (with its statistics, offline replay and
report modules): known answers on synthetic evaluations.

The statistics (a paired difference of exactly +1, the IQM of known matrices, a bootstrap CI that
holds the true mean and shrinks with n), the agreement shares and regrets on a hand-made oracle
record, the per-switch table, combining files, and the command: its three files, and bad input
refused with exit status 2 and nothing written. One test replays a tiny (untrained) PPO model of
the Blind env's 24 observation entries on 34-wide records (it makes the Blind env once, ~2 s).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from baselines.analysis.bootstrap import bootstrap_mean, iqm, stratified_bootstrap_iqm
from baselines.analysis.comparison import combine_evaluations, compare, per_switch, policy_summary
from baselines.analysis.comparison_report import markdown_report
from baselines.analysis.offline_decisions import offline_agreement, offline_picks, recorded_decisions
from gait_env.cli import main
from gait_env.errors import UsageError

RESAMPLES = 500  # enough for the known answers, fast
OBS_WIDTH = 34


def _episode(seed: int, ret: float, **extra: Any) -> dict[str, Any]:
    """One episode record as evaluate writes it (the keys compare reads)."""
    record = {
        "seed": seed,
        "return": ret,
        "tracking_cost": 10.0 + 0.1 * seed,
        "falls": 0.0,
        "cost_of_transport": 0.6,
        "decisions": 2,
        "actions": [0, 0],
        "predicted_argmin": [0, 0],
        "transitions": ["trot->bound", "bound->gallop"],
        "fall_transition": None,
        "realized_candidate_costs": [],
        "predicted_candidate_costs": [],
        "observations": [],
    }
    record.update(extra)
    record["decisions"] = len(record["actions"])
    return record


def _evaluation(seeds: list[int], policies: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    return {
        "env_id": "GaitTransition-v1",
        "seeds": seeds,
        "policies": {label: {"summary": {}, "episodes": eps} for label, eps in policies.items()},
    }


# The hand-made oracle record: 2 episodes of 2 decisions, K = 4 candidates. Per decision: the
# realized and the predicted costs (None: a failed QP, the worst) and the pick of the test's chooser
# (written into the observation's first entry, so that a chooser can read it back).
HAND = [
    # realized            predicted               chooser's pick
    ([5.0, 3.0, 4.0, 6.0], [1.0, 2.0, None, 3.0], 1),  # argmin 0 (regret 2); chooser best, regret 0
    ([2.0, 2.0, 7.0, 9.0], [None, 0.5, 0.2, 4.0], 1),  # argmin 2 (regret 5); chooser ties the best
    ([1.0, 8.0, 8.0, 8.0], [0.1, 5.0, 5.0, 5.0], 0),  # argmin 0 (best); chooser the same
    ([4.0, 3.0, 2.0, 1.0], [1.0, 2.0, 3.0, 4.0], 2),  # argmin 0 (regret 3); chooser regret 1
]


def _oracle_episodes(hand=HAND, width: int = OBS_WIDTH) -> list[dict[str, Any]]:
    episodes = []
    for seed, rows in ((0, hand[:2]), (1, hand[2:])):
        observations = [[float(pick)] + [0.5] * (width - 1) for _, _, pick in rows]
        episodes.append(
            _episode(
                seed,
                -90.0,
                actions=[int(np.argmin(r)) for r, _, _ in rows],
                predicted_argmin=[
                    int(np.argmin([math.inf if c is None else c for c in p])) for _, p, _ in rows
                ],
                realized_candidate_costs=[r for r, _, _ in rows],
                predicted_candidate_costs=[p for _, p, _ in rows],
                observations=observations,
            )
        )
    return episodes


class ReadsPick:
    """A chooser that takes the pick written in the observation's first entry; records the widths."""

    def __init__(self, width: int | None = None) -> None:
        self.observation_width = width
        self.seen: list[int] = []

    def choose_offline(self, observation: np.ndarray, predicted_costs: np.ndarray) -> int:
        self.seen.append(observation.size)
        return int(observation[0])


# ---- the statistics --------------------------------------------------------------------------------
def test_a_policy_one_better_than_argmin_on_every_seed() -> None:
    base = [-120.0, -95.5, -130.25, -101.0, -88.0]
    argmin = [_episode(s, r) for s, r in enumerate(base)]
    better = [_episode(s, r + 1.0) for s, r in enumerate(base)]
    summary = policy_summary(better, argmin, RESAMPLES)
    diff = summary["difference_to_reference"]
    assert diff["mean"] == pytest.approx(1.0) and diff["n"] == 5
    assert diff["low"] == pytest.approx(1.0) and diff["high"] == pytest.approx(1.0)
    poi = summary["probability_of_improvement"]
    assert (poi["mean"], poi["low"], poi["high"]) == (1.0, 1.0, 1.0)
    # Against itself: a difference of 0, every seed a tie (half).
    same = policy_summary(argmin, argmin, RESAMPLES)
    assert same["difference_to_reference"]["mean"] == 0.0
    assert same["probability_of_improvement"]["mean"] == 0.5


def test_bootstrap_ci_holds_the_true_mean_and_shrinks_with_n() -> None:
    rng = np.random.default_rng(7)
    large = bootstrap_mean(rng.normal(3.0, 1.0, 2000), n_resamples=2000)
    assert large["low"] < 3.0 < large["high"] and large["method"] == "BCa"
    small = bootstrap_mean(rng.normal(3.0, 1.0, 200), n_resamples=2000)
    # The width goes as 1/sqrt(n): about sqrt(10) = 3.2 times narrower at 10 times the episodes.
    assert 2.5 < (small["high"] - small["low"]) / (large["high"] - large["low"]) < 4.0
    # A 95% interval: over 40 samples of 100, it holds the true mean about 38 times.
    cells = [bootstrap_mean(rng.normal(3.0, 1.0, 100), n_resamples=1000) for _ in range(40)]
    assert sum(c["low"] < 3.0 < c["high"] for c in cells) >= 34
    # Same input, same numbers (a fixed generator seed).
    x = rng.normal(size=50)
    assert bootstrap_mean(x, 1000) == bootstrap_mean(x, 1000)
    # Degenerate samples: no CI from one value; non-finite values are dropped.
    assert math.isnan(bootstrap_mean([4.0])["low"])
    assert bootstrap_mean([1.0, math.nan, 3.0], 1000)["n"] == 2


def test_iqm_of_known_matrices_and_its_stratified_bootstrap() -> None:
    assert iqm(np.arange(1, 9)) == 4.5  # the middle 50%: 3, 4, 5, 6
    assert iqm([[1, 2, 3, 100], [4, 5, 6, -100]]) == 3.5  # pooled: 2, 3, 4, 5
    # Each seed's episodes constant: resampling within a seed changes nothing, so a stratified
    # bootstrap has the CI [IQM, IQM] (an unstratified one would mix the seeds and vary).
    cell = stratified_bootstrap_iqm([[0.0] * 10, [1.0] * 10], n_resamples=RESAMPLES)
    assert (cell["iqm"], cell["low"], cell["high"]) == (0.5, 0.5, 0.5)
    assert (cell["seeds"], cell["episodes"]) == (2, 10)
    rng = np.random.default_rng(3)
    matrix = rng.normal(5.0, 1.0, (3, 200))
    cell = stratified_bootstrap_iqm(matrix, n_resamples=RESAMPLES)
    assert cell["low"] < cell["iqm"] < cell["high"] and cell["low"] < 5.0 < cell["high"]


# ---- agreement -------------------------------------------------------------------------------------
def test_offline_agreement_on_a_hand_made_oracle_record() -> None:
    decisions = recorded_decisions(_oracle_episodes())
    assert [d.switch for d in decisions] == ["trot->bound", "bound->gallop"] * 2
    assert decisions[0].predicted[2] == math.inf  # a null predicted cost: the worst
    chooser = ReadsPick()
    picks = offline_picks(decisions, {"model": chooser})
    assert picks["argmin"] == [0, 2, 0, 0] and picks["model"] == [1, 1, 0, 2]
    argmin = offline_agreement(decisions, picks["argmin"])
    assert argmin == {"decisions": 4, "best_share": 0.25, "argmin_share": 1.0, "mean_regret": 2.5}
    model = offline_agreement(decisions, picks["model"])
    assert model == {"decisions": 4, "best_share": 0.75, "argmin_share": 0.25, "mean_regret": 0.25}
    table = per_switch({}, decisions, picks)
    assert table["trot->bound"]["mean_regret"] == {"argmin": 1.0, "model": 0.0}
    assert table["bound->gallop"]["mean_regret"] == {"argmin": 4.0, "model": 0.5}
    assert table["trot->bound"]["oracle_decisions"] == 2


def test_a_narrower_model_gets_the_first_entries_of_the_observation() -> None:
    decisions = recorded_decisions(_oracle_episodes())
    narrow = ReadsPick(width=24)
    assert offline_picks(decisions, {"blind": narrow})["blind"] == [1, 1, 0, 2]
    assert narrow.seen == [24] * 4
    with pytest.raises(UsageError, match="expects observations of 40 entries"):
        offline_picks(decisions, {"wide": ReadsPick(width=40)})
    with pytest.raises(UsageError, match="argmin's own offline chooser"):
        offline_picks(decisions, {"argmin": ReadsPick()})


def test_online_agreement_and_the_per_switch_table() -> None:
    argmin = [_episode(0, -100.0, actions=[3, 4], predicted_argmin=[3, 4]), _episode(1, -90.0)]
    # Departs from eq. 16 at the first decision of seed 0; falls after bound->gallop on seed 1;
    # a -1 (Blind: eq. 16's pick unknown) is left out of the shares.
    other = [
        _episode(0, -110.0, actions=[1, 4], predicted_argmin=[3, 4]),
        _episode(
            1, -300.0, actions=[2, 5], predicted_argmin=[2, -1], falls=1.0, fall_transition="bound->gallop"
        ),
    ]
    summary = policy_summary(other, argmin, RESAMPLES)
    assert summary["picks_argmin"] == {"decisions": 3, "same": 2, "share": pytest.approx(2 / 3)}
    assert summary["falls"]["count"] == 1 and summary["falls"]["share"]["mean"] == 0.5
    assert summary["probability_of_improvement"]["mean"] == 0.0
    table = per_switch({"argmin": {"episodes": argmin}, "other": {"episodes": other}}, [], {})
    assert table["trot->bound"]["policies"]["other"] == {"decisions": 2, "falls": 0, "departs_share": 0.5}
    assert table["bound->gallop"]["policies"]["other"] == {"decisions": 2, "falls": 1, "departs_share": 0.0}
    assert table["bound->gallop"]["policies"]["argmin"]["departs_share"] == 0.0


# ---- combining and the whole comparison ------------------------------------------------------------
def _files_content(seeds=(0, 1)) -> tuple[dict[str, Any], dict[str, Any]]:
    """A baselines evaluation (argmin, oracle with the hand record, random) and a learned one."""
    seeds = list(seeds)
    baselines = _evaluation(
        seeds,
        {
            "argmin": [_episode(s, -100.0 - s) for s in seeds],
            "oracle": _oracle_episodes(),
            "random": [_episode(s, -200.0 + 3 * s, actions=[1, 2]) for s in seeds],
        },
    )
    learned = _evaluation(
        seeds,
        {
            "p0": [_episode(s, -95.0 - 2 * s, actions=[0, 1]) for s in seeds],
            "p1": [_episode(s, -99.0 + s) for s in seeds],
            "argmin": [_episode(s, -100.0 - s) for s in seeds],  # the same run again: kept once
        },
    )
    return baselines, learned


def test_combining_evaluations_checks_the_seeds_and_the_labels() -> None:
    baselines, learned = _files_content()
    combined = combine_evaluations([("a", baselines), ("b", learned)])
    assert list(combined["policies"]) == ["argmin", "oracle", "random", "p0", "p1"]
    assert combined["policies"]["p0"]["source"] == "b"
    with pytest.raises(
        UsageError, match=r"not on the same seeds: a has 2 seeds 0\.\.1, b has 2 seeds 5\.\.6"
    ):
        combine_evaluations([("a", baselines), ("b", _files_content((5, 6))[1])])
    learned["policies"]["argmin"]["episodes"][0]["return"] = -1.0
    with pytest.raises(UsageError, match="'argmin' is in a and b with different returns"):
        combine_evaluations([("a", baselines), ("b", learned)])
    with pytest.raises(UsageError, match="the reference 'argmin' is not among the evaluated policies"):
        compare(
            combine_evaluations([("b", _evaluation([0, 1], {"p1": learned["policies"]["p1"]["episodes"]}))])
        )


def test_combining_notes_differing_settings_apart_from_keys_one_file_lacks() -> None:
    baselines, learned = _files_content()
    baselines["env_config"] = {"controller": {"mpc": {"horizon": 10}, "reference": {"trim": 0.3}}}
    learned["env_config"] = {"controller": {"mpc": {"horizon": 12}, "reference": {}}}
    notes = combine_evaluations([("a", baselines), ("b", learned)])["notes"]
    assert notes == [
        "b's env settings differ from a's at: controller.mpc.horizon",
        "settings only one of a and b records (a file written before the setting was moved into the YAML "
        "has none; the golden episodes decide whether it changed): controller.reference.trim",
    ]
    learned["env_config"] = baselines["env_config"]
    assert combine_evaluations([("a", baselines), ("b", learned)])["notes"] == []


def test_compare_gives_everything_json_ready() -> None:
    baselines, learned = _files_content()
    combined = combine_evaluations([("a", baselines), ("b", learned)])
    result = compare(combined, {"model": ReadsPick()}, {"ppo": ["p0", "p1"]}, n_resamples=RESAMPLES)
    json.dumps(result, allow_nan=False)  # no nan: JSON-ready
    assert set(result) == {"settings", "policies", "offline", "groups", "reference_iqm", "switches", "notes"}
    assert result["policies"]["p0"]["difference_to_argmin"]["mean"] == pytest.approx(4.5)
    assert result["offline"]["choosers"]["model"]["best_share"] == 0.75
    assert result["groups"]["ppo"]["return_iqm"]["iqm"] == -97.5  # the middle two of -99, -98, -97, -95
    assert result["reference_iqm"]["iqm"] == -100.5 and result["reference_iqm"]["seeds"] == 1  # argmin's
    # A comparison.json written before the reference could be chosen names the row argmin_iqm.
    old = {k: v for k, v in result.items() if k != "reference_iqm"} | {"argmin_iqm": result["reference_iqm"]}
    assert "| argmin (reference) | 1 |" in markdown_report(old)
    # Against another reference, its own episodes are the scale row (not argmin's).
    other = compare(combined, groups={"ppo": ["p0", "p1"]}, reference="p0", n_resamples=RESAMPLES)
    p0 = np.array([e["return"] for e in combined["policies"]["p0"]["episodes"]])
    assert other["reference_iqm"]["iqm"] == pytest.approx(iqm(p0))
    assert "| p0 (reference) | 1 |" in markdown_report(other)
    with pytest.raises(UsageError, match="group 'ppo' names 'p2'"):
        compare(combined, groups={"ppo": ["p0", "p2"]}, n_resamples=RESAMPLES)
    report = markdown_report(result)
    assert "| p0 |" in report and "Per switch" in report and "model regret" in report


# ---- the command -----------------------------------------------------------------------------------
def _write(tmp_path: Path, name: str, data: dict[str, Any]) -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_the_command_writes_its_three_files(tmp_path: Path, capsys) -> None:
    baselines, learned = _files_content()
    a, b = _write(tmp_path, "a.json", baselines), _write(tmp_path, "b.json", learned)
    out = tmp_path / "cmp"
    argv = ["compare", "--evaluations", f"{a},{b}", "--groups", "ppo=p0+p1", "--resamples", "200"]
    assert main([*argv, "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "comparison.json",
        "comparison.md",
        "paired_differences.png",
    ]
    written = json.loads((out / "comparison.json").read_text())
    assert list(written["policies"]) == ["argmin", "oracle", "random", "p0", "p1"]
    assert written["settings"]["n_resamples"] == 200 and written["groups"]["ppo"]["members"] == ["p0", "p1"]
    assert (out / "comparison.md").read_text() == markdown_report(written)
    assert (out / "paired_differences.png").stat().st_size > 5000
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("missing", "evaluation file not found"),
        ("seeds", "not on the same seeds"),
        ("group", "group 'ppo' names 'p9'"),
        ("no_argmin", "the reference 'argmin' is not among the evaluated policies"),
        ("model", "model not found"),
        ("resamples", "--resamples must be at least 100"),
    ],
)
def test_the_command_refuses_bad_input_and_writes_nothing(
    tmp_path: Path, capsys, case: str, message: str
) -> None:
    baselines, learned = _files_content()
    a, b = _write(tmp_path, "a.json", baselines), _write(tmp_path, "b.json", learned)
    files, extra = f"{a},{b}", []
    if case == "missing":
        files = f"{a},{tmp_path / 'nope.json'}"
    elif case == "seeds":
        files = f"{a},{_write(tmp_path, 'c.json', _files_content((5, 6))[1])}"
    elif case == "group":
        extra = ["--groups", "ppo=p0+p9"]
    elif case == "no_argmin":
        del learned["policies"]["argmin"]
        files = str(_write(tmp_path, "b.json", learned))
    elif case == "model":
        extra = ["--models", f"m=ppo:{tmp_path / 'missing'}"]
    elif case == "resamples":
        extra = ["--resamples", "5"]
    out = tmp_path / "cmp"
    assert main(["compare", "--evaluations", files, *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gait-env: error: ") and message in err and err.count("\n") == 1
    assert not out.exists()


def test_the_command_replays_a_blind_model_on_the_oracles_records(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    import gymnasium
    from stable_baselines3 import PPO

    class Spaces(gymnasium.Env):
        """Only the Blind env's spaces: 24 observation entries, 10 candidates."""

        observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (24,), np.float32)
        action_space = gymnasium.spaces.Discrete(10)

        def reset(self, *, seed=None, options=None):
            return np.zeros(24, np.float32), {}

        def step(self, action):
            return np.zeros(24, np.float32), 0.0, True, False, {}

    PPO("MlpPolicy", Spaces(), n_steps=8, batch_size=8, seed=0, device="cpu").save(tmp_path / "blind.zip")
    # The hand record, widened to K = 10 candidates (an untrained model may pick any of them).
    hand = [(r + [9.0] * 6, p + [9.0] * 6, pick) for r, p, pick in HAND]
    baselines, _ = _files_content()
    baselines["policies"]["oracle"]["episodes"] = _oracle_episodes(hand)
    a = _write(tmp_path, "a.json", baselines)
    out = tmp_path / "cmp"
    argv = ["compare", "--evaluations", str(a), "--models", f"blind=ppo:{tmp_path / 'blind.zip'}"]
    assert main([*argv, "--resamples", "200", "--out", str(out)]) == 0
    blind = json.loads((out / "comparison.json").read_text())["offline"]["choosers"]["blind"]
    assert blind["decisions"] == 4 and blind["observation_width"] == 24
    assert 0.0 <= blind["best_share"] <= 1.0 and blind["mean_regret"] >= 0.0


@pytest.mark.parametrize("command", ["compare", "gaitmap", "ship", "curves"])
@pytest.mark.parametrize(
    ("content", "message"), [("{not json", "cannot read"), ("[1, 2]", "is not an evaluation")]
)
def test_every_command_reading_an_evaluation_names_a_bad_file(
    tmp_path: Path, capsys, command: str, content: str, message: str
) -> None:
    """compare, gaitmap, ship and curves --oracle read an evaluation.json through one reader."""
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    out = tmp_path / "out"
    run = tmp_path / "run"
    run.mkdir()
    (run / "validation.json").write_text(json.dumps({"seeds": [1], "points": [], "best": None}))
    argv = {
        "compare": ["compare", "--evaluations", str(bad), "--out", str(out)],
        "gaitmap": ["gaitmap", "--evaluation", str(bad), "--out", str(out)],
        "ship": [
            "ship",
            "--model",
            str(run),
            "--name",
            "x",
            "--validation",
            f"{bad}:a",
            "--test",
            f"{bad}:a",
        ],
        "curves": ["curves", "--runs", f"ppo={run}", "--oracle", str(bad), "--out", str(out)],
    }[command]
    if command == "ship":
        argv += ["--models-root", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and str(bad) in err
    assert not out.exists()
