"""gait_env: a Mini Cheetah in MuJoCo under convex MPC, with gait-transition choice as an RL task."""

__version__ = "0.1.0"

from gait_env.envs import register_envs

register_envs()
