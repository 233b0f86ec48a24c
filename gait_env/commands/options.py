"""Argument types shared by the commands' parsers."""

from __future__ import annotations

import argparse
import math


def finite_float(text: str) -> float:
    """The argparse ``type`` of every float option: a finite number (NaN and infinities are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value
