"""gait_env: a Mini Cheetah in MuJoCo under convex MPC, with gait-transition choice as an RL task."""

__version__ = "0.1.0"

from gait_env.envs import register_envs
from gait_env.rendering import use_headless_gl

# Before anything imports MuJoCo: offscreen rendering on a machine without a display needs
# OSMesa (or EGL, if MUJOCO_GL says so); a machine with a display keeps MuJoCo's default.
use_headless_gl()
register_envs()
