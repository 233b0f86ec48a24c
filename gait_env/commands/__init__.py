"""Subcommands of ``gait-env``; see :mod:`gait_env.cli`."""
