"""The pose-dependent normal-force caps (gait_env.core.mpc.torque_caps) and their use in the MPC.

The caps' claim is checked against MuJoCo's own map of a point force to joint torques
(``mj_applyFT``), not the Jacobian the caps are computed from; the MPC's use of them on every
solver path against each other.
"""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest
from conftest import INERTIA_BODY, MASS_KG, random_problem

from gait_env.control.closed_loop import ClosedLoop
from gait_env.core.gait.gaits import GaitTuning
from gait_env.core.legs import NUM_LEGS
from gait_env.core.mpc.convex_mpc import ConvexMPC, MPCConfig
from gait_env.core.mpc.torque_caps import first_step_caps, stance_force_caps
from gait_env.core.planning.reference import Command
from gait_env.errors import ConfigError
from gait_env.sim.robot import MiniCheetah

MU = 0.4


def _joint_torques_of(robot: MiniCheetah, leg: int, force_world: np.ndarray) -> np.ndarray:
    """(3,) the generalized force on ``leg``'s joints of ``force_world`` (N) at its foot, by
    MuJoCo's mj_applyFT (independent of foot_jacobians_world)."""
    site = robot.foot_site_ids[leg]
    qfrc = np.zeros(robot.model.nv)
    point = robot.data.site_xpos[site].copy()
    body = robot.model.site_bodyid[site]
    mujoco.mj_applyFT(robot.model, robot.data, force_world, np.zeros(3), point, body, qfrc)
    return qfrc[6:].reshape(NUM_LEGS, 3)[leg]


def _random_pose(robot: MiniCheetah, rng: np.random.Generator) -> None:
    robot.reset_home()
    qpos = robot.data.qpos.copy()  # the trunk level at the home height, the legs moved
    qpos[7:] += rng.uniform(-0.4, 0.4, 12)
    robot.set_state(qpos, np.zeros(robot.model.nv))
    robot.forward()


@pytest.mark.parametrize("margin", [0.5, 0.75, 1.0])
def test_no_force_of_the_capped_pyramid_loads_a_joint_past_the_margin(margin: float) -> None:
    """At random poses every corner of each foot's capped pyramid (and random forces inside
    it) makes joint torques within margin x the limits, by MuJoCo's own force map; and the cap
    is the largest such: some corner brings some joint to exactly margin x its limit."""
    robot = MiniCheetah()
    rng = np.random.default_rng(7)
    limits = robot.torque_limits()
    for _ in range(5):
        _random_pose(robot, rng)
        caps = stance_force_caps(robot.foot_jacobians_world(), limits, MU, margin, fz_max_n=1e4)
        assert np.all(caps > 0)
        for leg in range(NUM_LEGS):
            cap = caps[leg]
            signs = itertools.product((-1.0, 1.0), (-1.0, 1.0))
            corners = [np.array([sx * MU * cap, sy * MU * cap, cap]) for sx, sy in signs]
            inside = [cap * np.array([*rng.uniform(-MU, MU, 2), 1.0]) * rng.uniform() for _ in range(20)]
            use = np.array([np.abs(_joint_torques_of(robot, leg, f)) / limits[leg] for f in corners + inside])
            assert use.max() <= margin * (1 + 1e-9)
            np.testing.assert_allclose(use[: len(corners)].max(), margin, rtol=1e-9)


def test_the_mpcs_own_cap_bounds_the_caps() -> None:
    robot = MiniCheetah()
    robot.reset_home()
    robot.forward()
    caps = stance_force_caps(robot.foot_jacobians_world(), robot.torque_limits(), MU, 1.0, fz_max_n=50.0)
    np.testing.assert_array_equal(caps, np.full(NUM_LEGS, 50.0))


def test_first_step_caps_follow_the_qps_force_order() -> None:
    """Forces are ordered step by step, legs FR FL HR HL within a step: the first step's get
    their leg's cap, the later ones the MPC's own."""
    plan = np.array([[True, False, False, True], [True, True, False, False], [False, False, True, True]])
    caps = first_step_caps(plan, np.array([10.0, 20.0, 30.0, 40.0]), fz_max_n=180.0)
    np.testing.assert_array_equal(caps, [10.0, 40.0, 180.0, 180.0, 180.0, 180.0])
    np.testing.assert_array_equal(first_step_caps(plan, np.full(4, 500.0), 180.0)[:2], [180.0, 180.0])


