"""The headless GL backend is chosen by what loads; with nothing that loads, all but rendering works.

The choice itself is tested with fake probes (fast). The machine without any OpenGL library
is a subprocess whose ``ctypes`` cannot load one (``tests/no_gl/sitecustomize.py``), for
gait_env's probe and for PyOpenGL alike, with ``MUJOCO_GL`` and ``DISPLAY`` unset: CI installs
libosmesa6, and these tests show what a user without it gets.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from gait_env.sim.headless_gl import (
    DEBIAN_PACKAGES,
    RenderingUnavailable,
    choose_backend,
    require_offscreen_rendering,
)

NO_GL_DIR = Path(__file__).parent / "no_gl"
EVERY_PACKAGE = ("libosmesa6", "libegl1 libgl1-mesa-dri libegl-mesa0")


def probe_of(*names: str):
    """A library probe that finds exactly ``names``."""
    return lambda name: name in names


@pytest.mark.parametrize(
    ("libraries", "chosen"),
    [
        (("OSMesa", "EGL", "GL"), "osmesa"),
        (("OSMesa",), "osmesa"),
        (("EGL", "GL"), "egl"),
        (("EGL", "OpenGL"), "egl"),
        (("EGL",), None),  # EGL alone: PyOpenGL's EGL platform also needs a GL library
        ((), None),
    ],
)
def test_headless_choice_follows_what_loads(libraries: tuple[str, ...], chosen: str | None) -> None:
    environ: dict[str, str] = {}
    assert choose_backend(environ, "linux", probe_of(*libraries)) == chosen
    assert environ.get("MUJOCO_GL") == chosen


def test_a_user_choice_that_loads_is_kept_and_a_display_keeps_mujocos_default() -> None:
    environ = {"MUJOCO_GL": "egl"}
    assert choose_backend(environ, "linux", probe_of("OSMesa", "EGL", "GL")) == "egl"
    assert environ == {"MUJOCO_GL": "egl"}
    environ = {"MUJOCO_GL": "glfw"}
    assert choose_backend(environ, "linux", probe_of()) == "glfw"
    environ = {"DISPLAY": ":0"}
    assert choose_backend(environ, "linux", probe_of("OSMesa")) is None
    assert "MUJOCO_GL" not in environ
    environ = {}
    assert choose_backend(environ, "darwin", probe_of()) is None and environ == {}


def test_a_user_choice_that_cannot_load_is_dropped_with_a_warning() -> None:
    environ = {"MUJOCO_GL": "osmesa"}
    with pytest.warns(RuntimeWarning, match="libosmesa6"):
        assert choose_backend(environ, "linux", probe_of("EGL", "GL")) is None
    assert "MUJOCO_GL" not in environ  # so that `import mujoco` does not fail in PyOpenGL


def test_asking_for_a_frame_without_a_backend_names_the_debian_packages() -> None:
    with pytest.raises(RenderingUnavailable) as caught:
        require_offscreen_rendering({}, "linux", probe_of())
    message = str(caught.value)
    assert len(message.splitlines()) == 1
    for packages in EVERY_PACKAGE:
        assert packages in message
    assert set(DEBIAN_PACKAGES.values()) == set(EVERY_PACKAGE)
    with pytest.raises(RenderingUnavailable, match="MUJOCO_GL=egl"):
        require_offscreen_rendering({"MUJOCO_GL": "egl"}, "linux", probe_of("OSMesa"))
    require_offscreen_rendering({"MUJOCO_GL": "osmesa"}, "linux", probe_of("OSMesa"))
    require_offscreen_rendering({"DISPLAY": ":0"}, "linux", probe_of())
    require_offscreen_rendering({}, "win32", probe_of())


# ---- a machine with no OpenGL library at all, in subprocesses ---------------------------------


def no_gl_environ(**extra: str) -> dict[str, str]:
    """The environment of a subprocess on "a machine without OpenGL": no display, no MUJOCO_GL."""
    environ = {
        k: v
        for k, v in os.environ.items()
        if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")
    }
    environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(NO_GL_DIR), environ.get("PYTHONPATH")]))
    environ.update(extra)
    return environ


def run_python(code: str, environ: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=environ,
        cwd=cwd,
        timeout=600,
    )


def test_the_stand_in_machine_has_no_opengl(tmp_path: Path) -> None:
    done = run_python(
        """
        from gait_env.sim.headless_gl import loadable_backends
        print(list(loadable_backends()))
        """,
        no_gl_environ(),
        tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


ENV_WITHOUT_GL = """
    import json, os, sys
    import gait_env
    imported_mujoco = "mujoco" in sys.modules
    import gymnasium
    env = gymnasium.make("GaitTransition-v1", render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(int(info["candidate_costs"].argmin()))
    try:
        env.render()
        error = None
    except gait_env.sim.headless_gl.RenderingUnavailable as exc:
        error = str(exc)
    print(json.dumps({"mujoco_gl": os.environ.get("MUJOCO_GL"), "imported_mujoco": imported_mujoco,
                      "reward": float(reward), "error": error}))
"""


@pytest.mark.parametrize("user_choice", [None, "osmesa", "egl"])
def test_without_opengl_everything_but_rendering_works(tmp_path: Path, user_choice: str | None) -> None:
    extra = {} if user_choice is None else {"MUJOCO_GL": user_choice}
    done = run_python(ENV_WITHOUT_GL, no_gl_environ(**extra), tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["mujoco_gl"] is None  # none chosen; a user's that cannot load is dropped
    assert result["imported_mujoco"] is False  # the choice came before MuJoCo read MUJOCO_GL
    assert result["reward"] < 0
    assert result["error"] is not None and len(result["error"].splitlines()) == 1
    for packages in EVERY_PACKAGE:
        assert packages in result["error"]
    if user_choice is not None:
        assert f"MUJOCO_GL={user_choice}" in done.stderr  # the warning says why it was dropped
        assert f"MUJOCO_GL={user_choice} was set" in result["error"]


def test_without_opengl_the_commands_run_and_video_says_what_to_install(tmp_path: Path) -> None:
    environ = no_gl_environ()
    cli = [sys.executable, "-m", "gait_env"]
    done = subprocess.run(
        [*cli, "run", "--gait", "trot", "--speed", "0.5", "--duration", "0.5", "--out", "run"],
        capture_output=True,
        text=True,
        env=environ,
        cwd=tmp_path,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert (tmp_path / "run" / "summary.json").is_file() and (tmp_path / "run" / "tracking.png").is_file()
    done = subprocess.run(
        [*cli, "video", "--policy", "argmin", "--out", "episode.mp4"],
        capture_output=True,
        text=True,
        env=environ,
        cwd=tmp_path,
        timeout=600,
    )
    assert done.returncode == 2
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gait-env: error: offscreen rendering needs OpenGL"), err
    assert all(packages in err[0] for packages in EVERY_PACKAGE)
    assert not (tmp_path / "episode.mp4").exists()
