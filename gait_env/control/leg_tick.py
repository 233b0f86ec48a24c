"""One leg-control tick's torques through the compiled kernel (:mod:`gait_env.core.kernels.leg_kernels`).

:class:`LegTick` holds what the kernel needs besides the state: the model's ids, the scratch
arrays, and the gains of the current gait (its resolved settings,
:meth:`gait_env.control.controller.LocomotionController.gait_settings`; rebuilt only when the gait or
the whole-body map change, not every tick). Each tick it reads MuJoCo's arrays as mj_step1 left them
(nothing is recomputed; the dense mass matrix is copied in the kernel from ``MjData.M`` as
``mj_fullM`` copies it) and the controller's plan (MPC forces, footholds, swing timing), and
writes the torques.
"""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

from gait_env.core.kernels import leg_kernels as kernels
from gait_env.core.legs import NUM_LEGS
from gait_env.sim.robot import NUM_LEG_JOINTS, MiniCheetah

if TYPE_CHECKING:
    from gait_env.control.whole_body import WholeBodyStance
    from gait_env.core.controller_config import ControllerConfig
    from gait_env.core.gait.gaits import Gait
    from gait_env.core.gait.scheduler import GaitScheduler
    from gait_env.core.settings import GaitSettings


class LegPlan(Protocol):
    """What a leg tick reads of the controller's plan (the controller is one: the tick sits
    below it and imports none of its code).

    Arrays are (4, ...) in the leg order of :mod:`gait_env.core.legs`, world frame, m and N.
    """

    robot: MiniCheetah
    config: ControllerConfig
    scheduler: GaitScheduler
    ground_foot_z: float
    stance_forces: np.ndarray  # (4, 3) the MPC's first forces, N
    liftoff_pos: np.ndarray  # (4, 3) where each swing lifted off, m
    footholds: np.ndarray  # (4, 3) where each swing lands, m
    _whole_body: WholeBodyStance | None
    _late_feet: np.ndarray  # (4,) bool: stance feet not down yet (late touchdown)
    _swing_start_s: np.ndarray  # (4,) s
    _swing_end_s: np.ndarray  # (4,) s

    def gait_settings(self, gait: Gait) -> GaitSettings: ...

    def late_feet(self) -> np.ndarray: ...