def _mpc(solver: str) -> ConvexMPC:
    return ConvexMPC(MASS_KG, INERTIA_BODY, MPCConfig(mu=MU, solver=solver))


@pytest.mark.parametrize("solver", ["daqp", "piqp", "clarabel"])
def test_the_mpcs_first_step_keeps_its_caps_on_every_solver_path(solver: str) -> None:
    """Caps below what the plan asks for bind on the first step's feet, on daqp's and piqp's
    dense paths and through qpsolvers (clarabel) alike: the same optimal cost (1e-6 relative),
    and on the dense paths forces within 1e-3 N of each other (clarabel, at its tolerances,
    leaves up to 1e-2 N along the optimum's flat directions)."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        p = random_problem(rng)
        if p.plan[0].sum() == 0:
            continue
        free = _mpc(solver).solve(p.x0, p.x_ref, p.feet, p.plan)
        fz_free = free.forces[0, :, 2]
        caps = np.where(p.plan[0], 0.5 * np.maximum(fz_free, 2.0), 180.0)
        capped = _mpc(solver).solve(p.x0, p.x_ref, p.feet, p.plan, first_step_fz_max=caps)
        assert capped.ok
        assert np.all(capped.forces[0, :, 2] <= caps + 1e-6)
        # Checked against another path: clarabel (through qpsolvers' bounds) for the dense paths.
        other = "clarabel" if solver != "clarabel" else "daqp"
        reference = _mpc(other).solve(p.x0, p.x_ref, p.feet, p.plan, first_step_fz_max=caps)
        np.testing.assert_allclose(capped.cost, reference.cost, rtol=1e-6)
        if solver == "piqp":
            dense = _mpc("daqp").solve(p.x0, p.x_ref, p.feet, p.plan, first_step_fz_max=caps)
            np.testing.assert_allclose(capped.forces, dense.forces, atol=1e-3)
        # Where a stance foot had pushed more than 2 N, the cap (half of that) binds.
        binding = p.plan[0] & (fz_free > 2.0)
        np.testing.assert_allclose(capped.forces[0, binding, 2], caps[binding], atol=1e-5)


def test_a_gait_tuning_margin_out_of_range_is_an_error_naming_it() -> None:
    with pytest.raises(ConfigError, match="stance_torque_margin"):
        GaitTuning(stance_torque_margin=1.5)
    with pytest.raises(ConfigError, match="stance_torque_margin"):
        GaitTuning(stance_torque_margin=0.0)


def _first_step_solves(gait: str, speed: float) -> tuple[list, float]:
    """The caps the controller hands its MPC at each step of 1.5 s of ``gait`` at ``speed`` (None
    or (4,)), each with the first step's normal forces the MPC answered (4,); and its fz_max_n."""
    loop = ClosedLoop(gait, seed=1, command=Command(vx=speed))
    mpc = loop.controller.mpc
    solve, asked = mpc.solve, []

    def spy(*args, first_step_fz_max=None, **kwargs):
        solution = solve(*args, first_step_fz_max=first_step_fz_max, **kwargs)
        asked.append((first_step_fz_max, solution.forces[0, :, 2] if solution.ok else None))
        return solution

    mpc.solve = spy
    for _ in range(int(1.5 / loop.leg_dt_s)):
        loop.tick()
    return asked, mpc.config.fz_max_n


def test_the_gallop_caps_its_first_step_and_the_trot_does_not() -> None:
    """The controller hands the MPC its pose's caps in the gallop and none in the trot; in a
    3 m/s gallop the MPC's first-step normal forces stay within the caps, and the caps bind."""
    trot, _ = _first_step_solves("trot", 1.0)
    assert len(trot) > 50 and all(caps is None for caps, _ in trot)
    gallop, fz_max = _first_step_solves("gallop", 3.0)
    assert len(gallop) > 50 and all(caps is not None and fz is not None for caps, fz in gallop)
    caps = np.array([c for c, _ in gallop])
    fz = np.array([f for _, f in gallop])
    assert np.all(fz <= caps + 1e-6)
    assert np.all(caps < fz_max)
    assert np.isclose(fz, caps, atol=1e-4).sum() > 10  # the caps bind in the gallop


@pytest.mark.parametrize("margin", [0.0, -0.5, 1.2])
def test_a_margin_outside_its_range_is_refused(margin: float) -> None:
    with pytest.raises(ValueError, match="margin"):
        stance_force_caps(np.zeros((4, 3, 3)), np.ones((4, 3)), MU, margin, fz_max_n=180.0)
