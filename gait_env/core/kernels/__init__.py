"""The numba kernels (compiled once, cached on disk by :mod:`.kernel_cache`): the leg tick, the
whole-body map, the MPC's condensation, the footstep plan, the swing curve, and what they share
(:mod:`.kernel_basics`). Their numpy twins, ``NAME_twin``: :mod:`gait_env.core.twins` (the pure
ones) and :mod:`gait_env.control.leg_tick_twin` (the leg tick's, which needs MuJoCo)."""
