"""The Mini Cheetah's actuators as an electrical load: each motor's current and Joule loss from
the joint torques.

The published constants (Cheetah-Software ``MiniCheetah.h`` / ``ActuatorModel.h``) and the
convention (``tau_m = tau / gear``, ``i = tau_m / (1.5 KT)``, loss ``i^2 R``) are stated in
:mod:`gait_env.studies.cost_of_transport`, whose electrical measure they give; the GaitChoice env's
electrical energy term sums the same :func:`joule_power_w` tick by tick. They live here, in the
robot's layer, so that the envs and the studies read one formula without importing each other.
"""

from __future__ import annotations

import numpy as np

from gait_env.core.legs import NUM_LEGS

# Mini Cheetah actuators (Cheetah-Software MiniCheetah.h / ActuatorModel.h).
MOTOR_KT_NM_PER_A = 0.05  # _motorKT: flux linkage times pole pairs
MOTOR_RESISTANCE_OHM = 0.173  # _motorR
GEAR_RATIOS: tuple[float, float, float] = (6.0, 6.0, 9.33)  # ab/ad, hip, knee
CURRENT_FACTOR = 1.5  # i = tau_m / (1.5 KT)
THREE_PHASE_LOSS_FACTOR = 1.5  # the three-phase reading's loss over i^2 R (recorded, not applied)
# (12,) W per (N m)^2 of joint torque, leg-major as actuator_force: R / (gear 1.5 KT)^2.
JOULE_COEFF_W_PER_NM2 = np.tile(
    MOTOR_RESISTANCE_OHM / (np.asarray(GEAR_RATIOS) * CURRENT_FACTOR * MOTOR_KT_NM_PER_A) ** 2, NUM_LEGS
)


def motor_currents_a(joint_torques_nm: np.ndarray) -> np.ndarray:
    """Each motor's current, A, from joint torques (4, 3) or (12,) N m (leg-major, joints ab/ad,
    hip, knee): ``tau / gear / (1.5 KT)``; the same shape."""
    tau = np.asarray(joint_torques_nm, dtype=float)
    gears = np.asarray(GEAR_RATIOS)
    return (tau.reshape(NUM_LEGS, 3) / gears / (CURRENT_FACTOR * MOTOR_KT_NM_PER_A)).reshape(tau.shape)


def joule_power_w(joint_torques_nm: np.ndarray) -> float:
    """The twelve motors' Joule losses, sum of ``i^2 R``, W, at joint torques (4, 3) or (12,) N m."""
    tau = np.asarray(joint_torques_nm, dtype=float).reshape(-1)
    return float(JOULE_COEFF_W_PER_NM2 @ (tau * tau))
