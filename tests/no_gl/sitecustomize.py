"""Imported at start-up by any Python whose path holds this folder: OpenGL libraries do not load.

The tests put this folder on ``PYTHONPATH`` of a subprocess to stand for a machine with no
OpenGL library at all (no libOSMesa, libEGL, libGL, libOpenGL or libGLES): every
``ctypes.CDLL`` of those names fails as it would there, for gait_env's probe and for
PyOpenGL alike, and ``ctypes.util.find_library`` finds none of them.
"""

import ctypes
import ctypes.util
import os

_BLOCKED = ("OSMesa", "EGL", "GL", "OpenGL", "GLESv1_CM", "GLESv2")
_PREFIXES = tuple(f"lib{name}.so" for name in _BLOCKED)
_init = ctypes.CDLL.__init__
_find_library = ctypes.util.find_library


def _is_blocked(filename: str) -> bool:
    base = os.path.basename(filename)
    return any(base == prefix or base.startswith(prefix + ".") for prefix in _PREFIXES)


def _init_without_gl(self, name, *args, **kwargs):
    if name and _is_blocked(os.fspath(name)):
        raise OSError(f"{name}: cannot open shared object file: No such file or directory")
    _init(self, name, *args, **kwargs)


def _find_library_without_gl(name):
    return None if name in _BLOCKED else _find_library(name)


ctypes.CDLL.__init__ = _init_without_gl
ctypes.util.find_library = _find_library_without_gl
