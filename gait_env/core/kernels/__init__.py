"""The numba kernels (compiled once, cached on disk by :mod:`.kernel_cache`): the leg tick, the
whole-body map, the MPC's condensation, the footstep plan, the swing curve, and what they share
(:mod:`.kernel_basics`). Their numpy twins are named ``*_twin`` (see each kernel's docstring)."""
