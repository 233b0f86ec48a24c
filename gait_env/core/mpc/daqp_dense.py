r"""daqp's dual active-set solver for the MPC's QP in friction coordinates
(:mod:`gait_env.core.mpc.mpc_dense`).

The controller's default solver. The MPC's QP is small and dense (3 n variables for n stance
forces: 60 in a trot at horizon 10, 96 at 16) and few of its constraints bind, the case an
active-set method is made for: Cheetah-Software solves the same QP with qpOASES. It takes a few
iterations a solve and is faster than piqp's dense interior point
(:mod:`gait_env.core.mpc.piqp_dense`) at every horizon (``gait-env bench``'s ``mpc_h*_solve_ms``;
the figures in ``docs/bench.json``).

**The constraints.** In y the pyramid is the bounds 0 <= s <= 2 mu f_max / sigma, a >= 0,
c >= 0, which daqp takes as simple bounds (the first 3 n entries of its bound vectors), and the
two rows per foot a - s <= 0, c - s <= 0 (:func:`gait_env.core.mpc.piqp_dense.friction_constraints`).

**Solved afresh each step.** ``daqp.solve`` sets up a new workspace and starts from an empty
active set at every call: a solve depends on its QP alone, so same-seed episodes and controllers
restored from a snapshot replay bit for bit (a ``daqp.Model`` updated in place would carry its
last active set over: the forces then differ by 1e-15 N with the history, and on these problems
``update`` is slower than a fresh ``solve``).

**Accuracy.** An active-set solver ends on an exact optimum of the active set it found, up to
rounding: no gap tolerance. Its primal tolerance is :data:`DAQP_PRIMAL_TOL_N` newtons (passed in
y units), the 1e-6 N the friction pyramid is held to everywhere. On the bench's recorded trot the
forces lie within 3.3e-6 N (6.1e-7 in the latest run) of clarabel's at 1e-12 at horizon 10 and
1.5e-5 N at 16 (2-norm; the
``mpc`` section's ``h*_accuracy`` rows), and the optimal cost, which scores transition
candidates (eq. 16), is exact to rounding.
"""

from __future__ import annotations

import daqp
import numpy as np

from gait_env.core.mpc.mpc_dense import FORCE_SCALE_N
from gait_env.core.mpc.piqp_dense import capped_upper, friction_constraints

DAQP_PRIMAL_TOL_N = 1e-6  # passed to daqp in y units, divided by sigma
DAQP_SOLVED = 1  # daqp's exit flag of an optimal solve (2: optimal, but a soft constraint is violated)
# Standing in for an absent bound: daqp reads |bound| >= 1e30 as infinite.
_NO_BOUND = 1e30


class DaqpDense:
    """``daqp.solve`` on the QP in friction coordinates, with its constant rows kept per size.

    The interface of :class:`gait_env.core.mpc.piqp_dense.PiqpDense`'s ``solve``: ``solve(H, q,
    fz_caps=None)`` gives y or None (daqp takes the rows from the start: no second solve to count).

    Args:
        mu, fz_max_n: the friction pyramid (see :func:`friction_constraints`).
        scale_n: sigma, N (the same as the problem's :func:`mpc_dense.friction_transform`).
    """

    def __init__(self, mu: float, fz_max_n: float, scale_n: float = FORCE_SCALE_N) -> None:
        self.mu, self.fz_max_n, self.scale_n = mu, fz_max_n, scale_n
        self.primal_tol = DAQP_PRIMAL_TOL_N / scale_n
        self._constant: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _rows(self, n3: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A (2n, 3n), upper (5n,), lower (5n,)): the bounds on y first, then the rows."""
        entry = self._constant.get(n3)
        if entry is None:
            g, h_u, lower, upper = friction_constraints(n3 // 3, self.mu, self.fz_max_n, self.scale_n)
            upper = np.concatenate([np.minimum(upper, _NO_BOUND), h_u])
            lower = np.concatenate([lower, np.full(len(h_u), -_NO_BOUND)])
            entry = self._constant[n3] = (np.ascontiguousarray(g), upper, lower)
        return entry

    def solve(
        self, hessian: np.ndarray, gradient: np.ndarray, fz_caps: np.ndarray | None = None
    ) -> np.ndarray | None:
        """y (3n,) minimizing 1/2 y^T H y + q^T y in the friction pyramid, or None if daqp fails.

        ``hessian`` (3n, 3n) symmetric positive definite, C-ordered. ``fz_caps``: (n,) each
        force's own normal-force cap, N, at most ``fz_max_n`` (None: ``fz_max_n`` for all;
        :func:`gait_env.core.mpc.torque_caps.first_step_caps`).
        """
        a, upper, lower = self._rows(len(gradient))
        if fz_caps is not None:
            upper = capped_upper(upper, fz_caps, self.mu, self.scale_n)
        y, _, flag, _ = daqp.solve(hessian, gradient, a, upper, lower, primal_tol=self.primal_tol)
        return y if flag == DAQP_SOLVED else None
