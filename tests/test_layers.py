"""The layout: the pure core imports no MuJoCo."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import gait_env.core


def core_modules() -> list[str]:
    return sorted(f"gait_env.core.{m.name}" for m in pkgutil.iter_modules(gait_env.core.__path__))


def test_every_core_module_imports_without_mujoco() -> None:
    modules = ["gait_env.core", *core_modules()]
    assert "gait_env.core.mpc" in modules and "gait_env.core.controller_config" in modules
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        "    assert 'mujoco' not in sys.modules, name\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
