r"""piqp's dense solver for the MPC's QP in friction coordinates (:mod:`gait_env.core.mpc.mpc_dense`).

**Rows only when needed.** piqp first solves with the two rows per foot dropped. If that optimum keeps
to the two dropped faces too, it is feasible for the QP and optimal for a relaxation of it,
so it is the QP's optimum; otherwise the QP is solved again with the rows. The bounds hold
the faces that running forward presses: in the bench's 1 m/s trot f_x = mu f_z is reached
in 5 to 27 of 116 QPs, f_x = -mu f_z and f_y = mu f_z in at most 1, so the second solve is
rare (the JSON's ``second_solve_share``); a relaxed solve takes 60 to 70 % of the full one.

**Units, and piqp's preconditioner off.** The QP comes in y, forces in units of 1000 N
(:data:`mpc_dense.FORCE_SCALE_N`), and piqp's own Ruiz preconditioning is switched off:
posed in these units the QP needs no rescaling, and piqp's would undo the choice of units
(with it on, the units made no difference) and costs time at every setup. Measured on the
bench's recorded trot, piqp then stops after 4 to 5 iterations instead of 8 to 9 (units of
22 N with the preconditioner, the first version); on 150 generated problems of every gait,
6.5 against 8.3 on average, with no failure. Residuals are held to :data:`PIQP_RESIDUAL_N`
newtons whatever the units.

**Set up, not updated.** :class:`PiqpDense` keeps one ``piqp.DenseSolver`` per number of stance
forces (the trot's plans all hold the same number) with its constant rows and bounds, and
sets it up with each step's P and c (not ``update``: see the class for why; it costs the
same). piqp 0.7 has no warm start (an interior point method starts from its own point;
upstream's warm-start work is not released), so nothing of the last plan is passed on.

**Tolerance.** piqp stops on an absolute duality gap of :data:`PIQP_GAP_ABS` (no relative
term) and absolute residuals of :data:`PIQP_RESIDUAL_N` N. The Hessian is at least
2 alpha I, so an objective within delta of the optimum leaves the forces at most
sqrt(delta / alpha) from it (2-norm): with delta = 1e-8 and alpha = 4e-5, 0.016 N
(:data:`FORCE_BOUND_N`). The gap was chosen from measurements against clarabel at 1e-12:
from 1e-5 down to 1e-8 piqp takes the same iterations (it converges fast enough to
overshoot any of them) and the forces the same error, so the tightest of them is free. At
1e-8, on the bench's recorded 1 m/s trot (116 QPs per horizon; the ``mpc`` section's
``h*_piqp_accuracy`` rows), the forces lie within 1.1e-6 N (2-norm) of clarabel's at horizon 10
and 1.5e-5 N at horizon 16; on 150 generated problems of every gait, 3.1e-3 N.
``tests/test_mpc_dense.py`` holds generated problems to the stated bound.
"""

from __future__ import annotations

import numpy as np
import piqp

from gait_env.core.kernels.mpc_kernels import relaxed_inside
from gait_env.core.mpc.mpc_dense import FORCE_SCALE_N

# piqp's stopping rule (see the module docstring for the force bound it gives).
PIQP_GAP_ABS = 1e-8
PIQP_RESIDUAL_N = 1e-7  # passed to piqp in y units, divided by sigma
FORCE_BOUND_N = 0.016  # sqrt(PIQP_GAP_ABS / alpha) at alpha = 4e-5, the default force weight
# Where the optimal cost is itself the result (scoring switch candidates, eq. 16), the
# gap is the cost's error: candidate costs are 1.4 to 3.8 (trot at 1 and 2 m/s into gallop or
# bound), and 1e-10 keeps them within 3e-11 relative of clarabel's at 1e-13 (1e-9: 2e-10).
COST_GAP_ABS = 1e-10
# A relaxed optimum that leaves a dropped face by at most this, N, counts as inside: well
# below the 1e-6 N the pyramid is held to.
RELAXED_SLACK_N = 1e-9


def friction_constraints(
    num_forces: int, mu: float, fz_max_n: float, scale_n: float = FORCE_SCALE_N
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """G (2 n, 3 n) F-ordered, h_u (2 n,) and bounds x_l, x_u (3 n,) of n forces in y."""
    rows = np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])
    g = np.asfortranarray(np.kron(np.eye(num_forces), rows))
    lower = np.zeros(3 * num_forces)
    upper = np.tile([2.0 * mu * fz_max_n / scale_n, np.inf, np.inf], num_forces)
    return g, np.zeros(2 * num_forces), lower, upper


def capped_upper(upper: np.ndarray, fz_caps: np.ndarray, mu: float, scale_n: float) -> np.ndarray:
    """A copy of the bounds ``upper`` (3 n, or longer with rows after them) of
    :func:`friction_constraints` with each force's own normal-force cap ``fz_caps`` (n,), N,
    each at most the pyramid's ``fz_max_n``: the bound of s = 2 mu f_z / sigma, the first of
    each force's three entries. The cached bounds serve every solve of this size: not changed."""
    out = upper.copy()
    out[0 : 3 * len(fz_caps) : 3] = 2.0 * mu * np.asarray(fz_caps) / scale_n
    return out


