"""The env's state at a decision point as a few kilobytes, loadable into another env of the same config.

The oracle's worker processes (:mod:`baselines.selection.oracle_pool`) each hold an env built once from
the parent's config; at each decision they are sent a :class:`PortableSnapshot` of the parent,
not the env. From an :class:`~gait_env.envs.env_interval.EnvSnapshot`, it keeps:

- MuJoCo: ``mj_getState(mjSTATE_INTEGRATION)``, (170,) float64 for the Mini Cheetah: time,
  qpos, qvel, act, the constraint solver's warm start, ctrl and the applied forces. That is
  what ``mj_step`` reads of a state; the rest of MjData (kinematics, contacts, the 5.7 MB
  arena) is derived, and ``mj_forward`` of the same state rebuilds it bit for bit (the parent
  stopped at the decision right after an ``mj_forward`` of this state, the fall check).
- the controller (scheduler, reference, MPC, stats, leg and whole-body state), pickled with
  the robot left out (each env has its own; the pickle names it and the loading env puts in
  its robot) and its :class:`~gait_env.core.mpc.convex_mpc.ConvexMPC` by its constructor's arguments
  (its 500 kB of tables are caches of them, rebuilt once per episode in each process);
- the tick count, the time of the last switch, the trunk position at the last MPC step, the
  pending decision (with the candidate phases and predicted costs), the command profile.

Loaded into an env of the same config, the env continues bit for bit as the parent would
have: ``rollout_cost`` gives the same floats (``tests/test_oracle_pool.py`` checks it).
"""

from __future__ import annotations

import io
import pickle
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from gait_env.control.closed_loop import LoopSnapshot
from gait_env.core.mpc.convex_mpc import ConvexMPC, MPCSolution
from gait_env.envs.env_interval import Decision, EnvSnapshot
from gait_env.envs.episodes import CommandProfile
from gait_env.sim.robot import MiniCheetah

# What mj_step needs of MjData to go on exactly as the parent would (see the module docstring).
MJ_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_ROBOT = "robot"  # the pickle's name for the loading env's robot

# ConvexMPC's attributes, all set by its constructor from (mass_kg, inertia_body, config,
# dense) or caches of them; dense_solver and cost_solver hold only solver objects (piqp's dropped by
# their own pickling too) and solve counts, which are statistics, not state a solve reads. An
# attribute not listed fails the export, so that a new one is not silently lost.
_MPC_REBUILT = frozenset(
    {
        "mass_kg",
        "inertia_body",
        "config",
        "dense",
        "dense_solver",
        "cost_solver",
        "_transform",
        "_tables",
        "_q_diag",
        "_pyramid",
        "_solver_options",
        "_inertia_inv",
    }
)
# Per process: the last episodes' MPCs by their arguments (each episode builds one; an env
# reset draws a new inertia from the perturbed start pose).
_MPC_CACHE: dict[bytes, ConvexMPC] = {}
_MPC_CACHE_SIZE = 4


@dataclass(frozen=True)
class PortableSnapshot:
    """An env's state at a decision point, without the env (see the module docstring).

    Attributes:
        mj_state: (mj_stateSize(model, mjSTATE_INTEGRATION),) float64 MuJoCo state.
        controller: the pickled controller (robot by name, MPC by its arguments).
        ticks: leg-control ticks since the episode's start.
        last_switch_s: simulated time of the last gait switch, s (-inf before the first).
        prev_pos_xy: (2,) trunk position in the ground plane at the last MPC step, m.
        pending: the decision point (None at the episode's end).
        profile: the episode's command profile.
    """

    mj_state: np.ndarray
    controller: bytes
    ticks: int
    last_switch_s: float
    prev_pos_xy: np.ndarray
    pending: Decision | None
    profile: CommandProfile | None


