"""gait_env: a Mini Cheetah in MuJoCo under convex MPC, with gait-transition choice as an RL task."""

__version__ = "0.1.0"

from gait_env import _moved
from gait_env.envs import register_envs
from gait_env.sim.headless_gl import choose_backend

# Old module paths (before the layers became folders) keep importing, with a warning.
_moved.install()
# Before anything imports MuJoCo (which reads MUJOCO_GL once): a headless backend whose
# libraries load, or none; never one that would break the import (see gait_env.sim.headless_gl).
choose_backend()
register_envs()
