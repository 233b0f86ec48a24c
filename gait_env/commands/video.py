"""``gait-env video``: an MP4 or GIF of one episode under a policy, gait and command written on the frames.

    gait-env video --policy argmin --out trot.mp4 --seed 3
    gait-env video --policy ppo:runs/ppo --env GaitTransitionBlind-v1 --out ppo.gif

Frames are rendered offscreen (headless: OSMesa or EGL, whichever loads, unless ``MUJOCO_GL``
says otherwise; see :mod:`gait_env.sim.headless_gl`) from a camera that follows the trunk, at the
env's ``render.fps`` frames per simulated second. Where nothing can render, the command says
so in one line (exit 2) before it simulates or writes anything.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gait_env.commands.episode_options import add_episode_arguments, check_seed, resolve_episode
from gait_env.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_episode_arguments(parser)
    parser.add_argument("--out", type=Path, required=True, help="output file, .mp4 or .gif")


def run(args: argparse.Namespace) -> int:
    from gait_env.sim.headless_gl import RenderingUnavailable, require_offscreen_rendering
    from gait_env.sim.video_frames import VIDEO_SUFFIXES

    if args.out.suffix.lower() not in VIDEO_SUFFIXES:
        raise UsageError(f"--out must end in .mp4 or .gif, got {args.out}")
    check_seed(args)
    if not args.out.parent.is_dir():
        raise UsageError(f"directory of --out does not exist: {args.out.parent}")
    try:
        require_offscreen_rendering()
    except RenderingUnavailable as exc:
        raise UsageError(str(exc)) from None

    import gymnasium

    from baselines.evaluation.evaluate import make_policy
    from gait_env.sim.video_frames import annotate, write_video

    choice = resolve_episode(args)
    kwargs = {} if choice.config is None else {"config": choice.config}
    env = gymnasium.make(choice.env_id, render_mode="rgb_array", **kwargs)
    policy = make_policy(choice.policy, env)
    base = env.unwrapped
    frames = []

    def record(e) -> None:
        vx, vy, wz = e.command_now()
        scheduler = e.controller.scheduler
        lines = [
            f"t {e.robot.time:5.2f} s   gait {scheduler.gait.name}   phase {scheduler.phase:.2f}",
            f"command vx {vx:+.2f} m/s  vy {vy:+.2f} m/s  yaw {wz:+.2f} rad/s",
            f"speed {e.robot.base_lin_vel_body()[0]:+.2f} m/s   policy {choice.policy.label}",
        ]
        frames.append(annotate(e.render(), lines))

    base.set_frame_callback(record)
    total = 0.0
    try:
        policy.reset(args.seed)
        obs, info = env.reset(seed=args.seed)
        done = False
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            done = terminated or truncated
    finally:
        base.set_frame_callback(None)
        env.close()
    if not frames:
        raise UsageError("the episode produced no frames")
    write_video(frames, args.out, base.config.render.fps)
    ending = f"fell ({info['fall_reason']})" if info["fell"] else "ran to the end"
    print(f"wrote {args.out}: {len(frames)} frames, {info['time_s']:.1f} s, return {total:.1f}, {ending}")
    return 0