class PiqpDense:
    """piqp's dense solver, one per number of stance forces, set up with each step's P and c.

    Each solve first drops the two rows per foot (the relaxation keeps the three faces
    that are bounds); if its optimum keeps to the dropped faces as well it is the QP's
    optimum, else the QP is solved again with the rows (see the module docstring).

    Why ``setup`` and not ``update`` each step: piqp's update carries the solver's
    regularization from the last solve into the next, so the forces would depend on the
    solver's history (by 1e-14 N here), and an env's same-seed episodes, or a controller
    restored from a snapshot (a copy of this object has no solvers), would no longer replay
    bit for bit. Set up again, a solve depends on its QP only, and it costs the same: on the
    bench's recorded trot 0.31 ms either way at horizon 10, 0.80 against 0.81 ms at 16. The
    constant parts (G, h, the bounds) are made once per size and passed again.

    Args:
        mu, fz_max_n: the friction pyramid (see :func:`friction_constraints`).
        gap_abs: piqp's absolute duality gap (:data:`PIQP_GAP_ABS`, or :data:`COST_GAP_ABS`
            where the cost is the result).
        scale_n: sigma, N (the same as the problem's :func:`friction_transform`).
        relax_first: try without the rows first. False where the dropped faces bind often:
            the candidates' gallop and bound entries press them in 40 to 60 % of their QPs,
            and there the rows from the start are 15 to 20 % faster.
    """

    def __init__(
        self,
        mu: float,
        fz_max_n: float,
        gap_abs: float = PIQP_GAP_ABS,
        relax_first: bool = True,
        scale_n: float = FORCE_SCALE_N,
    ) -> None:
        self.mu, self.fz_max_n, self.gap_abs, self.relax_first = mu, fz_max_n, gap_abs, relax_first
        self.scale_n = scale_n
        self._relaxed: dict[int, tuple[piqp.DenseSolver, tuple]] = {}
        self._full: dict[int, tuple[piqp.DenseSolver, tuple]] = {}
        self.solves = 0  # QPs asked for
        self.second_solves = 0  # of those, how many needed the rows

    def __getstate__(self) -> dict:
        # piqp's solvers cannot be pickled or copied; they hold nothing a solve depends on.
        state = dict(self.__dict__)
        state["_relaxed"], state["_full"] = {}, {}
        return state

    def _solver(self, n3: int, rows: bool) -> tuple[piqp.DenseSolver, tuple]:
        solvers = self._full if rows else self._relaxed
        entry = solvers.get(n3)
        if entry is None:
            solver = piqp.DenseSolver()
            settings = solver.settings
            settings.eps_abs = PIQP_RESIDUAL_N / self.scale_n
            settings.preconditioner_iter = 0  # posed in its own units (module docstring)
            settings.eps_rel = 0.0
            settings.eps_duality_gap_abs = self.gap_abs
            settings.eps_duality_gap_rel = 0.0
            g, h_u, lower, upper = friction_constraints(n3 // 3, self.mu, self.fz_max_n, self.scale_n)
            constant = (None, None, g, None, h_u, lower, upper) if rows else (None,) * 5 + (lower, upper)
            entry = solvers[n3] = (solver, constant)
        return entry

    def _run(
        self, hessian: np.ndarray, gradient: np.ndarray, rows: bool, fz_caps: np.ndarray | None
    ) -> np.ndarray | None:
        solver, constant = self._solver(len(gradient), rows)
        if fz_caps is not None:
            constant = (*constant[:-1], capped_upper(constant[-1], fz_caps, self.mu, self.scale_n))
        solver.setup(hessian.T, gradient, *constant)
        if solver.solve() != piqp.PIQP_SOLVED:
            return None
        return solver.result.x.copy()

    def solve(
        self, hessian: np.ndarray, gradient: np.ndarray, fz_caps: np.ndarray | None = None
    ) -> np.ndarray | None:
        """y (3n,) minimizing 1/2 y^T H y + q^T y in the friction pyramid, or None if piqp fails.

        ``hessian`` (3n, 3n) symmetric, C-ordered (its transpose is passed, F-ordered, no copy).
        ``fz_caps``: (n,) each force's own normal-force cap, N, at most ``fz_max_n`` (None:
        ``fz_max_n`` for all; :func:`gait_env.core.mpc.torque_caps.first_step_caps`).
        """
        self.solves += 1
        if not self.relax_first:
            return self._run(hessian, gradient, True, fz_caps)
        y = self._run(hessian, gradient, False, fz_caps)
        if y is not None and relaxed_inside(y, RELAXED_SLACK_N / self.scale_n):
            return y
        self.second_solves += 1
        return self._run(hessian, gradient, True, fz_caps)
