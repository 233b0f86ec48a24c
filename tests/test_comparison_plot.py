"""The comparison's figure: the zoom panel's limits on known cells, and one panel or two written."""

from __future__ import annotations

from pathlib import Path

import pytest

from baselines.analysis.comparison_plot import near_reference_limits, plot_paired_differences


def _cell(mean: float, low: float | None, high: float | None) -> dict[str, float | None]:
    return {"mean": mean, "low": low, "high": high}


def test_near_reference_limits_hold_zero_and_the_near_policies_cis() -> None:
    far = _cell(-120.0, -134.0, -108.0)
    near = [_cell(6.0, 5.0, 9.0), _cell(2.0, -1.0, 4.0), _cell(3.0, None, None)]
    low, high = near_reference_limits([far, *near])
    # the near CIs span [-1, 9]; padded by 8% of 10
    assert (low, high) == pytest.approx((-1.8, 9.8))
    assert near_reference_limits(near) is None  # every policy near: one panel
    assert near_reference_limits([]) is None
    # all near positive CIs still hold 0
    assert near_reference_limits([far, _cell(6.0, 5.0, 9.0)]) == pytest.approx((-0.72, 9.72))


def _comparison(cells: dict[str, dict[str, float | None]]) -> dict:
    policies = {"argmin": {"difference_to_reference": _cell(0.0, 0.0, 0.0)}}
    policies.update({label: {"difference_to_reference": c} for label, c in cells.items()})
    return {"settings": {"reference": "argmin", "episodes": 5}, "policies": policies}


def test_the_figure_is_written_with_one_panel_or_two(tmp_path: Path) -> None:
    one = plot_paired_differences(_comparison({"ppo": _cell(6.0, 5.0, 9.0)}), tmp_path / "one.png")
    two = plot_paired_differences(
        _comparison({"random": _cell(-120.0, -134.0, -108.0), "ppo": _cell(6.0, 5.0, 9.0)}),
        tmp_path / "two.png",
    )
    assert one.stat().st_size > 5000 and two.stat().st_size > 5000
