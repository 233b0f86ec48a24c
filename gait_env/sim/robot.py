"""Thin MuJoCo wrapper around the Mini Cheetah model.

Conventions: world frame z up; trunk (body) frame x forward, y left, z up. Every
per-leg array has shape (4, ...) in the project leg order FR, FL, HR, HL
(:mod:`gait_env.core.legs`), and per-joint arrays are (4, 3) = (leg, [abad, hip, knee]).
Units are SI (m, rad, s, kg, N, N m).

After :meth:`MiniCheetah.step`, :meth:`MiniCheetah.reset_home` and
:meth:`MiniCheetah.set_state` every derived quantity (kinematics, contacts,
contact forces, bias forces) is consistent with the current ``qpos``/``qvel``.
Accessors return fresh arrays, never views into ``mujoco.MjData``.
"""

from __future__ import annotations

import math
import pathlib

import mujoco
import numpy as np

from gait_env.core.kernels.leg_kernels import positive_power_w
from gait_env.core.legs import LEG_NAMES, NUM_LEGS

ASSET_DIR: pathlib.Path = pathlib.Path(__file__).resolve().parents[1] / "assets"
SCENE_XML: pathlib.Path = ASSET_DIR / "scene.xml"

# ---- names in the MJCF (gait_env/assets/mini_cheetah.xml, scene.xml) ----
TRUNK_BODY = "trunk"
ROOT_JOINT = "root"
HOME_KEY = "home"
JOINT_KINDS: tuple[str, ...] = ("abad", "hip", "knee")
ABAD_BODY = "{leg}_abad"
FOOT_SITE = "{leg}_foot"
FOOT_GEOM = "{leg}_foot_geom"
LEG_JOINT = "{leg}_{kind}_joint"
LEG_ACTUATOR = "{leg}_{kind}"

NUM_LEG_JOINTS = 3
_BASE_QPOS = 7  # freejoint: position (3) + quaternion (4)
_BASE_DOF = 6  # freejoint: linear velocity (3, world) + angular velocity (3, body)


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    """Id of a named model element; raises KeyError if it is missing."""
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        raise KeyError(f"{obj.name} {name!r} not found in the model")
    return idx


def _leg_ids(model: mujoco.MjModel, obj: mujoco.mjtObj, pattern: str) -> np.ndarray:
    """Ids of ``pattern.format(leg=...)`` for every leg, (4,) int in the project leg order."""
    return np.array([_id(model, obj, pattern.format(leg=leg)) for leg in LEG_NAMES])


