"""Swing-foot trajectories: end points, apex, and derivatives against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from gait_env.core.kernels.swing import LIFT_FRACTION, swing_reference

START = np.array([[0.10, -0.11, 0.018], [-0.30, 0.11, 0.018]])
END = np.array([[0.35, -0.09, 0.018], [-0.05, 0.14, 0.030]])
APEX_M = 0.06
DURATION_S = np.array([0.13, 0.2])


def _at(s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return swing_reference(START, END, APEX_M, np.full(2, s), DURATION_S)


def test_starts_at_lift_off_and_ends_at_the_foothold_at_rest() -> None:
    pos0, vel0, _ = _at(0.0)
    pos1, vel1, _ = _at(1.0)
    np.testing.assert_allclose(pos0, START, atol=1e-12)
    np.testing.assert_allclose(pos1, END, atol=1e-12)
    np.testing.assert_allclose(vel0, 0.0, atol=1e-12)
    np.testing.assert_allclose(vel1, 0.0, atol=1e-12)


def test_rises_before_it_travels_and_peaks_at_mid_swing() -> None:
    pos, _, _ = _at(LIFT_FRACTION)
    np.testing.assert_allclose(pos[:, :2], START[:, :2], atol=1e-12)
    assert np.all(pos[:, 2] > START[:, 2] + 0.005)
    mid, _, _ = _at(0.5)
    np.testing.assert_allclose(mid[:, 2], np.maximum(START[:, 2], END[:, 2]) + APEX_M, atol=1e-12)
    heights = np.array([_at(s)[0][:, 2] for s in np.linspace(0.0, 1.0, 101)])
    assert np.all(heights.max(axis=0) <= mid[:, 2] + 1e-12)


@pytest.mark.parametrize("s", [0.05, 0.2, 0.37, 0.5 - 1e-3, 0.5 + 1e-3, 0.63, 0.8, 0.95])
def test_velocity_and_acceleration_are_the_derivatives(s: float) -> None:
    ds = 1e-6
    (p_lo, v_lo, _), (_, v, a), (p_hi, v_hi, _) = _at(s - ds), _at(s), _at(s + ds)
    dt = 2.0 * ds * DURATION_S[:, None]
    np.testing.assert_allclose(v, (p_hi - p_lo) / dt, atol=1e-5)
    np.testing.assert_allclose(a, (v_hi - v_lo) / dt, rtol=1e-5, atol=1e-3)


def test_progress_outside_the_swing_is_clamped() -> None:
    for inside, outside in ((0.0, -0.2), (1.0, 1.3)):
        for got, want in zip(_at(outside)[:2], _at(inside)[:2], strict=True):
            np.testing.assert_array_equal(got, want)
