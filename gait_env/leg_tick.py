"""One leg-control tick's torques through the compiled kernel (:mod:`gait_env.core.leg_kernels`).

:class:`LegTick` holds what the kernel needs besides the state: the model's ids, the scratch
arrays, and the gains of the current gait (rebuilt only when the gait or the whole-body map's
settings change, not every tick). Each tick it reads MuJoCo's arrays as mj_step1 left them
(nothing is recomputed but the full mass matrix, ``mj_fullM``, a sparse-to-dense copy) and the
controller's plan (MPC forces, footholds, swing timing), and writes the torques.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from gait_env.core import leg_kernels as kernels
from gait_env.core.legs import NUM_LEGS
from gait_env.robot import NUM_LEG_JOINTS, MiniCheetah

if TYPE_CHECKING:
    from gait_env.controller import LocomotionController
    from gait_env.core.gaits import Gait
    from gait_env.whole_body import WholeBodyStance


class LegTick:
    """The compiled leg law of one robot; see :func:`gait_env.core.leg_kernels.leg_tick`.

    Args:
        robot: the simulated robot (its model's ids are read once).
    """

    def __init__(self, robot: MiniCheetah) -> None:
        model = robot.model
        # The trunk's body id, the foot sites' and the leg joints' (leg-major), for the kernel.
        self._ids = np.concatenate(
            [[robot.trunk_id], robot.foot_site_ids, model.dof_jntid[robot.leg_dofs].reshape(-1)]
        ).astype(np.int64)
        self._no_ctrl = np.zeros(0)
        # Refilled each tick: (4, 3, nv) the feet's translational Jacobians, world frame (zero
        # outside the base and own-leg columns, which the kernel never writes); (4, 3) the feet's
        # velocities, world, m/s; (4, 3) the torques, N m; (nv, nv) the mass matrix.
        self.jac = np.zeros((NUM_LEGS, 3, model.nv))
        self.feet_vel = np.zeros((NUM_LEGS, 3))
        self.tau = np.zeros((NUM_LEGS, NUM_LEG_JOINTS))
        self._mass = np.zeros((model.nv, model.nv))
        self._gains = np.zeros(kernels.NUM_GAINS)
        lo, hi = robot.ctrl_range()
        self._gains[kernels.GAIN_CTRL_LO : kernels.GAIN_CTRL_LO + lo.size] = lo
        self._gains[kernels.GAIN_CTRL_HI : kernels.GAIN_CTRL_HI + hi.size] = hi
        self._views: tuple[mujoco.MjData, tuple[np.ndarray, ...]] | None = None
        self._gains_for: tuple[Gait, WholeBodyStance | None] | None = None
        self._feedforward = False
        self._whole_body = False

    def _update_gains(self, controller: LocomotionController) -> None:
        """Rebuild the gains array if the gait or the whole-body map changed since the last tick."""
        gait, whole_body = controller.scheduler.gait, controller._whole_body
        key = self._gains_for
        if key is not None and key[0] is gait and key[1] is whole_body:
            return
        cfg, tuning = controller.config.legs, gait.tuning
        g = self._gains
        g[kernels.GAIN_KP : kernels.GAIN_KP + 3] = cfg.swing_kp
        g[kernels.GAIN_KD : kernels.GAIN_KD + 3] = cfg.swing_kd
        g[kernels.GAIN_APEX] = cfg.swing_apex_m if tuning.swing_apex_m is None else tuning.swing_apex_m
        g[kernels.GAIN_GROUND_Z] = controller.ground_foot_z
        g[kernels.GAIN_REACH_DOWN] = cfg.reach_down_m
        self._feedforward = bool(
            cfg.swing_feedforward if tuning.swing_feedforward is None else tuning.swing_feedforward
        )
        self._whole_body = bool(cfg.whole_body if tuning.whole_body is None else tuning.whole_body)
        if whole_body is not None:
            g[kernels.GAIN_MASS] = whole_body.mass_kg
            g[kernels.GAIN_MU] = whole_body.mu
            g[kernels.GAIN_ACCEL_WEIGHT_INV : kernels.GAIN_ACCEL_WEIGHT_INV + 6] = whole_body.accel_weight_inv
            g[kernels.GAIN_INERTIA_INV : kernels.GAIN_INERTIA_INV + 9] = whole_body.inertia_inv.reshape(-1)
        else:
            self._whole_body = False
        self._gains_for = (gait, whole_body)

    def invalidate(self) -> None:
        """Forget the cached gains (after a reset: the ground height is read anew)."""
        self._gains_for = None

    def __getstate__(self) -> dict:
        # The views into MjData must not be copied with the controller (a copy would be a
        # stale array, not a view): they are taken anew on the next tick.
        state = dict(self.__dict__)
        state["_views"] = None
        return state

    def _data_views(self, data: mujoco.MjData) -> tuple[mujoco.MjData, tuple[np.ndarray, ...]]:
        """(data, MjData's arrays the kernel reads): views, taken once per MjData (a fixed-size
        array of MjData keeps its buffer, and each attribute access costs some 0.25 us)."""
        arrays = (data.qpos, data.qvel, data.site_xpos, data.xmat, data.xanchor, data.xaxis)
        self._views = (data, (*arrays, data.qfrc_bias, data.ctrl))
        return self._views

    def torques(self, controller: LocomotionController, stance: np.ndarray) -> np.ndarray:
        """(4, 3) joint torques, N m, unclipped, of the state after ``begin_step``: a buffer
        refilled at each call (the same law as :func:`gait_env.leg_tick_reference.reference_leg_torques`)."""
        self._run(controller, stance, False)
        return self.tau

    def apply(self, controller: LocomotionController, stance: np.ndarray) -> None:
        """Compute the torques and write them, clipped to the actuators' range, to ``ctrl``
        (what ``robot.apply_leg_torques(torques(...))`` does, in one call)."""
        self._run(controller, stance, True)

    def _run(self, controller: LocomotionController, stance: np.ndarray, to_ctrl: bool) -> None:
        # The gains' check inline (this runs every tick; the rebuild only at a gait change).
        key = self._gains_for
        if key is None or key[0] is not controller.scheduler.gait or key[1] is not controller._whole_body:
            self._update_gains(controller)
        robot = controller.robot
        data = robot.data
        views = self._views
        if views is None or views[0] is not data:
            views = self._data_views(data)
        qpos, qvel, site_xpos, xmat, xanchor, xaxis, qfrc_bias, ctrl = views[1]
        mujoco.mj_fullM(robot.model, data, self._mass)
        kernels.leg_tick(
            qpos,
            qvel,
            site_xpos,
            xmat,
            xanchor,
            xaxis,
            qfrc_bias,
            self._mass,
            self._ids,
            stance,
            controller._awaiting_touchdown,  # late_feet(), without the call
            controller.stance_forces,
            controller.liftoff_pos,
            controller.footholds,
            controller._swing_start_s,
            controller._swing_end_s,
            controller.scheduler.time_s,
            self._gains,
            self._feedforward,
            self._whole_body,
            self.jac,
            self.feet_vel,
            self.tau,
            ctrl if to_ctrl else self._no_ctrl,
        )
