"""What the GaitTransition and GaitChoice envs do alike: the start of an episode (``reset``'s
options check, seeding, the command profile's draw), rendering, the closed loop's parts, the
command now, frames while simulating and the timing entries of ``info``.

:class:`SimulatedEnvViews` is a mixin (put it before ``gym.Env`` among the bases, so that its
``render`` and ``close`` win). The env that uses it holds ``self._sim`` (a simulator with ``loop``,
``profile`` and ``on_frame``), ``self._renderer`` (an :class:`~gait_env.envs.env_rendering.EnvRenderer`),
``self._frame_callback``, ``self._mass_g``, ``self.render_mode`` and ``self.config.record_timing``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from gait_env.control.closed_loop import ClosedLoop
from gait_env.control.controller import LocomotionController
from gait_env.envs.episodes import CommandProfile, generate_profile
from gait_env.sim.robot import MiniCheetah


class SimulatedEnvViews:
    """Rendering, properties, frames and timing shared by the envs on a decision-interval simulator."""

    _sim: Any
    _renderer: Any
    _frame_callback: Callable[[Any], None] | None
    _mass_g: float
    _bands: Any
    _episode_over: bool
    np_random: Any
    render_mode: str | None
    config: Any

    def render(self) -> np.ndarray | None:
        """An RGB frame (H, W, 3) uint8 in "rgb_array" mode; a viewer sync in "human" mode."""
        if self.render_mode == "rgb_array":
            return self._renderer.rgb(self.robot)
        if self.render_mode == "human":
            self._renderer.human(self.robot)
        return None

    def close(self) -> None:
        """Release the renderer and the viewer (safe to call twice)."""
        self._renderer.close()

    @property
    def loop(self) -> ClosedLoop:
        """The closed loop: the robot and its controller."""
        return self._sim.loop

    @property
    def robot(self) -> MiniCheetah:
        """The simulated robot (the closed loop's)."""
        return self.loop.robot

    @property
    def controller(self) -> LocomotionController:
        """The locomotion controller (the closed loop's)."""
        return self.loop.controller

    @property
    def profile(self) -> CommandProfile | None:
        """The episode's command profile (None before the first reset)."""
        return self._sim.profile

    @property
    def weight_n(self) -> float:
        """The robot's weight m g, N (for the cost of transport)."""
        return self._mass_g

    @property
    def current_phase(self) -> float:
        """Phase of the current gait's clock, in [0, 1)."""
        return self.controller.scheduler.phase

    def set_frame_callback(self, callback: Callable[[Any], None] | None) -> None:
        """Call ``callback(env)`` every 1 / ``render.fps`` simulated s while simulating (None: stop)."""
        self._frame_callback = callback
        self._hook_frames()

    def command_now(self) -> np.ndarray:
        """(3,) the command now: forward speed m/s, lateral speed m/s, yaw rate rad/s."""
        if self.profile is None:
            return np.zeros(3)
        return self.profile.value_at(self.robot.time)

    def _start_episode(self, seed: int | None, options: dict[str, Any] | None, env_name: str) -> Any:
        """``reset``'s work: refuse any ``options`` (naming them and ``env_name``), seed the env,
        draw a command profile and start the simulator on it; what the simulator accounts up to
        its first stop."""
        if options:
            keys = ", ".join(sorted(map(repr, options)))
            raise ValueError(f"reset options {keys} are not supported: {env_name}.reset takes none")
        super().reset(seed=seed)  # type: ignore[misc]
        rng = self.np_random
        cfg = self.config
        profile = generate_profile(rng, self._bands, cfg.episode, cfg.controller.reference.max_accel_m_s2)
        self._episode_over = False
        return self._sim.start(profile, rng, cfg.init_joint_noise_rad)

    # ---- frames while simulating ------------------------------------------------------------
    def _hook_frames(self) -> None:
        """Have the simulator call :meth:`_on_frame` only if a frame has somewhere to go."""
        wanted = self._frame_callback is not None or self.render_mode == "human"
        self._sim.on_frame = self._on_frame if wanted else None

    def _on_frame(self) -> None:
        if self._frame_callback is not None:
            self._frame_callback(self)
        if self.render_mode == "human":
            self._renderer.human(self.robot)

    # ---- info ------------------------------------------------------------------------------
    def _add_timing(self, info: dict[str, Any], mpc_ms: list[float], start: float) -> None:
        """With ``record_timing``: the interval's median MPC solve time and the step's wall time
        since ``start`` (a ``time.perf_counter()``), ms, into ``info``."""
        if self.config.record_timing:
            info["mpc_ms_median"] = float(np.median(mpc_ms)) if mpc_ms else 0.0
            info["step_wall_ms"] = 1e3 * (time.perf_counter() - start)
