"""The MPC step's planning arithmetic, compiled (numba): body reference, contact plan, footholds,
stance feet.

Each MPC step the controller plans the body's reference states over the horizon
(:meth:`gait_env.core.planning.reference.BodyReference.trajectory`) and, for four legs over a 10-step
horizon, which feet are down
(:meth:`gait_env.core.gait.scheduler.GaitScheduler.contact_plan`), where each foot lands next
(:func:`gait_env.core.planning.footstep.plan_footholds`) and where the stance feet stand over the
horizon (:meth:`gait_env.control.controller.LocomotionController.plan_horizon`). In numpy these are
some 40 calls on arrays of 4 to 40 entries, mostly per-call overhead; here one compiled call
each. Every kernel does, op for op, what its numpy form does (``%`` is Python's
and numpy's float remainder, ``np.clip`` is min(max), ``np.cross`` keeps its zero terms, sin
and cos are libm's), so the results are the same to the bit (``tests/test_plan_kernels.py``).

Units and frames as in :mod:`gait_env.core.planning.footstep`: world frame, m, s, rad.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gait_env.core.kernels import kernel_basics  # noqa: F401  (first: it sets up numba's cache)
from gait_env.core.kernels.gait_clock import clock_contacts, clock_leg_next_change_s
from gait_env.core.spatial import GRAVITY_M_S2


@njit(cache=True)
def clock_contact_plan(
    phase_at_start: float,
    start_s: float,
    period_s: float,
    offsets: np.ndarray,
    duty: np.ndarray,
    swing_hold_until_s: np.ndarray,
    stance_hold_until_s: np.ndarray,
    time_s: float,
    dt_s: float,
    out: np.ndarray,
) -> None:
    """One gait clock's planned stance at the midpoints of ``len(out)`` MPC steps from ``time_s``.

    Args:
        phase_at_start, start_s, period_s: the clock (its phase at ``start_s``, s) and the
            gait's period, s. offsets, duty: (4,) the gait's. swing_hold_until_s,
            stance_hold_until_s: (4,) the clock's holds, s (-inf: none).
        time_s: now, s. dt_s: the MPC step, s; step k is sampled at time_s + (k + 0.5) dt_s.
        out: (h, 4) bool, written.
    """
    for k in range(out.shape[0]):
        t = time_s + (k + 0.5) * dt_s
        clock_contacts(
            phase_at_start,
            start_s,
            period_s,
            offsets,
            duty,
            swing_hold_until_s,
            stance_hold_until_s,
            t,
            out[k],
        )


@njit(cache=True)
def clock_time_left(
    phase_at_start: float,
    start_s: float,
    period_s: float,
    offsets: np.ndarray,
    duty: np.ndarray,
    swing_hold_until_s: np.ndarray,
    stance_hold_until_s: np.ndarray,
    time_s: float,
    out: np.ndarray,
) -> None:
    """Time until each leg next changes mode under one clock (no switch pending), s, into ``out``:
    :func:`gait_env.core.kernels.gait_clock.clock_leg_next_change_s` less ``time_s`` (inf for a
    leg that never lifts).

    Args: the clock as for :func:`clock_contact_plan`; out: (4,) float, written.
    """
    for leg in range(out.shape[0]):
        change = clock_leg_next_change_s(
            phase_at_start,
            start_s,
            period_s,
            offsets[leg],
            duty[leg],
            swing_hold_until_s[leg],
            stance_hold_until_s[leg],
            time_s,
        )
        out[leg] = change - time_s


@njit(cache=True)
def touchdown_times(
    time_left_s: np.ndarray,
    stance: np.ndarray,
    duty: np.ndarray,
    period_s: float,
    next_duty: np.ndarray,
    next_period_s: float,
    to_touchdown_s: np.ndarray,
    next_stance_s: np.ndarray,
) -> None:
    """Each foot's time to its next touchdown and the stance it lands into, s, for :func:`footholds`.

    Args:
        time_left_s: (4,) time left in each leg's mode, s (inf: never changes). stance: (4,)
            bool, in stance now. duty, period_s: the gait in force (a foot in stance lands
            after its swing, (1 - duty) period, more). next_duty, next_period_s: the gait of
            the next touchdown (the last clock's). to_touchdown_s, next_stance_s: (4,) out.
    """
    for leg in range(time_left_s.shape[0]):
        left = time_left_s[leg]
        to_touchdown_s[leg] = left + (1.0 - duty[leg]) * period_s if stance[leg] else left
        next_stance_s[leg] = next_duty[leg] * next_period_s


@njit(cache=True)
def footholds(
    hip_pos_body: np.ndarray,
    base_pos_world: np.ndarray,
    yaw: float,
    base_vel_world: np.ndarray,
    vel_cmd_world: np.ndarray,
    yaw_rate_cmd: float,
    time_to_touchdown_s: np.ndarray,
    stance_duration_s: np.ndarray,
    ground_height_m: float,
    settings: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`gait_env.core.planning.footstep.plan_footholds` for one robot's legs, into ``out`` (n, 3).

    Args: as :func:`~gait_env.core.planning.footstep.plan_footholds` (hip_pos_body (n, 3); the vectors
    (3,); time_to_touchdown_s and stance_duration_s (n,)), but for the settings: (4,) the
    Raibert gain, s, the largest offset, m, the lateral offset of the stance points, m, and
    the factor of eq. 4's centrifugal term (0.0: the term is off).
    """
    gain, reach, lateral, turn_gain = settings[0], settings[1], settings[2], settings[3]
    centrifugal = turn_gain != 0.0
    vx, vy, bz = base_vel_world[0], base_vel_world[1], base_pos_world[2]
    cx, cy = vel_cmd_world[0], vel_cmd_world[1]
    fb_x, fb_y = gain * (vx - cx), gain * (vy - cy)
    cf_x, cf_y = 0.0, 0.0
    if centrifugal:
        # turn_gain (h / g) (v_xy, 0) x (0, 0, w), with np.cross's zero products.
        w = yaw_rate_cmd
        scale = turn_gain * (max(bz, 0.05) / GRAVITY_M_S2)
        cf_x, cf_y = scale * (vy * w - 0.0 * 0.0), scale * (0.0 * 0.0 - vx * w)
    for i in range(hip_pos_body.shape[0]):
        t = time_to_touchdown_s[i]
        if not np.isfinite(t):
            t = 0.0
        yaw_td = yaw + yaw_rate_cmd * t
        c, s = math.cos(yaw_td), math.sin(yaw_td)
        hx, hy = hip_pos_body[i, 0], hip_pos_body[i, 1]
        hy += np.sign(hy) * lateral
        half_stance = 0.5 * stance_duration_s[i]
        off_x, off_y = half_stance * vx + fb_x, half_stance * vy + fb_y
        if centrifugal:
            off_x += cf_x
            off_y += cf_y
        out[i, 0] = (c * hx - s * hy + (base_pos_world[0] + t * cx)) + min(max(off_x, -reach), reach)
        out[i, 1] = (s * hx + c * hy + (base_pos_world[1] + t * cy)) + min(max(off_y, -reach), reach)
        out[i, 2] = ground_height_m


@njit(cache=True)
def stance_feet(plan: np.ndarray, footholds: np.ndarray, feet_now: np.ndarray, out: np.ndarray) -> None:
    """(h, 4, 3) stance-foot positions into ``out``: a foot stays at ``feet_now`` (4, 3) until its
    plan (h, 4) first lifts it, and stands at its foothold (4, 3) from then on."""
    for leg in range(plan.shape[1]):
        lifted = False
        for k in range(plan.shape[0]):
            lifted = lifted or not plan[k, leg]
            src = footholds if lifted else feet_now
            for r in range(3):
                out[k, leg, r] = src[leg, r]


@njit(cache=True)
def reference_states(
    yaw: float,
    yaw_rate: float,
    vel_body_x: float,
    vel_body_y: float,
    pos_x: float,
    pos_y: float,
    height_m: float,
    dt_s: float,
    out: np.ndarray,
    target_body_x: float,
    target_body_y: float,
    accel_step_m_s: float,
) -> None:
    """The reference states x_1 .. x_h into ``out`` (h, 13), zeros where the reference says
    nothing (roll, pitch, roll and pitch rates): see
    :meth:`gait_env.core.planning.reference.BodyReference.trajectory`.

    Args:
        yaw, yaw_rate: the reference's now, rad, rad/s. vel_body_x, vel_body_y: its speed in
            the yaw frame, m/s. pos_x, pos_y: its position now, world, m. height_m: the
            height to hold, m. dt_s: the MPC step, s. target_body_x, target_body_y: the speed
            the ramp goes to, yaw frame, m/s. accel_step_m_s: how far step k's speed may move
            toward it per step, m/s (0: the speed of now all along).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    # Positions integrate the velocity with the MPC's Euler rule: step k's position uses the
    # velocity of step k - 1 (that of now for the first), summed in order (np.cumsum's).
    sum_x, sum_y = c * vel_body_x - s * vel_body_y, s * vel_body_x + c * vel_body_y
    for k in range(out.shape[0]):
        yaw_k = yaw + yaw_rate * ((k + 1) * dt_s)
        c, s = math.cos(yaw_k), math.sin(yaw_k)
        ramp = accel_step_m_s * (k + 1)  # 0: vbx, vby are the speeds of now, bit for bit
        vbx = vel_body_x + min(max(target_body_x - vel_body_x, -ramp), ramp)
        vby = vel_body_y + min(max(target_body_y - vel_body_y, -ramp), ramp)
        vel_x, vel_y = c * vbx - s * vby, s * vbx + c * vby
        row = out[k]
        row[:] = 0.0
        row[2] = yaw_k
        row[3] = pos_x + sum_x * dt_s
        row[4] = pos_y + sum_y * dt_s
        row[5] = height_m
        row[8] = yaw_rate
        row[9] = vel_x
        row[10] = vel_y
        row[12] = -GRAVITY_M_S2
        sum_x += vel_x
        sum_y += vel_y
