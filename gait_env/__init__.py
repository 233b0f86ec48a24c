"""gait_env: a Mini Cheetah in MuJoCo under convex MPC, with gait-transition choice as an RL task."""

__version__ = "0.1.0"

from gait_env.envs import register_envs
from gait_env.headless_gl import choose_backend

# Before anything imports MuJoCo (which reads MUJOCO_GL once): a headless backend whose
# libraries load, or none; never one that would break the import (see gait_env.headless_gl).
choose_backend()
register_envs()