def export_snapshot(snap: EnvSnapshot, robot: MiniCheetah) -> PortableSnapshot:
    """The portable form of ``snap``, an env snapshot of an env whose robot is ``robot``."""
    loop = snap.loop
    state = np.empty(mujoco.mj_stateSize(robot.model, MJ_STATE))
    mujoco.mj_getState(robot.model, loop.data, state, MJ_STATE)
    buffer = io.BytesIO()
    _SnapshotPickler(buffer, robot).dump(loop.controller)
    return PortableSnapshot(
        state,
        buffer.getvalue(),
        loop.ticks,
        snap.last_switch_s,
        snap.prev_pos_xy.copy(),
        snap.pending,
        snap.profile,
    )


def import_snapshot(portable: PortableSnapshot, robot: MiniCheetah, scratch: mujoco.MjData) -> EnvSnapshot:
    """An env snapshot of ``portable`` for the env whose robot is ``robot`` (then ``env.restore`` it).

    ``scratch``: an MjData of ``robot.model`` that the snapshot takes as its MuJoCo data (the
    state set and its derived data computed); kept by the caller, so that no 5.7 MB MjData is
    allocated per decision.
    """
    mujoco.mj_setState(robot.model, scratch, portable.mj_state, MJ_STATE)
    mujoco.mj_forward(robot.model, scratch)
    controller = _SnapshotUnpickler(io.BytesIO(portable.controller), robot).load()
    loop = LoopSnapshot(scratch, controller, portable.ticks)
    return EnvSnapshot(
        loop, portable.last_switch_s, portable.prev_pos_xy.copy(), portable.pending, portable.profile
    )


class _SnapshotPickler(pickle.Pickler):
    """Pickles a controller with ``robot`` by name, the MPC by its arguments and the lazy parts
    of an MPC solution computed (a closure does not pickle)."""

    def __init__(self, file: io.BytesIO, robot: MiniCheetah) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._robot = robot

    def persistent_id(self, obj: Any) -> str | None:
        return _ROBOT if obj is self._robot else None

    def reducer_override(self, obj: Any) -> Any:
        if isinstance(obj, ConvexMPC):
            unknown = set(vars(obj)) - _MPC_REBUILT
            if unknown:
                raise TypeError(
                    f"ConvexMPC has attributes {sorted(unknown)} that a portable snapshot would "
                    "drop: list them in gait_env.envs.portable_snapshot._MPC_REBUILT if its "
                    "constructor rebuilds them, else carry them"
                )
            tables = tuple(getattr(obj, "_tables", ()))  # the (horizon, weights) keys built so far
            return _rebuilt_mpc, (obj.mass_kg, obj.inertia_body, obj.config, obj.dense, tables)
        if isinstance(obj, MPCSolution):
            # The dense path computes the predicted states on first access, from a closure;
            # computing them now gives the very floats a later access would.
            lazy = obj.predicted_states
            return MPCSolution, (obj.forces, obj.cost, obj.status, obj.build_ms, obj.solve_ms, lazy)
        return NotImplemented


class _SnapshotUnpickler(pickle.Unpickler):
    """Loads what :class:`_SnapshotPickler` wrote, ``robot`` where the robot was."""

    def __init__(self, file: io.BytesIO, robot: MiniCheetah) -> None:
        super().__init__(file)
        self._robot = robot

    def persistent_load(self, pid: Any) -> Any:
        if pid != _ROBOT:
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        return self._robot


def _rebuilt_mpc(
    mass_kg: float,
    inertia_body: np.ndarray,
    config: Any,
    dense: bool,
    tables: tuple[tuple[int, tuple[float, ...]], ...],
) -> ConvexMPC:
    """The MPC of these arguments, built once per process and episode, with the parent's
    ``tables`` made (the snapshot's controller is a template that ``restore`` deep-copies, MPC
    included: tables made in a rollout die with it, so the template must hold them already)."""
    key = pickle.dumps((mass_kg, inertia_body, config, dense))
    mpc = _MPC_CACHE.get(key)
    if mpc is None:
        mpc = ConvexMPC(mass_kg, inertia_body, config, dense=dense)
        while len(_MPC_CACHE) >= _MPC_CACHE_SIZE:
            _MPC_CACHE.pop(next(iter(_MPC_CACHE)))
        _MPC_CACHE[key] = mpc
    for horizon, weights in tables:
        mpc.horizon_tables(horizon, weights)
    return mpc
