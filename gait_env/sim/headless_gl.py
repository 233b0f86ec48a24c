"""Which OpenGL backend MuJoCo renders offscreen with, chosen by what can actually load.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported, and imports the backend's PyOpenGL
platform then. A backend whose library is missing does not fail cleanly: with
``MUJOCO_GL=osmesa`` and no ``libOSMesa``, ``import mujoco`` itself raises an
``AttributeError`` from PyOpenGL. So ``import gait_env`` calls :func:`choose_backend`
before anything imports MuJoCo, and it only ever names a backend whose libraries load:

1. ``MUJOCO_GL`` set by the user: kept if it loads (or is not a headless backend, e.g.
   ``glfw``); if it names ``osmesa`` or ``egl`` and that cannot load, it is removed with
   a warning, so that everything but rendering still works;
2. a display (``DISPLAY`` or ``WAYLAND_DISPLAY``), or not Linux: MuJoCo's default;
3. otherwise the first of :data:`HEADLESS_BACKENDS` whose libraries load (OSMesa needs
   no GPU and no vendor library, so it comes first; EGL serves where it is missing);
4. nothing loads: ``MUJOCO_GL`` stays unset, and asking for a frame raises
   :class:`RenderingUnavailable` (:func:`require_offscreen_rendering`), naming the
   Debian packages that would fix it.

The probe loads libraries by the names PyOpenGL itself tries (``libX.so``, then
``libX.so.9`` down to ``libX.so.0``), so what it finds is what PyOpenGL will find.
This module imports nothing from MuJoCo or PyOpenGL.
"""

from __future__ import annotations

import ctypes
import os
import sys
import warnings
from collections.abc import Callable, Mapping, MutableMapping

# Headless backends in order of preference.
HEADLESS_BACKENDS: tuple[str, ...] = ("osmesa", "egl")
# Per backend, the libraries PyOpenGL loads: one name of each inner tuple must load.
BACKEND_LIBRARIES: dict[str, tuple[tuple[str, ...], ...]] = {
    "osmesa": (("OSMesa",),),
    "egl": (("EGL",), ("OpenGL", "GL", "GLESv2")),
}
# The Debian packages that provide each backend.
DEBIAN_PACKAGES: dict[str, str] = {
    "osmesa": "libosmesa6",
    "egl": "libegl1 libgl1-mesa-dri libegl-mesa0",
}

LibraryProbe = Callable[[str], bool]


class RenderingUnavailable(RuntimeError):
    """No OpenGL backend can render offscreen here; the message names the packages to install."""


# What choose_backend() found, for the error message at render time.
_state: dict[str, str | None] = {"requested": None}


def can_load(name: str) -> bool:
    """Whether the shared library ``lib<name>`` loads, by the file names PyOpenGL tries."""
    for filename in [f"lib{name}.so"] + [f"lib{name}.so.{i}" for i in range(9, -1, -1)]:
        try:
            ctypes.CDLL(filename)
        except OSError:
            continue
        return True
    return False


def backend_loads(backend: str, probe: LibraryProbe = can_load) -> bool:
    """Whether every library of headless ``backend`` ("osmesa" or "egl") loads."""
    return all(any(probe(name) for name in options) for options in BACKEND_LIBRARIES[backend])


def loadable_backends(probe: LibraryProbe = can_load) -> tuple[str, ...]:
    """The headless backends whose libraries load, in order of preference."""
    return tuple(b for b in HEADLESS_BACKENDS if backend_loads(b, probe))


def _has_display(environ: Mapping[str, str]) -> bool:
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def choose_backend(
    environ: MutableMapping[str, str] | None = None,
    platform: str | None = None,
    probe: LibraryProbe = can_load,
) -> str | None:
    """Set ``MUJOCO_GL`` in ``environ`` (default ``os.environ``) as the module docstring says.

    Returns the backend in effect (``MUJOCO_GL``'s value, or None for MuJoCo's default).
    Does nothing once MuJoCo is imported (its choice is made) unless ``environ`` is given.
    """
    explicit = environ is not None
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    current = active_backend(environ)
    if not explicit and "mujoco" in sys.modules:
        return current
    if not platform.startswith("linux"):
        return current
    if current is not None:
        _state["requested"] = current
        if current in HEADLESS_BACKENDS and not backend_loads(current, probe):
            del environ["MUJOCO_GL"]
            warnings.warn(
                f"MUJOCO_GL={current} is set, but its libraries do not load (Debian: "
                f"{DEBIAN_PACKAGES[current]}); MUJOCO_GL is unset so that everything but rendering works",
                RuntimeWarning,
                stacklevel=2,
            )
            return None
        return current
    if _has_display(environ):
        return None
    backend = next((b for b in HEADLESS_BACKENDS if backend_loads(b, probe)), None)
    if backend is not None:
        environ["MUJOCO_GL"] = backend
    return backend


def active_backend(environ: Mapping[str, str] | None = None) -> str | None:
    """``MUJOCO_GL`` as MuJoCo reads it (lower case), or None for MuJoCo's default."""
    environ = os.environ if environ is None else environ
    return environ.get("MUJOCO_GL", "").strip().lower() or None


def require_offscreen_rendering(
    environ: Mapping[str, str] | None = None,
    platform: str | None = None,
    probe: LibraryProbe = can_load,
) -> None:
    """Raise :class:`RenderingUnavailable` unless MuJoCo's backend here can render offscreen.

    Linux only: a headless backend (``MUJOCO_GL`` osmesa or egl) whose libraries load, or a
    display for MuJoCo's default (GLFW). Other platforms are left to MuJoCo.
    """
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if not platform.startswith("linux"):
        return
    backend = active_backend(environ)
    if backend in HEADLESS_BACKENDS:
        if backend_loads(backend, probe):
            return
        raise RenderingUnavailable(unavailable_message(f"MUJOCO_GL={backend}, but its libraries do not load"))
    if not _has_display(environ):
        requested = _state["requested"]
        if requested in HEADLESS_BACKENDS:
            why = f"MUJOCO_GL={requested} was set, but its libraries do not load"
        else:
            why = "no display, and neither OSMesa nor EGL loads"
        raise RenderingUnavailable(unavailable_message(why))


def unavailable_message(why: str) -> str:
    """One line: why no frame can be rendered, and the Debian packages that fix it."""
    return (
        f"offscreen rendering needs OpenGL: {why}. Install Debian's {DEBIAN_PACKAGES['osmesa']} (OSMesa) "
        f"or {DEBIAN_PACKAGES['egl']} (EGL), then start Python again (or set MUJOCO_GL yourself)"
    )
