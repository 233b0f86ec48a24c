"""The pure core: gaits, scheduler, footsteps, MPC, swing, body reference, leg order, the
controller's settings and the mathematics of transition candidates.

Nothing here imports MuJoCo (``tests/test_layers.py`` checks it in a fresh interpreter);
the simulation shell (robot, controller, closed loop, env) sits beside it in ``gait_env``.
"""
