"""``gait-env trace``: one env episode under a policy, sampled every leg tick, and its last seconds plotted.

    gait-env trace --policy argmin --seed 10026 --out runs/trace_10026
    gait-env trace --policy random --seed 3 --window 4 --out runs/trace_random_3

Writes ``DIR/trace.json`` (the samples of the last ``--window`` simulated seconds: attitude,
planned and measured contacts, the MPC's foot forces and their share of the friction pyramid,
the joint torques' share of their limits, speed and command; every decision of the episode)
and ``DIR/trace.png`` (:mod:`gait_env.plots.trace_plot`), and prints how the episode ended. What a
fall looks like from the inside: which foot was planned down but not touching, which joint
saturated, how the attitude left its reference. Every input is checked before the directory is
created; both files are written atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from gait_env.commands.episode_options import add_episode_arguments, check_seed, resolve_episode
from gait_env.commands.options import finite_float
from gait_env.errors import UsageError
from gait_env.io import write_json

DEFAULT_WINDOW_S = 2.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    add_episode_arguments(parser)
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--window",
        type=finite_float,
        default=DEFAULT_WINDOW_S,
        metavar="S",
        help=f"simulated seconds before the episode's end to write and plot (default {DEFAULT_WINDOW_S:g})",
    )


def run(args: argparse.Namespace) -> int:
    check_seed(args)
    if args.window <= 0.0:
        raise UsageError(f"--window must be positive, got {args.window:g}")
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out exists and is not a directory: {args.out}")

    import gymnasium

    from baselines.evaluation.evaluate import make_policy
    from gait_env.envs.env_config import EnvConfig
    from gait_env.plots.trace_plot import plot_trace
    from gait_env.studies.episode_trace import TRACE_FPS, record_episode

    choice = resolve_episode(args)
    config = EnvConfig() if choice.config is None else choice.config
    # Frames at every leg tick: the trace's samples (the simulation is the same at any rate).
    config = dataclasses.replace(config, render=dataclasses.replace(config.render, fps=TRACE_FPS))
    env = gymnasium.make(choice.env_id, config=config)
    try:
        policy = make_policy(choice.policy, env)
        trace = record_episode(env, policy, args.seed)
    finally:
        env.close()
    end_s = float(trace.time_s[-1])
    shown = trace.window(end_s - args.window, end_s)
    ending = (
        f"fell ({trace.fall_reason}) at {end_s:.2f} s" if trace.fell else f"ran to the end, {end_s:.2f} s"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    data = {
        "env_id": choice.env_id,
        "policy": choice.policy.label,
        "seed": args.seed,
        "window_s": args.window,
    }
    data.update(shown.to_json(), decisions=[vars(d) for d in trace.decisions])
    write_json(data, args.out / "trace.json")
    title = f"{choice.env_id}, {choice.policy.label}, seed {args.seed}: {ending}"
    plot_trace(shown, args.out / "trace.png", title=title)
    print(f"{title}; {len(trace.decisions)} decisions")
    for d in trace.decisions:
        print(f"  {d.time_s:6.2f} s  {d.current_gait} to {d.target_gait} at phase {d.phase:.1f}")
    print(f"wrote {args.out / 'trace.json'} and {args.out / 'trace.png'}")
    return 0
