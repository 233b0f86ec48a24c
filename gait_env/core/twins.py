"""The numpy twins of the core's compiled kernels: the plain statement of the arithmetic that
each kernel writes in scalar loops, kept to hold the kernel to (the tests) and to time it against
(``gait-env bench``). Nothing in the loop calls them.

One naming rule: the twin of ``NAME`` is ``NAME_twin``, with ``NAME``'s arguments and result.
The pure twins are here, above every core folder they read (the layer rule); the one that needs
MuJoCo, the leg tick's, is :mod:`gait_env.control.leg_tick_twin`.

The dense MPC's build (:mod:`gait_env.core.mpc.mpc_dense`; its docstring states the mathematics,
frames and units, :mod:`gait_env.core.kernels.mpc_kernels` compiles it):

- :func:`step_terms_twin`: what one step's QP needs beyond the contact plan and the feet: the free
  response, the moment arms' origin, I_w(psi_k)^-1, Theta_{k+1} per dw_s, the angular weight
  2 M_w and the gradient's parts;
- :func:`plan_problem_twin`: the Hessian and gradient of one contact plan, gathered from the
  (s_j, s_l) blocks through S_j = I_w(psi_s)^-1 [r_j]_x dt sigma T;
- :func:`condense_twin`: the two in turn; :func:`predict_twin`: the states x_1 .. x_h a solution
  gives.

The kernels equal these to rounding, not bit for bit (summation orders differ from BLAS').
"""

from __future__ import annotations

import math

import numpy as np

from gait_env.core.mpc.lumped_model import STATE_DIM
from gait_env.core.mpc.mpc_dense import DenseProblem, HorizonTables, StepTerms


def step_terms_twin(tables: HorizonTables, x0: np.ndarray, x_ref: np.ndarray) -> StepTerms:
    """:func:`~gait_env.core.mpc.mpc_dense.step_terms` in numpy (:class:`StepTerms`)."""
    tb = tables
    h = tb.horizon
    # Yaw of each step's linearization: the measured one, then the reference's.
    cs1 = tb.cs1
    cs1[0, 0], cs1[0, 1] = math.cos(x0[2]), math.sin(x0[2])
    cs1[1:, 0] = np.cos(x_ref[:-1, 2])
    cs1[1:, 1] = np.sin(x_ref[:-1, 2])
    cum_rot_t = ((tb.lower @ cs1) @ tb.rot_t_basis).reshape(h, 3, 3)  # C_k
    inertia_inv = ((cs1[:, :, None] * cs1[:, None, :]).reshape(h, 9) @ tb.inertia_basis).reshape(h, 3, 3)

    buf = tb.in_buffer
    buf[:STATE_DIM] = x0
    buf[STATE_DIM:] = x_ref.reshape(-1)
    lin = tb.affine @ buf
    n_res = STATE_DIM * h
    residual = lin[:n_res].reshape(h, STATE_DIM)
    residual[:, 0:3] += cum_rot_t @ x0[6:9]
    origins = lin[n_res : n_res + 3 * h].reshape(h, 3)
    grad_lin_y = lin[n_res + 3 * h : n_res + 6 * h].reshape(h, 3)
    grad_omega = lin[n_res + 6 * h :]  # omega rows of the gradient per dw, (3h,)
    res_q2 = residual * tb.q2
    constant = 0.5 * float(np.vdot(residual, res_q2))

    # Theta_{k+1} per dw_s: C_k - C_s for k >= s, rows (k, axis), columns (s, axis).
    theta = cum_rot_t[:, :, None, :] - np.swapaxes(cum_rot_t, 0, 1)[None]
    theta *= tb.later_theta
    theta = theta.reshape(3 * h, 3 * h)
    weighted_ang = theta.T @ (tb.q2_theta * theta) + tb.omega_weighted  # 2 M per dw, (3h, 3h)
    grad_ang = theta.T @ res_q2[:, 0:3].reshape(-1) + grad_omega
    free = residual + x_ref
    return StepTerms(free, constant, origins, inertia_inv, theta, weighted_ang, grad_ang, grad_lin_y, tb)


def plan_problem_twin(terms: StepTerms, feet_world: np.ndarray, contact_plan: np.ndarray) -> DenseProblem:
    """:func:`~gait_env.core.mpc.mpc_dense.plan_problem` in numpy (:class:`DenseProblem`)."""
    tb = terms.tables
    h = tb.horizon
    active = np.asarray(contact_plan, dtype=bool)
    step_of, leg_of = np.nonzero(active)
    n = len(step_of)
    feet = feet_world[leg_of] if feet_world.ndim == 2 else feet_world[step_of, leg_of]
    arms = feet - terms.origins[step_of]
    # dw of force j per y_j: I_w(psi_s)^-1 [r_j]_x dt sigma T.
    ang = terms.inertia_inv[step_of] @ (arms @ tb.arm_to_phi).reshape(n, 3, 3)
    ang_t = np.swapaxes(ang, 1, 2)
    # H[(j, a), (l, c)] = S_j^T M_w[s_j, s_l] S_l + (sigma T)^T M_lin[s_j, s_l] (sigma T) + reg.
    index = tb.gather_index(step_of)
    right = ang_t @ terms.weighted_ang.take(index).reshape(n, 3, 3 * n)  # (l, c, (j, b)): M is symmetric
    both = right.reshape(3 * n, n, 3).transpose(1, 0, 2) @ ang  # (j, (l, c), a)
    hessian = np.add(both.transpose(0, 2, 1), tb.lin_y.take(index).reshape(n, 3, 3 * n)).reshape(3 * n, 3 * n)
    hessian += tb.force_reg(n)
    gradient = (ang_t @ terms.grad_ang.reshape(h, 3)[step_of][:, :, None]).reshape(-1)
    gradient += terms.grad_lin_y[step_of].reshape(-1)
    return DenseProblem(
        hessian, gradient, terms.constant, active, step_of, ang, terms.free, terms.theta_gain, tb
    )


def condense_twin(
    tables: HorizonTables, x0: np.ndarray, x_ref: np.ndarray, feet_world: np.ndarray, contact_plan: np.ndarray
) -> DenseProblem:
    """:func:`~gait_env.core.mpc.mpc_dense.condense` in numpy: the two above in turn."""
    return plan_problem_twin(step_terms_twin(tables, x0, x_ref), feet_world, contact_plan)


def predict_twin(problem: DenseProblem, y: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """(h, 13) :meth:`DenseProblem.predict <gait_env.core.mpc.mpc_dense.DenseProblem.predict>` in
    numpy: x_1 .. x_h for the solution y (3n,) and its stance forces (n, 3)."""
    tb = problem.tables
    h = tb.horizon
    per_step = tb.per_step(problem.step_of)  # (h, n): sums the forces of each step
    d_omega = (per_step @ (problem.angular @ y.reshape(-1, 3, 1))[:, :, 0]).reshape(-1)  # dw_s
    lin = tb.pv_gain @ (per_step @ forces)  # (2h, 3): p then v
    states = problem.free.copy()
    states[:, 0:3] += (problem.theta_gain @ d_omega).reshape(h, 3)
    states[:, 6:9] += np.cumsum(d_omega.reshape(h, 3), axis=0)
    states[:, 3:6] += lin[:h]
    states[:, 9:12] += lin[h:]
    return states
