"""The one leg order of the project.

Every array with a leg axis puts it first, in this order: shape (4, ...) with
index 0 = front right, 1 = front left, 2 = hind right, 3 = hind left. This is
Cheetah-Software's order; every plot labels its legs from ``LEG_NAMES``.
"""

from __future__ import annotations

from enum import IntEnum


class Leg(IntEnum):
    """Index of a leg along the leading axis of every (4, ...) array."""

    FR = 0
    FL = 1
    HR = 2
    HL = 3


NUM_LEGS = 4
LEGS: tuple[Leg, ...] = tuple(Leg)
LEG_NAMES: tuple[str, ...] = tuple(leg.name for leg in Leg)
# +1 for legs on the left side of the body (positive y in the body frame).
LEG_SIDE_SIGN: tuple[int, ...] = (-1, 1, -1, 1)
# +1 for front legs (positive x in the body frame).
LEG_FRONT_SIGN: tuple[int, ...] = (1, 1, -1, -1)
