"""The dense QPs (:mod:`gait_env.core.mpc_dense`) of K contact plans from one state, built together.

Scoring transition candidates builds K QPs that share the state's part (:class:`StepTerms`) and
differ in their plans and feet. :func:`mpc_dense.plan_problem` per plan spends most of its time
in numpy's per-call overhead on small arrays; here everything that is per force (the moment
arms, S_j, the gradient, S_j^T times M_w's rows of its step) is computed once for the forces of
all K plans, concatenated, and only the gather of each plan's columns and the product with
S_l stay per plan (its size is each plan's own), with the part no state changes kept per plan
shape. The arithmetic is
:func:`mpc_dense.plan_problem`'s (the regularization added with the linear blocks rather than
after them: a rounding); the tests compare the problems to rounding.
"""

from __future__ import annotations

import itertools
import weakref

import numpy as np

from gait_env.core.mpc_dense import DenseProblem, HorizonTables, StepTerms

# Per horizon's tables, per plan shape (the steps of its forces): the plan's columns (3n,) in
# the (3h)-wide step blocks and the Hessian's part that no state changes, the linear blocks
# plus the force regularization, (n, 3, 3n). Plan shapes recur (the gaits are periodic), as
# in HorizonTables' own caches.
_FIXED: weakref.WeakKeyDictionary[HorizonTables, dict[bytes, tuple[np.ndarray, np.ndarray]]] = (
    weakref.WeakKeyDictionary()
)


def _fixed_part(tables: HorizonTables, step_of: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    per_plan = _FIXED.setdefault(tables, {})
    key = step_of.tobytes()
    entry = per_plan.get(key)
    if entry is None:
        n = len(step_of)
        columns = (step_of[:, None] * 3 + np.arange(3)).reshape(-1)
        index = tables.gather_index(step_of)
        fixed = tables.lin_y.take(index).reshape(n, 3, 3 * n) + tables.force_reg(n).reshape(n, 3, 3 * n)
        entry = per_plan[key] = (columns, fixed)
    return entry


def plan_problems(terms: StepTerms, feet_world: np.ndarray, contact_plans: np.ndarray) -> list[DenseProblem]:
    """The QPs in y of K contact plans (K, h, 4) with stance feet (K, h, 4, 3), world, m.

    Equals ``[mpc_dense.plan_problem(terms, feet_world[i], contact_plans[i]) for i in range(K)]``
    up to rounding.
    """
    tb = terms.tables
    h = tb.horizon
    active = np.asarray(contact_plans, dtype=bool)
    plan_of, step_all, leg_all = np.nonzero(active)  # forces of every plan, plan by plan
    total = len(plan_of)
    arms = feet_world[plan_of, step_all, leg_all] - terms.origins[step_all]
    # dw of force j per y_j: I_w(psi_s)^-1 [r_j]_x dt sigma T, for all forces at once.
    ang_all = terms.inertia_inv[step_all] @ (arms @ tb.arm_to_phi).reshape(total, 3, 3)
    ang_t_all = np.swapaxes(ang_all, 1, 2)
    grad_all = (ang_t_all @ terms.grad_ang.reshape(h, 3)[step_all][:, :, None]).reshape(total, 3)
    grad_all += terms.grad_lin_y[step_all]
    # S_j^T M_w[(s_j, .), :] for every force, (total, 3, 3h): each plan keeps its own columns.
    right_all = ang_t_all @ terms.weighted_ang.reshape(h, 3, 3 * h)[step_all]
    bounds = np.searchsorted(plan_of, np.arange(len(active) + 1))
    problems = []
    for i, (lo, hi) in enumerate(itertools.pairwise(bounds)):
        step_of, ang, n = step_all[lo:hi], ang_all[lo:hi], hi - lo
        columns, fixed = _fixed_part(tb, step_of)
        # H[(j, a), (l, c)] = S_j^T M_w[s_j, s_l] S_l + (sigma T)^T M_lin[s_j, s_l] (sigma T) + reg.
        right = right_all[lo:hi].take(columns, axis=2)  # (j, a, (l, d)); M is symmetric
        both = right.reshape(3 * n, n, 3).transpose(1, 0, 2) @ ang  # (j, (l, c), a)
        hessian = np.add(both.transpose(0, 2, 1), fixed).reshape(3 * n, 3 * n)
        problems.append(
            DenseProblem(
                hessian,
                grad_all[lo:hi].reshape(-1),
                terms.constant,
                active[i],
                step_of,
                ang,
                terms.free,
                terms.theta_gain,
                tb,
            )
        )
    return problems
