"""The pure core: the leg order (:mod:`.legs`), frames (:mod:`.spatial`), the tuning settings
(:mod:`.settings`, :mod:`.controller_config`), and by folder: gaits and their clock
(:mod:`.gait`), footsteps, the body reference and the switch candidates (:mod:`.planning`), the
convex MPC (:mod:`.mpc`) and the numba kernels (:mod:`.kernels`).

Nothing here imports MuJoCo (``tests/test_layers.py`` checks it in a fresh interpreter): the
core can be tested on its own, fast. The MuJoCo shell (``gait_env.sim``, ``gait_env.control``,
the env) sits above it.
"""
