"""The convex MPC's settings: :class:`MPCConfig`, the state-weight sets, the solvers' options.

No numerics here; :class:`gait_env.core.mpc.convex_mpc.ConvexMPC` reads these.
"""

from __future__ import annotations

from dataclasses import dataclass

from gait_env.config_loader import check_range
from gait_env.errors import ConfigError

# MIT Cheetah-Software weights, order (roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz).
CHEETAH_STATE_WEIGHTS = (0.25, 0.25, 10.0, 2.0, 2.0, 50.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1)
# The project's default: Cheetah-Software's, with the height weight raised from 50 to 200
# and the horizontal position weight from 2 to 5. With 50 the trunk rides 1.6 cm above the
# reference in a 1 m/s trot; with position weight 2 a straight trot drifts sideways and
# rolls 22 degrees (10 s at 1 m/s), with 5 it holds within 6 degrees.
DEFAULT_STATE_WEIGHTS = (0.25, 0.25, 10.0, 5.0, 5.0, 200.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1)

# Solver options through qpsolvers: tight enough for the friction pyramid to hold to 1e-6 N.
# (The dense paths of daqp and piqp, the default, set theirs in gait_env.core.mpc.daqp_dense and
# gait_env.core.mpc.piqp_dense; these apply where ConvexMPC goes through qpsolvers.)
SOLVER_OPTIONS: dict[str, dict[str, object]] = {
    "piqp": {"backend": "dense", "eps_abs": 1e-7, "eps_rel": 1e-7},
    "daqp": {},
    "proxqp": {"eps_abs": 1e-7, "eps_rel": 0.0},
    "clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9},
    "quadprog": {},
    "osqp": {"eps_abs": 1e-7, "eps_rel": 1e-7, "polish": True},
}


@dataclass(frozen=True)
class MPCConfig:
    """Settings of the convex MPC.

    Attributes:
        horizon_steps: MPC steps over the horizon.
        dt_s: length of one MPC step, s (Cheetah-Software: 13 ticks of 0.002 s).
        mu: friction coefficient of the pyramid.
        fz_max_n: largest normal force of one foot, N.
        state_weights: (12,) diagonal of Q, order roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz.
        force_weight: alpha, R = alpha I, 1/N^2.
        solver: daqp (the default) or piqp, which take their own dense path, or another
            qpsolvers solver name (proxqp, clarabel, quadprog, osqp).
    """

    horizon_steps: int = 10
    dt_s: float = 0.026
    mu: float = 0.4
    # Above Cheetah-Software's 120 N: the bound and gallop press against a foot's cap in their
    # one- and two-foot stances (measurements: docs/controller.md#fz_max_n).
    fz_max_n: float = 180.0
    state_weights: tuple[float, ...] = DEFAULT_STATE_WEIGHTS
    force_weight: float = 4e-5
    solver: str = "daqp"

    def __post_init__(self) -> None:
        check_range("horizon_steps", self.horizon_steps, 1, 100)
        check_range("dt_s", self.dt_s, 1e-3, 0.2)
        check_range("mu", self.mu, 0.01, 2.0)
        check_range("fz_max_n", self.fz_max_n, 1.0, 2000.0)
        check_range("force_weight", self.force_weight, 0.0, 1e3)
        if len(self.state_weights) != 12:
            raise ConfigError(f"state_weights needs 12 values, got {len(self.state_weights)}")
        for i, w in enumerate(self.state_weights):
            check_range(f"state_weights[{i}]", w, 0.0, 1e9)
        if self.solver not in SOLVER_OPTIONS:
            raise ConfigError(
                f"solver '{self.solver}' is not supported; choose one of {', '.join(SOLVER_OPTIONS)}"
            )
