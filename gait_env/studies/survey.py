"""The acceptance cases of the locomotion stack and of the transitions, run in MuJoCo.

Every case runs 20 s from the home keyframe (seed 0). Locomotion cases hold one gait at
one command; transition cases switch at 10 s to the candidate of least MPC cost
(the paper's eq. 16). :func:`run_survey` returns one summary row per case; the ``gait-env
survey`` command prints them as a Markdown table and writes them as JSON.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from gait_env._moved import renamed
from gait_env.core.planning.reference import Command
from gait_env.studies.gait_run import RunSpec, run_gait
from gait_env.studies.switch_run import SwitchSpec, run_switch

DURATION_S = 20.0


@dataclass(frozen=True)
class GaitCase:
    """One gait at one command (vx, vy m/s, yaw rate rad/s)."""

    gait: str
    vx: float
    yaw_rate: float = 0.0


@dataclass(frozen=True)
class SurveySwitchCase:
    """A switch from one gait at one speed to another gait at another speed, m/s."""

    from_gait: str
    to_gait: str
    speed_from: float
    speed_to: float


GAIT_CASES: tuple[GaitCase, ...] = (
    GaitCase("stand", 0.0),
    GaitCase("walk", 0.3),
    *(GaitCase("trot", v) for v in (0.0, 0.5, 1.0, 1.5, 2.0)),
    GaitCase("trot", 0.5, 1.0),
    GaitCase("pace", 0.5),
    GaitCase("pronk", 0.5),
    *(GaitCase("bound", v) for v in (1.0, 1.5, 2.0, 2.5)),
    *(GaitCase("gallop", v) for v in (1.5, 2.0, 2.5, 3.0)),
)

# The speeds sit on either side of the speed schedule's thresholds (trot / bound at
# 1.6 m/s, bound / gallop at 2.3 m/s) where the gaits meet; the others at the speeds the
# target gaits hold.
SWITCH_CASES: tuple[SurveySwitchCase, ...] = (
    SurveySwitchCase("trot", "bound", 1.4, 1.8),
    SurveySwitchCase("trot", "gallop", 1.8, 2.4),
    SurveySwitchCase("gallop", "bound", 2.5, 2.1),
    SurveySwitchCase("bound", "trot", 1.8, 1.4),
    SurveySwitchCase("trot", "pace", 0.5, 0.5),
    SurveySwitchCase("trot", "pronk", 0.5, 0.5),
    SurveySwitchCase("walk", "trot", 0.3, 0.5),
)


def _run_gait(case: GaitCase) -> dict[str, Any]:
    spec = RunSpec(case.gait, Command(case.vx, 0.0, case.yaw_rate), DURATION_S, seed=0)
    summary = run_gait(spec).summary()
    return {"kind": "gait", **summary}


def _run_switch(case: SurveySwitchCase) -> dict[str, Any]:
    spec = SwitchSpec(
        case.from_gait, case.to_gait, case.speed_from, case.speed_to, DURATION_S / 2, "best", DURATION_S
    )
    return {"kind": "transition", **run_switch(spec).summary()}


def run_survey(jobs: int = 2, gaits: bool = True, transitions: bool = True) -> list[dict[str, Any]]:
    """Run the cases in ``jobs`` processes; rows in the order of the case lists."""
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = []
        if gaits:
            futures += [pool.submit(_run_gait, case) for case in GAIT_CASES]
        if transitions:
            futures += [pool.submit(_run_switch, case) for case in SWITCH_CASES]
        return [future.result() for future in futures]


# The old names of this module's renamed functions and classes, for one release (with a warning).
__getattr__ = renamed(__name__)
