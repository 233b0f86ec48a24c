"""Rendering of the GaitTransition env: an offscreen camera that follows the trunk, or MuJoCo's
passive viewer (see the env card's Rendering section)."""

from __future__ import annotations

import os
import sys
import time
from typing import Any

import mujoco
import numpy as np

from gait_env.envs.env_config import RenderConfig
from gait_env.sim.headless_gl import (
    RenderingUnavailable,
    active_backend,
    require_offscreen_rendering,
    unavailable_message,
)
from gait_env.sim.robot import MiniCheetah


def has_display() -> bool:
    """Whether a window can open (macOS and Windows always; elsewhere DISPLAY or WAYLAND_DISPLAY)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class EnvRenderer:
    """The env's renderer and viewer, each made on first use.

    Args:
        config: image size, camera distance and angles, frames per simulated second.
    """

    def __init__(self, config: RenderConfig) -> None:
        self.config = config
        self._renderer: mujoco.Renderer | None = None
        self._camera: mujoco.MjvCamera | None = None
        self._viewer: Any = None
        self._viewer_wall_s = 0.0

    def rgb(self, robot: MiniCheetah) -> np.ndarray:
        """(H, W, 3) uint8 frame of ``robot`` from the following camera."""
        cfg = self.config
        if self._renderer is None:
            require_offscreen_rendering()
            try:
                self._renderer = mujoco.Renderer(robot.model, cfg.height, cfg.width)
            except (ImportError, OSError, RuntimeError, AttributeError, mujoco.FatalError) as exc:
                # The backend's libraries load but give no context (e.g. EGL without a device).
                why = f"MUJOCO_GL={active_backend() or 'unset'} gave no OpenGL context ({exc})"
                raise RenderingUnavailable(unavailable_message(why)) from exc
            self._camera = mujoco.MjvCamera()
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self._camera.distance = cfg.distance_m
            self._camera.azimuth = cfg.azimuth_deg
            self._camera.elevation = cfg.elevation_deg
        self._camera.lookat[:] = robot.base_pos_world()
        self._renderer.update_scene(robot.data, self._camera)
        return self._renderer.render().copy()

    def human(self, robot: MiniCheetah) -> None:
        """Sync the passive viewer with ``robot``, at about real time."""
        if self._viewer is None:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(robot.model, robot.data)
            self._viewer.cam.distance = self.config.distance_m
            self._viewer_wall_s = time.perf_counter()
        self._viewer.cam.lookat[:] = robot.base_pos_world()
        self._viewer.sync()
        # Keep the picture at about real time.
        frame_s = 1.0 / self.config.fps
        wait = self._viewer_wall_s + frame_s - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        self._viewer_wall_s = time.perf_counter()

    def close(self) -> None:
        """Release the renderer and the viewer (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
