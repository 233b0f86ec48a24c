"""Settings of the locomotion controller: the whole stack's and the leg controllers'.

Pure data (frozen, range-checked dataclasses): importing them loads no MuJoCo, so that an
env config, a CLI option or a test can hold them without the simulator.
``configs/controller.yaml`` overrides fields. These are the controller-wide values; a gait's
effective settings (its own where it sets one) come from :func:`gait_env.core.settings.resolve`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gait_env.config_loader import check_range, check_vector
from gait_env.core.mpc.convex_mpc import MPCConfig
from gait_env.core.planning.footstep import FootstepConfig
from gait_env.core.planning.reference import ReferenceConfig
from gait_env.errors import ConfigError


@dataclass(frozen=True)
class LegControlConfig:
    """Gains of the leg controllers (Cheetah-Software's values by default). The measurements
    behind each value are in ``docs/controller.md``, one section per setting.

    Attributes:
        swing_apex_m: swing-foot rise at mid-swing, m.
        swing_kp: (3,) Cartesian stiffness in the body frame (x, y, z), N/m.
        swing_kd: (3,) Cartesian damping in the body frame, N s/m.
        stance_kd: (3,) stance damping in the body frame (x, y, z), N s/m, as Cheetah-Software
            keeps its swing damping on in stance: the force a stance leg commands gains
            ``Kd (omega x (foot - trunk) - v_foot)`` (world vectors, gains along the trunk's
            axes), which is ``Kd omega x (foot - trunk)`` over a planted foot. Its vertical part
            damps the trunk's roll and pitch rates at every leg tick, between the MPC's steps.
            Off by default; ``configs/gaits.yaml`` sets the vertical part for the bound and the
            gallop.
        swing_feedforward: add the inverse-dynamics torques of the swing trajectory's acceleration.
        late_touchdown: a foot whose planned stance has begun before it touched the ground
            carries no MPC force and reaches straight down until it does (or its wait ends).
            Only a foot whose swing began in the gait in force is waited for: the first stance
            after a switch begins where the new gait's phase puts it, not where a late swing
            ended. Off by default (a gait's ``late_touchdown`` overrides it; ``gaits.yaml``
            turns it on for the trot, which slid outward in fast turns on feet not yet down).
        reach_down_m: how far below the ground a late foot reaches, m.
        late_touchdown_window: a late foot is waited for up to this fraction of its stance;
            after that it is taken as down, contact or not: a trot pitched nose down after the
            gallop tipped over waiting longer for its late front feet.
        whole_body: map the MPC's forces to stance torques through the whole robot's dynamics
            (:mod:`gait_env.control.whole_body`), so that the trunk gets the acceleration the MPC
            predicted although the legs, 60 % of the mass, move. Off by default; the bound,
            gallop and pronk turn it on in ``configs/gaits.yaml`` (the trot runs better
            without it); compiled with the leg tick.
        whole_body_accel_weight: in that map, the weight of a trunk-acceleration error against
            a force change, accelerations scaled by mass and inertia to forces.
    """

    swing_apex_m: float = 0.06
    swing_kp: tuple[float, float, float] = (700.0, 700.0, 400.0)
    swing_kd: tuple[float, float, float] = (7.0, 7.0, 10.0)
    stance_kd: tuple[float, float, float] = (0.0, 0.0, 0.0)
    swing_feedforward: bool = True
    late_touchdown: bool = False
    reach_down_m: float = 0.03
    late_touchdown_window: float = 0.15
    whole_body: bool = False
    whole_body_accel_weight: float = 3.0

    def __post_init__(self) -> None:
        check_range("swing_apex_m", self.swing_apex_m, 0.0, 0.2)
        check_range("reach_down_m", self.reach_down_m, 0.0, 0.1)
        check_range("late_touchdown_window", self.late_touchdown_window, 0.0, 1.0)
        check_range("whole_body_accel_weight", self.whole_body_accel_weight, 1e-6, 1e6)
        for name in ("swing_kp", "swing_kd", "stance_kd"):
            object.__setattr__(self, name, check_vector(name, getattr(self, name), 3, 0.0, 1e4))


@dataclass(frozen=True)
class ControllerConfig:
    """Settings of the whole locomotion stack (``configs/controller.yaml`` overrides fields).

    Attributes:
        sim_dt_s: MuJoCo timestep, s.
        leg_dt_s: leg-control period, s (a whole multiple of ``sim_dt_s``).
        mpc: the MPC; ``mpc.dt_s`` must be a whole multiple of ``leg_dt_s``.
        footstep: the footstep planner.
        legs: the leg controllers.
        reference: the body reference.
        min_swing_fraction: at a gait switch, swings shorter than this fraction are skipped.
        switch_stance_travel_m: ... but only while the stance this makes stays short enough
            for the foot, which falls behind its hip at the body's speed, to travel at most
            this far over it, m (:attr:`GaitScheduler.max_stance_s` = this / speed).
    """

    sim_dt_s: float = 0.002
    leg_dt_s: float = 0.002
    mpc: MPCConfig = field(default_factory=MPCConfig)
    footstep: FootstepConfig = field(default_factory=FootstepConfig)
    legs: LegControlConfig = field(default_factory=LegControlConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    min_swing_fraction: float = 0.5
    switch_stance_travel_m: float = 0.4

    def __post_init__(self) -> None:
        check_range("sim_dt_s", self.sim_dt_s, 1e-4, 0.01)
        check_range("leg_dt_s", self.leg_dt_s, 1e-4, 0.01)
        check_range("min_swing_fraction", self.min_swing_fraction, 0.0, 1.0)
        check_range("switch_stance_travel_m", self.switch_stance_travel_m, 0.0, 10.0)
        for name, ratio in (
            ("leg_dt_s / sim_dt_s", self.leg_dt_s / self.sim_dt_s),
            ("mpc.dt_s / leg_dt_s", self.mpc.dt_s / self.leg_dt_s),
        ):
            if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
                raise ConfigError(f"{name} = {ratio:g} must be a whole number")

    @property
    def sim_substeps(self) -> int:
        """MuJoCo steps per leg-control tick."""
        return round(self.leg_dt_s / self.sim_dt_s)

    @property
    def mpc_every_ticks(self) -> int:
        """Leg-control ticks per MPC step."""
        return round(self.mpc.dt_s / self.leg_dt_s)
