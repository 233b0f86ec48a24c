"""The dense QPs (:mod:`gait_env.core.mpc.mpc_dense`) of K contact plans from one state, built together.

Scoring switch candidates builds K QPs that share the state's part (:class:`StepTerms`) and
differ in their plans and feet. One compiled call (:func:`mpc_kernels.batch_kernel`) builds all
K, each with :func:`mpc_dense.plan_problem`'s kernel arithmetic (the same function fills each
plan's H, q and S), into one flat buffer; each problem's arrays are views of it. The tests
compare the problems with :func:`mpc_dense.plan_problem` and its numpy twin
(:func:`gait_env.core.twins.plan_problem_twin`).
"""

from __future__ import annotations

import numpy as np

from gait_env.core.kernels import mpc_kernels
from gait_env.core.mpc.mpc_dense import DenseProblem, StepTerms, kernel_tables


def plan_problems(terms: StepTerms, feet_world: np.ndarray, contact_plans: np.ndarray) -> list[DenseProblem]:
    """The QPs in y of K contact plans (K, h, 4) with stance feet (K, h, 4, 3), world, m.

    Equals ``[mpc_dense.plan_problem(terms, feet_world[i], contact_plans[i]) for i in range(K)]``
    (the same kernel code per plan). The problems' H, q and S are views of shared buffers.
    """
    tb = terms.tables
    active = np.ascontiguousarray(contact_plans, dtype=bool)
    hessians, gradients, step_all, ang_all, counts = mpc_kernels.batch_kernel(
        active, np.ascontiguousarray(feet_world, dtype=float), *kernel_tables(terms)
    )
    problems = []
    first = at = 0
    for i, n in enumerate(counts.tolist()):
        last = first + n
        problems.append(
            DenseProblem(
                hessians[at : at + 9 * n * n].reshape(3 * n, 3 * n),
                gradients[3 * first : 3 * last],
                terms.constant,
                active[i],
                step_all[first:last],
                ang_all[first:last],
                terms.free,
                terms.theta_gain,
                tb,
            )
        )
        at += 9 * n * n
        first = last
    return problems
