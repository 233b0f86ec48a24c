"""The comparison as markdown: :func:`markdown_report` renders
:func:`baselines.analysis.comparison.compare`'s dict (``comparison.md``, the README's tables)."""

from __future__ import annotations

import math
from typing import Any

from baselines.analysis.choice_decisions import GAIT_KEPT
from baselines.analysis.offline_decisions import ARGMIN


def _num(value: Any, spec: str = ".4g") -> str:
    return (
        "n/a"
        if value is None or (isinstance(value, float) and not math.isfinite(value))
        else f"{value:{spec}}"
    )


def _ci(cell: dict[str, Any], spec: str = ".4g") -> str:
    """``mean [low, high]``, or the mean alone where there is no CI."""
    if cell.get("low") is None:
        return _num(cell.get("mean"), spec)
    return f"{_num(cell['mean'], spec)} [{_num(cell['low'], spec)}, {_num(cell['high'], spec)}]"


def _share(value: Any) -> str:
    return "n/a" if value is None else f"{value:.0%}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [
        "| " + " | ".join(header) + " |",
        "|" + "|".join("---" for _ in header) + "|",
        *("| " + " | ".join(r) + " |" for r in rows),
    ]


def markdown_report(comparison: dict[str, Any]) -> str:
    """The comparison as markdown (for the README): the policy table, the offline agreement, the
    IQM over training seeds and the per-switch tables, each followed by what its columns mean."""
    s = comparison["settings"]
    seeds = s["seeds"]
    span = f"seeds {seeds[0]}..{seeds[-1]}" if seeds else "no seeds"
    ref = s["reference"]
    named = f"{ref} (eq. 16)" if ref == ARGMIN else ref
    lines = [
        f"Policies against {named} on the same {s['episodes']} episodes ({span}); "
        f"{s['confidence']:.0%} bootstrap CIs over the episodes ({s['n_resamples']} resamples).",
        "",
    ]
    rows = []
    for label, p in comparison["policies"].items():
        rows.append(
            [
                label,
                _ci(p["return"]),
                _ci(p["difference_to_reference"]),
                _ci(p["probability_of_improvement"], ".2f"),
                f"{p['falls']['count']} ({_share(p['falls']['share']['mean'])})",
                _ci(p["tracking_cost"]),
                _ci(p["cost_of_transport"], ".3f"),
                _share(p["picks_argmin"]["share"]),
            ]
        )
    lines += _table(
        [
            "policy",
            "return",
            f"return − {ref}",
            f"P(beats {ref})",
            "falls",
            "tracking cost",
            "CoT",
            "= argmin",
        ],
        rows,
    )
    lines += [
        "",
        f"return: mean episode return [95% CI]; return − {ref}: the mean over seeds of the policy's "
        f"return minus {ref}'s on the same seed; P(beats {ref}): the share of seeds where its return "
        "is higher (ties half); falls: episodes that fell (share); tracking cost: realized, sum of "
        "e^T Q e; CoT: cost of transport; = argmin: the share of its decisions where it took eq. 16's "
        "candidate (in GaitChoice: ran the gait of least predicted cost; n/a where eq. 16's pick was "
        "not recorded: the Blind envs, older files).",
    ]
    offline = comparison.get("offline")
    if offline:
        width = offline["observation_width"]
        seen = f"observations {width} wide" if width else "no observations recorded: argmin only"
        lines += [
            "",
            f"Offline, at the {offline['decisions']} decisions {offline['oracle']} recorded ({seen}):",
            "",
        ]
        rows = [
            [
                label,
                str(c["decisions"]),
                _share(c["best_share"]),
                _share(c["argmin_share"]),
                _num(c["mean_regret"], ".3f"),
            ]
            for label, c in offline["choosers"].items()
        ]
        lines += _table(["chooser", "decisions", "= oracle's best", "= argmin", "mean regret"], rows)
        lines += [
            "",
            "= oracle's best: the share of decisions where the chooser's pick has the least realized cost "
            "(1 s window); = argmin: where it is eq. 16's pick; mean regret: realized cost of its pick minus "
            "the least. A model narrower than the recorded observation is given its first entries (Blind: "
            "the first 24).",
        ]
    if comparison.get("groups"):
        lines += ["", "Across training seeds (IQM of the seed x episode return matrix):", ""]
        cells = [(name, g["return_iqm"]) for name, g in comparison["groups"].items()]
        reference_iqm = comparison.get("reference_iqm", comparison.get("argmin_iqm"))
        if reference_iqm:
            cells.append((f"{comparison['settings'].get('reference', ARGMIN)} (reference)", reference_iqm))
        rows = [[name, str(c["seeds"]), _ci({"mean": c["iqm"], **c})] for name, c in cells]
        lines += _table(["learner", "seeds", "return IQM [95% CI]"], rows)
        lines += [
            "",
            "IQM: the mean of the middle 50% of all its episode returns pooled over its training seeds; "
            "CI: stratified bootstrap, episodes resampled within each training seed.",
        ]
    switches = comparison["switches"]
    if switches:
        labels = list(comparison["policies"])
        lines += ["", "Per switch:", ""]
        rows = []
        for name, sw in switches.items():
            cells = [
                "{decisions} / {falls} / {share}".format(
                    decisions=c["decisions"], falls=c["falls"], share=_share(c["departs_share"])
                )
                if (c := sw["policies"].get(label))
                else "-"
                for label in labels
            ]
            rows.append([name, *cells])
        lines += _table(["switch", *(f"{label}: dec / falls / ≠ argmin" for label in labels)], rows)
        lines += [
            "",
            "dec: the policy's decisions of that switch; falls: its episodes that fell after such a "
            "decision; ≠ argmin: the share of those decisions where it took another candidate than eq. 16's "
            f"(GaitChoice: rows by the gait switched to, '{GAIT_KEPT}' for a keep; ≠ argmin: another gait "
            "than the least predicted cost's).",
        ]
        choosers = list(offline["choosers"]) if offline else []
        if choosers:
            lines += [""]
            rows = [
                [
                    name,
                    str(sw["oracle_decisions"]),
                    *(_num(sw["mean_regret"].get(c), ".3f") for c in choosers),
                ]
                for name, sw in switches.items()
                if sw["oracle_decisions"]
            ]
            lines += _table(["switch", "oracle decisions", *(f"{c} regret" for c in choosers)], rows)
            lines += [
                "",
                "regret: at the oracle's recorded decisions of that switch, the mean realized cost of the "
                "chooser's pick above the least.",
            ]
    for note in comparison.get("notes", []):
        lines += ["", f"Note: {note}"]
    return "\n".join(lines) + "\n"
