"""The convex MPC: the lumped single-rigid-body model, the condensed QP it builds
(:mod:`.condensed_qp`, :mod:`.mpc_dense` and its batch), the solvers' dense paths (daqp, piqp),
the torque-derived force caps, and :class:`~gait_env.core.mpc.convex_mpc.ConvexMPC` that solves
one step (:mod:`.convex_mpc`, its settings in :mod:`.mpc_config`).
"""

from gait_env._moved import renamed

# This package took the path of the old module gait_env.core.mpc (now .convex_mpc): its names
# still import from here for one release, with a warning.
__getattr__ = renamed(__name__, forward_to="gait_env.core.mpc.convex_mpc")