class MiniCheetah:
    """The Mini Cheetah simulation: model, data and meaningful state accessors."""

    def __init__(self, sim_dt: float = 0.002, xml_path: pathlib.Path | None = None) -> None:
        """Load the MJCF (default :data:`SCENE_XML`) and set the timestep to ``sim_dt`` s."""
        self.model: mujoco.MjModel = mujoco.MjModel.from_xml_path(str(xml_path or SCENE_XML))
        self.model.opt.timestep = sim_dt
        self.data: mujoco.MjData = mujoco.MjData(self.model)
        m = self.model
        self._trunk = _id(m, mujoco.mjtObj.mjOBJ_BODY, TRUNK_BODY)
        # The trunk's body id.
        self.trunk_id: int = self._trunk
        root = _id(m, mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)
        if m.jnt_qposadr[root] != 0 or m.jnt_dofadr[root] != 0:
            raise ValueError("the root freejoint must be the first joint")
        self._home = _id(m, mujoco.mjtObj.mjOBJ_KEY, HOME_KEY)
        self._foot_sites = _leg_ids(m, mujoco.mjtObj.mjOBJ_SITE, FOOT_SITE)
        # (4,) the foot sites' ids, in the leg order.
        self.foot_site_ids: np.ndarray = self._foot_sites
        # The same rows of site_xpos as a slice where the ids are consecutive (the MJCF's only
        # sites are the feet): ``site_xpos[foot_site_rows]`` is then a view, not the copy a fancy
        # index makes (for readers that copy what they read).
        ids = self._foot_sites
        consecutive = bool(np.all(np.diff(ids) == 1))
        self.foot_site_rows: slice | np.ndarray = slice(int(ids[0]), int(ids[-1]) + 1) if consecutive else ids
        self._foot_geoms = _leg_ids(m, mujoco.mjtObj.mjOBJ_GEOM, FOOT_GEOM)
        # The accessors index qpos[7:19], qvel[6:18] and ctrl[0:12]: check the order once.
        n = NUM_LEGS * NUM_LEG_JOINTS
        order = np.arange(n)
        for k, kind in enumerate(JOINT_KINDS):
            pattern = LEG_JOINT.replace("{kind}", kind)
            jnt = _leg_ids(m, mujoco.mjtObj.mjOBJ_JOINT, pattern)
            act = _leg_ids(m, mujoco.mjtObj.mjOBJ_ACTUATOR, LEG_ACTUATOR.replace("{kind}", kind))
            expected = order[k::NUM_LEG_JOINTS]
            if not (
                np.array_equal(m.jnt_qposadr[jnt], _BASE_QPOS + expected)
                and np.array_equal(m.jnt_dofadr[jnt], _BASE_DOF + expected)
                and np.array_equal(act, expected)
            ):
                raise ValueError(f"{kind} joints/actuators are out of the project leg order")
            if np.any(m.actuator_trnid[act, 0] != jnt) or np.any(m.actuator_gear[act, 0] != 1):
                raise ValueError(f"{kind} actuators must drive their joints with gear 1")
        self._qpos_legs = slice(_BASE_QPOS, _BASE_QPOS + n)
        self._dof_legs = slice(_BASE_DOF, _BASE_DOF + n)
        self._ctrl_lo = m.actuator_ctrlrange[:n, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[:n, 1].copy()
        abad = _leg_ids(m, mujoco.mjtObj.mjOBJ_BODY, ABAD_BODY)
        abad_jnt = m.body_jntadr[abad]
        # ab/ad bodies are children of the trunk and unrotated: joint anchor = body pos + jnt pos.
        self._hip_pos_body = m.body_pos[abad] + m.jnt_pos[abad_jnt]
        # Robot = the trunk's subtree; ground = geoms of the world body.
        self._robot_bodies = np.flatnonzero(m.body_rootid == self._trunk)
        self._is_robot_geom = np.isin(m.geom_bodyid, self._robot_bodies)
        self._is_ground_geom = m.geom_bodyid == 0
        self._geom_foot_index = np.full(m.ngeom, -1)
        self._geom_foot_index[self._foot_geoms] = np.arange(NUM_LEGS)
        # The same three as Python lists, for the per-contact loop of _ground_contact_feet.
        self._is_robot_list: list[bool] = self._is_robot_geom.tolist()
        self._is_ground_list: list[bool] = self._is_ground_geom.tolist()
        self._foot_index_list: list[int] = self._geom_foot_index.tolist()
        self._full_mass = np.zeros((m.nv, m.nv))
        # (data, data.actuator_force, data.qvel) for positive_joint_power_w, taken on first use.
        self._power_views: tuple[mujoco.MjData, np.ndarray, np.ndarray] | None = None
        leg_dofs = _BASE_DOF + NUM_LEG_JOINTS * np.arange(NUM_LEGS)[:, None] + np.arange(NUM_LEG_JOINTS)
        # (4, 3) the dof (qvel) index of each leg joint.
        self.leg_dofs: np.ndarray = leg_dofs
        self._leg_mass_index = (leg_dofs[:, :, None], leg_dofs[:, None, :])
        self._foot_bodies = m.site_bodyid[self._foot_sites]
        self._jacdot = np.zeros((3, m.nv))
        # Preallocated buffers for the foot Jacobians, (4, 3, nv) each full translational Jacobian.
        self._jacp = np.zeros((NUM_LEGS, 3, m.nv))
        legs = np.arange(NUM_LEGS)
        self._leg_jac_index = (
            legs[:, None, None],
            np.arange(3)[None, :, None],
            (_BASE_DOF + NUM_LEG_JOINTS * legs[:, None] + np.arange(NUM_LEG_JOINTS))[:, None, :],
        )

    # ---- simulation ----
    @property
    def time(self) -> float:
        """Simulation time, s."""
        return float(self.data.time)

    def reset_home(self) -> None:
        """Reset to the ``home`` keyframe (standing, zero velocity, zero ctrl, time 0)."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._home)
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set the generalized state, (19,) and (18,), MuJoCo layout, and recompute derived data."""
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        mujoco.mj_forward(self.model, self.data)

    def get_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of (qpos (19,), qvel (18,)) in the MuJoCo layout."""
        return self.data.qpos.copy(), self.data.qvel.copy()

    def step(self, n: int = 1) -> None:
        """Advance ``n`` sim steps with the current ctrl, then refresh derived data (mj_forward)."""
        mujoco.mj_step(self.model, self.data, nstep=n)
        mujoco.mj_forward(self.model, self.data)

    def forward(self) -> None:
        """Recompute the derived data (kinematics, contacts) of the current state (mj_forward)."""
        mujoco.mj_forward(self.model, self.data)

    def refresh_kinematics(self) -> None:
        """Recompute the position- and velocity-dependent derived data of the current state:
        mj_forward's first two stages (kinematics, contacts, constraints, inertia, bias forces,
        and the position and velocity sensors), as mj_step1 runs them but without its checks.

        Not the acceleration stage (actuation, the constraint solve: a third of mj_forward):
        after this, qacc, efc_force, actuator_force and the acceleration sensors still hold the
        last step's values. The next step recomputes all of them before use, and the stage
        leaves nothing a step reads (the solver's warm start, qacc_warmstart, is saved by the
        integrator; with no constraint, the step sets it itself), so a run with this at its
        boundaries steps as one with :meth:`forward` there, bit for bit.
        """
        m, d = self.model, self.data
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_sensorPos(m, d)
        mujoco.mj_fwdVelocity(m, d)
        mujoco.mj_sensorVel(m, d)

    def snapshot(self) -> mujoco.MjData:
        """A copy of all of the simulation's data, for :meth:`restore` (bit for bit)."""
        data = mujoco.MjData(self.model)
        mujoco.mj_copyData(data, self.model, self.data)
        return data

    def restore(self, snapshot: mujoco.MjData) -> None:
        """Put the simulation back at ``snapshot`` (which stays usable for further restores)."""
        mujoco.mj_copyData(self.data, self.model, snapshot)

    def begin_step(self) -> None:
        """First half of a control tick (mj_step1): kinematics, contacts and bias forces of the
        current state, so that a controller can read them and then set ``ctrl``.

        ``begin_step(); <read, apply_leg_torques>; end_step()`` is one mj_step, without the
        extra mj_forward that :meth:`step` spends to refresh derived data afterwards.
        """
        mujoco.mj_step1(self.model, self.data)

    def end_step(self) -> None:
        """Second half of a control tick (mj_step2): actuation, acceleration and integration."""
        mujoco.mj_step2(self.model, self.data)

    # ---- base (trunk) state ----
    def base_pos_world(self) -> np.ndarray:
        """Trunk origin (= its COM) in the world frame, (3,) m."""
        return self.data.qpos[0:3].copy()

    def base_rot_world(self) -> np.ndarray:
        """Trunk orientation as the body-to-world rotation matrix, (3, 3)."""
        return self.data.xmat[self._trunk].reshape(3, 3).copy()

    def base_rpy(self) -> np.ndarray:
        """Roll, pitch, yaw (ZYX Euler: R = Rz(yaw) Ry(pitch) Rx(roll)), (3,) rad, yaw in (-pi, pi]."""
        return np.array(self.base_rpy_floats())

    def base_rpy_floats(self) -> tuple[float, float, float]:
        """:meth:`base_rpy` as three floats, for the MPC step's scalar arithmetic.

        libm's atan2 and asin (``math``): numpy's scalar calls gave the same bits on this
        project's x86-64 machine, at a per-call overhead larger than the arithmetic.
        """
        r = self.data.xmat[self._trunk].tolist()
        return (math.atan2(r[7], r[8]), -math.asin(min(max(r[6], -1.0), 1.0)), math.atan2(r[3], r[0]))

    def base_yaw(self) -> float:
        """The yaw of :meth:`base_rpy`, rad, in (-pi, pi]."""
        r = self.data.xmat[self._trunk]
        return math.atan2(float(r[3]), float(r[0]))

    def base_lin_vel_world(self) -> np.ndarray:
        """Trunk linear velocity in the world frame, (3,) m/s."""
        return self.data.qvel[0:3].copy()

    def base_ang_vel_body(self) -> np.ndarray:
        """Trunk angular velocity in the trunk frame, (3,) rad/s (MuJoCo's freejoint qvel[3:6])."""
        return self.data.qvel[3:6].copy()

    def base_ang_vel_world(self) -> np.ndarray:
        """Trunk angular velocity in the world frame, (3,) rad/s."""
        return self.data.xmat[self._trunk].reshape(3, 3) @ self.data.qvel[3:6]

    def base_lin_vel_body(self) -> np.ndarray:
        """Trunk linear velocity in the trunk frame, (3,) m/s."""
        return self.data.xmat[self._trunk].reshape(3, 3).T @ self.data.qvel[0:3]

    # ---- feet and legs ----
    def feet_pos_world(self) -> np.ndarray:
        """Foot-site positions (foot sphere centres) in the world frame, (4, 3) m."""
        return self.data.site_xpos[self._foot_sites]

    def _update_foot_jacobians(self) -> None:
        for i, site in enumerate(self._foot_sites):
            mujoco.mj_jacSite(self.model, self.data, self._jacp[i], None, site)

    def feet_vel_world(self) -> np.ndarray:
        """World-frame linear velocity of each foot site, (4, 3) m/s."""
        self._update_foot_jacobians()
        return self._jacp @ self.data.qvel

    def foot_jacobians_world(self) -> np.ndarray:
        """Per-leg translational foot Jacobians in the world frame, (4, 3, 3).

        ``J[i] = d feet_pos_world()[i] / d joint_vel()[i]``: rows x, y, z of the world frame,
        columns the abad, hip, knee dofs of leg i only.
        """
        self._update_foot_jacobians()
        return self._jacp[self._leg_jac_index]

    def leg_kinematics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What a leg controller needs, from one Jacobian evaluation.

        Returns:
            feet_pos: (4, 3) foot positions, world frame, m.
            feet_vel: (4, 3) foot velocities, world frame, m/s.
            jac_stacked: (12, nv) the four feet's full translational Jacobians stacked
                (rows foot-major, x y z). Foot i moves only with the base and its own leg,
                so ``(forces (4, 3) reshaped to (12,)) @ jac_stacked`` restricted to the leg
                dofs is each leg's J_i^T f_i.
        """
        self._update_foot_jacobians()
        jac = self._jacp.reshape(NUM_LEGS * 3, -1)
        return self.data.site_xpos[self._foot_sites], (jac @ self.data.qvel).reshape(NUM_LEGS, 3), jac

    def leg_jacobians(self) -> np.ndarray:
        """(4, 3, 3) per-leg foot Jacobians of the last :meth:`leg_kinematics` call (no new evaluation)."""
        return self._jacp[self._leg_jac_index]

    def leg_generalized_torques(self, jac_stacked_force: np.ndarray) -> np.ndarray:
        """The (4, 3) leg-dof part of a generalized force vector (nv,)."""
        return jac_stacked_force[self._dof_legs].reshape(NUM_LEGS, NUM_LEG_JOINTS)

    def leg_mass_matrices(self) -> np.ndarray:
        """(4, 3, 3) joint-space mass matrix block of each leg (rotor armature included), kg m^2.

        From the sparse inertia that mj_step1 / mj_forward computed for the current pose.
        """
        mujoco.mj_fullM(self.model, self.data, self._full_mass)
        return self._full_mass[self._leg_mass_index]

    def full_mass_matrix(self) -> np.ndarray:
        """(nv, nv) joint-space mass matrix of the current pose (armature included), kg, kg m,
        kg m^2; a buffer refilled at each call."""
        mujoco.mj_fullM(self.model, self.data, self._full_mass)
        return self._full_mass

    def foot_jacobians_full(self) -> np.ndarray:
        """(4, 3, nv) the feet's full translational Jacobians of the last :meth:`leg_kinematics`
        call, world frame (no new evaluation; a buffer, not a copy)."""
        return self._jacp

    def foot_accel_bias(self, legs: np.ndarray) -> np.ndarray:
        """(len(legs), 3) Jdot qdot of the given feet, world frame, m/s^2: each foot's
        acceleration when every qacc is zero (mj_jacDot at the foot site)."""
        out = np.empty((len(legs), 3))
        for i, leg in enumerate(legs):
            site_pos = self.data.site_xpos[self._foot_sites[leg]]
            mujoco.mj_jacDot(self.model, self.data, self._jacdot, None, site_pos, self._foot_bodies[leg])
            out[i] = self._jacdot @ self.data.qvel
        return out

    def hip_pos_body(self) -> np.ndarray:
        """Ab/ad joint anchors in the trunk frame, (4, 3) m, read from the model."""
        return self._hip_pos_body.copy()

    def joint_pos(self) -> np.ndarray:
        """Leg joint angles, (4, 3) rad."""
        return self.data.qpos[self._qpos_legs].reshape(NUM_LEGS, NUM_LEG_JOINTS).copy()

    def joint_vel(self) -> np.ndarray:
        """Leg joint velocities, (4, 3) rad/s."""
        return self.data.qvel[self._dof_legs].reshape(NUM_LEGS, NUM_LEG_JOINTS).copy()

    def leg_bias_torques(self) -> np.ndarray:
        """Gravity + Coriolis/centrifugal generalized forces at the leg dofs, (4, 3) N m."""
        return self.data.qfrc_bias[self._dof_legs].reshape(NUM_LEGS, NUM_LEG_JOINTS).copy()

    def torque_limits(self) -> np.ndarray:
        """Symmetric joint torque limits from the actuator ctrlrange, (4, 3) N m."""
        return self._ctrl_hi.reshape(NUM_LEGS, NUM_LEG_JOINTS).copy()

    def ctrl_range(self) -> tuple[np.ndarray, np.ndarray]:
        """(12,) lower and (12,) upper bounds of ``ctrl``, N m (copies), leg-major as in (4, 3)."""
        return self._ctrl_lo.copy(), self._ctrl_hi.copy()

    def apply_leg_torques(self, tau: np.ndarray) -> None:
        """Write joint torques (4, 3) N m to ``data.ctrl``, clipped to the torque limits."""
        np.clip(np.reshape(tau, -1), self._ctrl_lo, self._ctrl_hi, out=self.data.ctrl)

    # ---- contacts ----
    def _ground_contact_feet(self) -> list[int]:
        """For each active contact between a robot geom and a ground geom, the robot geom's foot
        index (0..3), or -1 if it is not a foot; in contact order.

        A loop over Python lists: there are a handful of contacts, too few for the numpy form's
        boolean masks, fancy indexing and concatenate to pay their per-call overhead.
        """
        is_robot, is_ground, foot_index = self._is_robot_list, self._is_ground_list, self._foot_index_list
        feet = []
        for g1, g2 in self.data.contact.geom.tolist():
            if is_robot[g1] and is_ground[g2]:
                feet.append(foot_index[g1])
            elif is_robot[g2] and is_ground[g1]:
                feet.append(foot_index[g2])
        return feet

    def feet_in_contact(self) -> np.ndarray:
        """Whether each foot sphere touches the ground, (4,) bool."""
        in_contact = np.zeros(NUM_LEGS, dtype=bool)
        for foot in self._ground_contact_feet():
            if foot >= 0:
                in_contact[foot] = True
        return in_contact

    def trunk_touches_ground(self) -> bool:
        """Whether any robot geom other than a foot touches the ground (a fall)."""
        return any(foot < 0 for foot in self._ground_contact_feet())

    def positive_joint_power_w(self) -> float:
        """Positive mechanical power of the joints now, sum_j max(tau_j qdot_j, 0), W."""
        # Compiled: the numpy form, np.maximum(force * qvel[6:], 0).sum(), is per-call overhead
        # on 12 entries, every tick.
        # The two arrays are views taken once per MjData (each attribute access makes a new one).
        views = self._power_views
        if views is None or views[0] is not self.data:
            views = self._power_views = (self.data, self.data.actuator_force, self.data.qvel)
        return positive_power_w(views[1], views[2])

    def __getstate__(self) -> dict:
        # A copy must take its own views of its own MjData (a copied view is a stale array).
        state = dict(self.__dict__)
        state["_power_views"] = None
        return state

    # ---- mass properties ----
    def total_mass(self) -> float:
        """Sum of the robot's body masses, kg."""
        return float(self.model.body_mass[self._robot_bodies].sum())

    def lumped_inertia_body(self) -> np.ndarray:
        """Composite rotational inertia of the whole robot about its COM, trunk frame, (3, 3) kg m^2.

        Sums every body's inertia rotated to the world frame plus its parallel-axis term
        about the robot COM at the current pose, then rotates the result to the trunk frame.
        """
        b = self._robot_bodies
        mass = self.model.body_mass[b]
        rot = self.data.ximat[b].reshape(-1, 3, 3)
        inertia = np.einsum("bij,bj,bkj->ik", rot, self.model.body_inertia[b], rot)
        r = self.data.xipos[b] - self.data.subtree_com[self._trunk]
        inertia += np.sum(mass * np.einsum("bk,bk->b", r, r)) * np.eye(3)
        inertia -= np.einsum("b,bi,bj->ij", mass, r, r)
        r_trunk = self.data.xmat[self._trunk].reshape(3, 3)
        return r_trunk.T @ inertia @ r_trunk

    def nominal_height(self) -> float:
        """Trunk height of the ``home`` keyframe, m."""
        return float(self.model.key_qpos[self._home, 2])
