r"""The dense MPC's per-step build, compiled: :mod:`gait_env.core.mpc.mpc_dense` in scalar loops.

The mathematics, the frames and the units are :mod:`gait_env.core.mpc.mpc_dense`'s (its module
docstring); its numpy twins (:mod:`gait_env.core.twins`: ``step_terms_twin``,
``plan_problem_twin``, ``predict_twin``) are the plain statement of the same arithmetic, and the
tests hold these kernels to them and to :meth:`ConvexMPC.build`. Why compiled: the arrays are
small (h <= 16 steps, n <= 64 forces), so numpy's per-call overhead over some 60 calls would be
most of the build; one call here does the whole step. What changes in the writing, not the value:

- the affine map from (x0, x_ref) (``HorizonTables.affine``, mostly zeros) is written out
  term by term;
- the angular weight M_w and the Hessian are summed over their nonzero blocks only (block
  (k, s) of Theta is zero for k < s), and the Hessian's lower blocks are copied from the upper
  ones (H is symmetric by construction; numpy's rounding differed between the two by 1e-16
  relative).

Results therefore equal the numpy ones to rounding, not bit for bit (summation orders differ
from BLAS'); fastmath is off, so each kernel gives the same bits on every call.

Shapes: h steps, n stance forces of one plan, K plans. Arrays are float64 and C-ordered.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gait_env.core.kernels import kernel_cache

# Before the first @njit(cache=True): a cache folder where numba would find none. These kernels
# compile in no other file's code, so numba's own check of this file keeps their cache fresh
# (kernel_cache.KERNEL_MODULES, the leg kernels' stale check, leaves them out).
kernel_cache.configure()

_STATE_DIM = 13  # lumped_model.STATE_DIM (not imported: numba caches against this file only)


@njit(cache=True)
def step_terms_kernel(
    x0,
    x_ref,
    dt,
    q2,
    inertia_inv,
    pv_gain,
    transform,
    free,
    origins,
    inertia_w,
    theta,
    weighted,
    grad_ang,
    grad_lin_y,
):
    """The part of the QP set by the state, the reference and the yaw (``mpc_dense.step_terms``),
    into the caller's arrays (numba's boxing of a returned array costs more than a fresh
    ``np.empty`` passed in).

    Args:
        x0: (13,) measured state; x_ref: (h, 13) reference x_1 .. x_h.
        dt: MPC step, s. q2: (13,) 2 diag(Q), 0 for gravity.
        inertia_inv: (3, 3) inverse body inertia, body frame, 1/(kg m^2).
        pv_gain: (2h, h) ``HorizonTables.pv_gain`` (p then v rows per force sum of step s).
        transform: (3, 3) sigma T.

        free (h, 13), origins (h, 3) m, inertia_w (h, 3, 3) world frame, theta (3h, 3h),
            weighted (3h, 3h), grad_ang (3h,), grad_lin_y (h, 3): out, the fields of
            ``mpc_dense.StepTerms``; theta, weighted and grad_lin_y must come zeroed (only their
            nonzero blocks are written), the others are written whole.

    Returns:
        constant: the QP's constant term.
    """
    h = x_ref.shape[0]
    # C_k = dt sum_{i <= k} R_z(psi_i)^T, yaw: the measured one, then the reference's.
    cum = np.zeros((h, 3, 3))
    rot = np.zeros((3, 3))
    rot[2, 2] = 1.0
    tmp = np.empty((3, 3))
    sum_c = 0.0
    sum_s = 0.0
    for k in range(h):
        yaw = x0[2] if k == 0 else x_ref[k - 1, 2]
        c, s = math.cos(yaw), math.sin(yaw)
        sum_c += c
        sum_s += s
        cum[k, 0, 0] = sum_c * dt
        cum[k, 0, 1] = sum_s * dt
        cum[k, 1, 0] = -sum_s * dt
        cum[k, 1, 1] = sum_c * dt
        cum[k, 2, 2] = (k + 1.0) * dt
        # I_w^-1 = R I^-1 R^T, R = R_z(psi).
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c, -s, s, c
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for d in range(3):
                    acc += rot[a, d] * inertia_inv[d, b]
                tmp[a, b] = acc
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for d in range(3):
                    acc += tmp[a, d] * rot[b, d]
                inertia_w[k, a, b] = acc

    # The free response's residual x_{k+1} - x_ref,k (gravity carried as state 12).
    res = np.empty((h, _STATE_DIM))
    for k in range(h):
        k1dt = (k + 1.0) * dt
        for a in range(3):
            acc = x0[a]
            for b in range(3):
                acc += cum[k, a, b] * x0[6 + b]
            res[k, a] = acc - x_ref[k, a]
            res[k, 3 + a] = x0[3 + a] + k1dt * x0[9 + a] - x_ref[k, 3 + a]
            res[k, 6 + a] = x0[6 + a] - x_ref[k, 6 + a]
            res[k, 9 + a] = x0[9 + a] - x_ref[k, 9 + a]
        res[k, 5] += (k * (k + 1) / 2.0) * dt * dt * x0[12]
        res[k, 11] += k1dt * x0[12]
        res[k, 12] = x0[12] - x_ref[k, 12]
    constant = 0.0
    for k in range(h):
        for i in range(_STATE_DIM):
            constant += res[k, i] * res[k, i] * q2[i]
    constant *= 0.5

    # Arm origins: p_0, moved on in x, y by v_0 and the reference velocities of the steps before.
    ox, oy = x0[3], x0[4]
    for k in range(h):
        if k == 1:
            ox += dt * x0[9]
            oy += dt * x0[10]
        elif k > 1:
            ox += dt * x_ref[k - 2, 9]
            oy += dt * x_ref[k - 2, 10]
        origins[k, 0], origins[k, 1], origins[k, 2] = ox, oy, x0[5]

    # (sigma T)^T times the linear part of the gradient, per step s.
    glin = np.empty(3)
    for s in range(h):
        for a in range(3):
            acc = 0.0
            for k in range(s, h):
                p_part = pv_gain[k, s] * q2[3 + a] * res[k, 3 + a]
                acc += p_part + pv_gain[h + k, s] * q2[9 + a] * res[k, 9 + a]
            glin[a] = acc
        for b in range(3):
            acc = 0.0
            for a in range(3):
                acc += transform[a, b] * glin[a]
            grad_lin_y[s, b] = acc

    # Theta_{k+1} per dw_s: C_k - C_s for k >= s (zero blocks above the diagonal).
    for k in range(h):
        for s in range(k + 1):
            for a in range(3):
                for b in range(3):
                    theta[3 * k + a, 3 * s + b] = cum[k, a, b] - cum[s, a, b]
    # 2 M_w = Theta^T 2Q_Theta Theta + the omega part (count of k >= max(s, t) times 2 Q_w).
    for s in range(h):
        for t in range(s, h):
            for b in range(3):
                for c in range(3):
                    acc = 0.0
                    for k in range(t, h):
                        for a in range(3):
                            acc += theta[3 * k + a, 3 * s + b] * q2[a] * theta[3 * k + a, 3 * t + c]
                    if b == c:
                        acc += (h - t) * q2[6 + b]
                    weighted[3 * s + b, 3 * t + c] = acc
                    weighted[3 * t + c, 3 * s + b] = acc
    for s in range(h):
        for b in range(3):
            acc = 0.0
            for k in range(s, h):
                for a in range(3):
                    acc += theta[3 * k + a, 3 * s + b] * q2[a] * res[k, a]
            omega = 0.0
            for k in range(s, h):
                omega += q2[6 + b] * res[k, 6 + b]
            grad_ang[3 * s + b] = acc + omega
    for k in range(h):
        for i in range(_STATE_DIM):
            free[k, i] = res[k, i] + x_ref[k, i]
    return constant


@njit(cache=True)
def _fill_plan(
    step_of, feet, origins, inertia_w, weighted, grad_ang, grad_lin_y, lin_y, arm_to_phi, reg,
    hessian, gradient, ang,
):  # fmt: skip
    """One plan's H (3n, 3n), q (3n,) and S (n, 3, 3) into the given arrays.

    ``feet``: (n, 3) the forces' stance points, world, m; the rest as :func:`plan_kernel`.
    """
    n = step_of.shape[0]
    h3 = weighted.shape[0]
    phi = np.empty((3, 3))
    # S_j = I_w(psi_s)^-1 [r_j]_x dt sigma T, r_j = foot - the arms' origin of its step.
    for j in range(n):
        s = step_of[j]
        r0 = feet[j, 0] - origins[s, 0]
        r1 = feet[j, 1] - origins[s, 1]
        r2 = feet[j, 2] - origins[s, 2]
        for a in range(3):
            for b in range(3):
                i = 3 * a + b
                phi[a, b] = r0 * arm_to_phi[0, i] + r1 * arm_to_phi[1, i] + r2 * arm_to_phi[2, i]
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for d in range(3):
                    acc += inertia_w[s, a, d] * phi[d, b]
                ang[j, a, b] = acc
    # S_j^T M_w[(s_j, .), :]: (3, 3h) per force, then times S_l per block (upper blocks only).
    right = np.empty((3, h3))
    for j in range(n):
        s = step_of[j]
        for a in range(3):
            for col in range(h3):
                right[a, col] = (
                    ang[j, 0, a] * weighted[3 * s, col]
                    + ang[j, 1, a] * weighted[3 * s + 1, col]
                    + ang[j, 2, a] * weighted[3 * s + 2, col]
                )
        for a in range(3):
            acc = 0.0
            for b in range(3):
                acc += ang[j, b, a] * grad_ang[3 * s + b]
            gradient[3 * j + a] = acc + grad_lin_y[s, a]
        for m in range(j, n):  # the second force (l of the docstring's H[j, l])
            t = step_of[m]
            for a in range(3):
                for c in range(3):
                    acc = 0.0
                    for d in range(3):
                        acc += right[a, 3 * t + d] * ang[m, d, c]
                    value = acc + lin_y[3 * s + a, 3 * t + c]
                    if m == j:
                        value += reg[a, c]
                    hessian[3 * j + a, 3 * m + c] = value
                    hessian[3 * m + c, 3 * j + a] = value


@njit(cache=True)
def plan_kernel(
    plan,
    feet,
    origins,
    inertia_w,
    weighted,
    grad_ang,
    grad_lin_y,
    lin_y,
    arm_to_phi,
    reg,
    hessian,
    gradient,
    step_of,
    ang,
):
    """The QP in y of one contact plan (``mpc_dense.plan_problem``), into the caller's arrays
    (fresh ones: see :func:`step_terms_kernel`), n the plan's count of stance entries.

    Args:
        plan: (h, 4) bool contact plan; feet: (h, 4, 3) stance points, world, m.
        origins, inertia_w, weighted, grad_ang, grad_lin_y: :func:`step_terms_kernel`'s.
        lin_y: (3h, 3h) the linear blocks in y; arm_to_phi: (3, 9) r -> [r]_x dt sigma T
            flattened; reg: (3, 3) 2 alpha (sigma T)^T (sigma T).

        hessian (3n, 3n), gradient (3n,), step_of (n,) int64, ang (n, 3, 3) S_j: out, each
            written whole; forces in the order of ``np.nonzero(plan)`` (step, then leg).
    """
    h = plan.shape[0]
    n = step_of.shape[0]
    stance = np.empty((n, 3))
    j = 0
    for k in range(h):
        for leg in range(4):
            if plan[k, leg]:
                step_of[j] = k
                stance[j] = feet[k, leg]
                j += 1
    _fill_plan(
        step_of, stance, origins, inertia_w, weighted, grad_ang, grad_lin_y, lin_y, arm_to_phi, reg,
        hessian, gradient, ang,
    )  # fmt: skip


@njit(cache=True)
def batch_kernel(plans, feet, origins, inertia_w, weighted, grad_ang, grad_lin_y, lin_y, arm_to_phi, reg):
    """The QPs of K plans (K, h, 4) with feet (K, h, 4, 3), as :func:`plan_kernel` per plan.

    Returns:
        hessians: all H_i, each (3 n_i, 3 n_i) C-ordered, one after the other (flat);
        gradients (sum 3 n_i,), step_of (sum n_i,), ang (sum n_i, 3, 3), concatenated plan by
        plan; counts (K,) n_i.
    """
    k_plans, h = plans.shape[0], plans.shape[1]
    counts = np.zeros(k_plans, dtype=np.int64)
    for i in range(k_plans):
        for k in range(h):
            for leg in range(4):
                if plans[i, k, leg]:
                    counts[i] += 1
    total = 0
    size = 0
    for i in range(k_plans):
        total += counts[i]
        size += 9 * counts[i] * counts[i]
    hessians = np.empty(size)
    gradients = np.empty(3 * total)
    step_of = np.empty(total, dtype=np.int64)
    stance = np.empty((total, 3))
    ang = np.empty((total, 3, 3))
    j = 0
    for i in range(k_plans):
        for k in range(h):
            for leg in range(4):
                if plans[i, k, leg]:
                    step_of[j] = k
                    stance[j] = feet[i, k, leg]
                    j += 1
    first = 0
    at = 0
    for i in range(k_plans):
        n = counts[i]
        last = first + n
        _fill_plan(
            step_of[first:last], stance[first:last], origins, inertia_w, weighted, grad_ang, grad_lin_y,
            lin_y, arm_to_phi, reg, hessians[at : at + 9 * n * n].reshape((3 * n, 3 * n)),
            gradients[3 * first : 3 * last], ang[first:last],
        )  # fmt: skip
        at += 9 * n * n
        first = last
    return hessians, gradients, step_of, ang, counts


@njit(cache=True)
def predict_kernel(forces, y, step_of, ang, free, theta, pv_gain):
    """(h, 13) predicted x_1 .. x_h (``DenseProblem.predict``).

    Args:
        forces: (n, 3) stance forces, world, N; y: (3n,) the same in friction coordinates.
        step_of: (n,) step of each force; ang: (n, 3, 3) S_j; free: (h, 13) free response;
        theta: (3h, 3h) Theta per dw; pv_gain: (2h, h) p and v per force sum of a step.
    """
    h = free.shape[0]
    n = step_of.shape[0]
    d_omega = np.zeros((h, 3))  # dw_s = sum of S_j y_j over the forces of step s
    force_sum = np.zeros((h, 3))
    for j in range(n):
        s = step_of[j]
        for a in range(3):
            y_j = y[3 * j : 3 * j + 3]
            d_omega[s, a] += ang[j, a, 0] * y_j[0] + ang[j, a, 1] * y_j[1] + ang[j, a, 2] * y_j[2]
            force_sum[s, a] += forces[j, a]
    states = free.copy()
    omega = np.zeros(3)
    for k in range(h):
        for a in range(3):
            acc = 0.0
            for s in range(k + 1):
                for b in range(3):
                    acc += theta[3 * k + a, 3 * s + b] * d_omega[s, b]
            states[k, a] += acc
            omega[a] += d_omega[k, a]
            states[k, 6 + a] += omega[a]
            p = 0.0
            v = 0.0
            for s in range(k + 1):
                p += pv_gain[k, s] * force_sum[s, a]
                v += pv_gain[h + k, s] * force_sum[s, a]
            states[k, 3 + a] += p
            states[k, 9 + a] += v
    return states


@njit(cache=True)
def quadratic_cost(hessian, gradient, y):
    """1/2 y^T H y + q^T y for H (m, m), q (m,), y (m,) (nan or inf where y is not finite)."""
    m = y.shape[0]
    total = 0.0
    for i in range(m):
        acc = 0.0
        for k in range(m):
            acc += hessian[i, k] * y[k]
        total += y[i] * (0.5 * acc + gradient[i])
    return total


@njit(cache=True)
def solution_kernel(y, hessian, gradient, plan, transform, forces, stance):
    """What a solve gives back (``ConvexMPC.solve_problem``) from the solver's y (3n,), the arrays
    into the caller's (fresh ones: see :func:`step_terms_kernel`).

    Args:
        forces: (h, 4, 3) zeroed, out: world frame, N, zero in swing (only stance entries are
            written). stance: (n, 3) out: the same in the order of y.

    Returns:
        the cost without its constant (:func:`quadratic_cost`); whether y is all finite.
    """
    h = plan.shape[0]
    n = y.shape[0] // 3
    finite = True
    for i in range(3 * n):
        if not math.isfinite(y[i]):
            finite = False
    j = 0
    for k in range(h):
        for leg in range(4):
            if plan[k, leg]:
                y0, y1, y2 = y[3 * j], y[3 * j + 1], y[3 * j + 2]
                for a in range(3):
                    f = transform[a, 0] * y0 + transform[a, 1] * y1 + transform[a, 2] * y2
                    stance[j, a] = f
                    forces[k, leg, a] = f
                j += 1
    return quadratic_cost(hessian, gradient, y), finite


@njit(cache=True)
def relaxed_inside(y, slack):
    """Whether y (3n,) keeps to the two faces the relaxed solve drops, a - s <= slack and
    c - s <= slack per foot (``piqp_dense``); False if any is nan."""
    for j in range(y.shape[0] // 3):
        s = y[3 * j]
        if not (y[3 * j + 1] - s <= slack and y[3 * j + 2] - s <= slack):
            return False
    return True