class LegTick:
    """The compiled leg law of one robot; see :func:`gait_env.core.kernels.leg_kernels.leg_tick`.

    The kernel is called through :func:`gait_env.core.kernels.leg_kernels.packed_leg_tick` with few
    arguments: one float64 view of MjData's buffer with the offsets of the arrays it reads, one
    int64 layout array (ids, offsets, sizes, the gait's switches) and one float64 workspace
    (gains, scratch, torques, mass matrix), all made once (numba's dispatcher unboxes each
    argument at every call).

    Args:
        robot: the simulated robot (its model's ids are read once).
    """

    def __init__(self, robot: MiniCheetah) -> None:
        model = robot.model
        nv = model.nv
        # The kernel's int layout (leg_kernels.LAYOUT_*): the trunk's body id, the foot sites'
        # and the leg joints' (leg-major) first, then the MjData offsets (set per MjData),
        # the sizes, the gait's switches and mj_fullM's scatter of MjData.M.
        self._ids = np.zeros(kernels.layout_size(nv), dtype=np.int64)
        ids = np.concatenate(
            [[robot.trunk_id], robot.foot_site_ids, model.dof_jntid[robot.leg_dofs].reshape(-1)]
        )
        self._ids[: kernels.LAYOUT_IDS] = ids
        sizes = (model.nq, nv, model.nsite, model.nbody, model.njnt, model.nu)
        self._ids[kernels.LAYOUT_NQ : kernels.LAYOUT_NU + 1] = sizes
        self._ids[kernels.LAYOUT_MASS_INDEX :] = _mass_scatter(model).reshape(-1)
        self._work = np.zeros(kernels.workspace_size(nv))
        self._take_work_views()
        lo, hi = robot.ctrl_range()
        self._gains[kernels.GAIN_CTRL_LO : kernels.GAIN_CTRL_LO + lo.size] = lo
        self._gains[kernels.GAIN_CTRL_HI : kernels.GAIN_CTRL_HI + hi.size] = hi
        self._views: tuple[mujoco.MjData, np.ndarray] | None = None
        self._gains_for: tuple[Gait, WholeBodyStance | None] | None = None

    def _take_work_views(self) -> None:
        """The named views into the workspace (its layout: leg_kernels.workspace_size)."""
        nv = self._ids[kernels.LAYOUT_NV]
        work, at = self._work, kernels.NUM_GAINS
        self._gains = work[:at]
        # (4, 3, nv) the feet's translational Jacobians, world frame (zero outside the base and
        # own-leg columns, which the kernel never writes); (4, 3) the feet's velocities, world,
        # m/s; (4, 3) the torques, N m; (nv, nv) the mass matrix. Refilled each tick.
        self.jac = work[at : at + NUM_LEGS * 3 * nv].reshape(NUM_LEGS, 3, nv)
        at += NUM_LEGS * 3 * nv
        self.feet_vel = work[at : at + NUM_LEGS * 3].reshape(NUM_LEGS, 3)
        at += NUM_LEGS * 3
        self.tau = work[at : at + NUM_LEGS * NUM_LEG_JOINTS].reshape(NUM_LEGS, NUM_LEG_JOINTS)
        at += NUM_LEGS * NUM_LEG_JOINTS
        self._mass = work[at:].reshape(nv, nv)

    def _update_gains(self, controller: LegPlan) -> None:
        """Rebuild the gains array if the gait or the whole-body map changed since the last tick."""
        gait, whole_body = controller.scheduler.gait, controller._whole_body
        key = self._gains_for
        if key is not None and key[0] is gait and key[1] is whole_body:
            return
        cfg, settings = controller.config.legs, controller.gait_settings(gait)
        g = self._gains
        g[kernels.GAIN_KP : kernels.GAIN_KP + 3] = cfg.swing_kp
        g[kernels.GAIN_KD : kernels.GAIN_KD + 3] = cfg.swing_kd
        g[kernels.GAIN_STANCE_KD : kernels.GAIN_STANCE_KD + 3] = settings.stance_kd
        g[kernels.GAIN_APEX] = settings.swing_apex_m
        g[kernels.GAIN_GROUND_Z] = controller.ground_foot_z
        g[kernels.GAIN_REACH_DOWN] = settings.reach_down_m
        feedforward = bool(settings.swing_feedforward)
        use_map = settings.whole_body
        if whole_body is not None:
            g[kernels.GAIN_MASS] = whole_body.mass_kg
            g[kernels.GAIN_MU] = whole_body.mu
            g[kernels.GAIN_ACCEL_WEIGHT_INV : kernels.GAIN_ACCEL_WEIGHT_INV + 6] = whole_body.accel_weight_inv
            g[kernels.GAIN_INERTIA_INV : kernels.GAIN_INERTIA_INV + 9] = whole_body.inertia_inv.reshape(-1)
        else:
            use_map = False
        self._ids[kernels.LAYOUT_FEEDFORWARD] = bool(feedforward)
        self._ids[kernels.LAYOUT_WHOLE_BODY] = bool(use_map)
        self._gains_for = (gait, whole_body)

    def invalidate(self) -> None:
        """Forget the cached gains (after a reset: the ground height is read anew)."""
        self._gains_for = None

    def __getstate__(self) -> dict:
        # The view of MjData must not be copied with the controller (a copy would be a stale
        # array, not a view): it is taken anew on the next tick. Nor the workspace's views: a
        # copy would part them from the copied workspace (__setstate__ takes them anew).
        state = dict(self.__dict__)
        for name in ("_gains", "jac", "feet_vel", "tau", "_mass"):
            del state[name]
        state["_views"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._take_work_views()

    def _data_views(self, data: mujoco.MjData) -> tuple[mujoco.MjData, np.ndarray]:
        """(data, a float64 view of its buffer over the arrays the kernel reads), taken once per
        MjData (a fixed-size array of MjData keeps its place in the buffer for the MjData's
        life; each attribute access makes a new array), and their offsets into the layout."""
        arrays = (data.qpos, data.qvel, data.site_xpos, data.xmat, data.xanchor, data.xaxis)
        arrays += (data.qfrc_bias, data.ctrl, data.M)
        span, offsets = _span_view(arrays)
        self._ids[kernels.LAYOUT_QPOS : kernels.LAYOUT_M + 1] = offsets
        self._views = (data, span)
        return self._views

    def torques(self, controller: LegPlan, stance: np.ndarray) -> np.ndarray:
        """(4, 3) joint torques, N m, unclipped, of the state after ``begin_step``: a buffer
        refilled at each call (the same law as its numpy twin,
        :func:`gait_env.control.leg_tick_twin.leg_torques_twin`)."""
        self._run(controller, stance, False)
        return self.tau

    def apply(self, controller: LegPlan, stance: np.ndarray) -> None:
        """Compute the torques and write them, clipped to the actuators' range, to ``ctrl``
        (what ``robot.apply_leg_torques(torques(...))`` does, in one call)."""
        self._run(controller, stance, True)

    def _run(self, controller: LegPlan, stance: np.ndarray, to_ctrl: bool) -> None:
        # The gains' check inline (this runs every tick; the rebuild only at a gait change).
        key = self._gains_for
        scheduler = controller.scheduler
        if key is None or key[0] is not scheduler.gait or key[1] is not controller._whole_body:
            self._update_gains(controller)
        data = controller.robot.data
        views = self._views
        if views is None or views[0] is not data:
            views = self._data_views(data)
        kernels.packed_leg_tick(
            views[1],
            self._ids,
            self._work,
            stance,
            controller._late_feet,  # late_feet(), without the call
            controller.stance_forces,
            controller.liftoff_pos,
            controller.footholds,
            controller._swing_start_s,
            controller._swing_end_s,
            scheduler.time_s,
            to_ctrl,
        )


def _mass_scatter(model: mujoco.MjModel) -> np.ndarray:
    """(nv, nv) int64: 1 + the index in ``MjData.M`` that mj_fullM copies to each entry of the
    dense mass matrix, 0 where it writes a zero. Read off mj_fullM itself, run once on a
    scratch MjData whose M holds 1, 2, ..., so that the kernel's copy is mj_fullM's."""
    scratch = mujoco.MjData(model)
    scratch.M[:] = np.arange(1, scratch.M.size + 1)
    dense = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, scratch, dense)
    return dense.astype(np.int64)


def _span_view(arrays: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
    """One float64 array over the memory of ``arrays`` (C-contiguous float64 arrays of one
    MjData, all in its one buffer), from the first's start to the last's end, and where each
    starts in it, in float64 entries. The view does not own the memory: keep the MjData alive."""
    starts = [a.__array_interface__["data"][0] for a in arrays]
    base = min(starts)
    end = max(s + a.nbytes for s, a in zip(starts, arrays, strict=True))
    if any(a.dtype != np.float64 or not a.flags.c_contiguous for a in arrays):
        raise ValueError("MjData arrays are expected C-contiguous float64")
    if any((s - base) % 8 for s in starts):
        raise ValueError("MjData arrays are expected 8-byte aligned in one buffer")
    span = np.ctypeslib.as_array((ctypes.c_double * ((end - base) // 8)).from_address(base))
    return span, np.array([(s - base) // 8 for s in starts], dtype=np.int64)
