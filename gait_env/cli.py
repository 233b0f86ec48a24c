"""The ``gait-env`` command line: one subcommand per module of :mod:`gait_env.commands`.

Each command module defines ``add_arguments(parser)`` and ``run(args) -> int``; its
one-line help is here in :data:`COMMANDS`. Modules are imported only when their command runs, so that
``gait-env run`` never pays for importing torch.

Bad input (an unknown gait, a negative duration, a number that is NaN or infinite, a bad
config file) ends with one line ``gait-env: error: ...`` on stderr and exit status 2, before
anything is written; argparse's own errors (a missing option, a bad number) end the same way.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from gait_env.errors import ConfigError, UsageError

COMMANDS: dict[str, str] = {
    "run": "Run one gait at a commanded velocity in MuJoCo; write summary.json and tracking.png.",
    "survey": "Run the acceptance cases of every gait and transition (20 s each); print the tables.",
    "envelope": "Run every gait over its grid of commands from perturbed starts; write JSON and heat maps.",
    "cot": "Cost of transport of every gait against speed (mechanical, electrical); write JSON and a figure.",
    "bench": "Benchmark the MPC, the solvers and the closed loop; print a table and write JSON.",
    "transition": "Run a gait transition at a chosen candidate phase; write transition.json and plots.",
    "switches": "Run every switch the env can ask for at every candidate phase; write the switch table.",
    "figures": "Reproduce the paper's figures from closed-loop runs; write PNGs, JSON and REPORT.md.",
    "train": "Train a PPO or DQN agent on a GaitTransition or GaitChoice env with stable-baselines3.",
    "evaluate": "Evaluate selectors and trained agents on the same seeded episodes.",
    "collect": "Record every candidate's realized and predicted cost at each decision (cost model data).",
    "fit-costmodel": "Fit the learned cost model (learned eq. 16) on collected decisions.",
    "curves": "Plot training runs' learning curves (validation return) against argmin and the oracle.",
    "ship": "Copy a trained selector into models/NAME with its card (results, budget, machine, commit).",
    "compare": "Compare policies with argmin (or --reference): bootstrap CIs, paired differences; a figure.",
    "gaitmap": "Map the gait each selector runs against commanded speed, from a GaitChoice evaluation.",
    "video": "Record a video of one episode under a policy.",
    "trace": "Record one episode under a policy every leg tick; plot how it ended (a fall from the inside).",
}


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's one-line errors: ``gait-env: error: ...`` and exit status 2."""

    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix("gait-env").strip()
        if command:
            message = f"{command}: {message} (see gait-env {command} --help)"
        self.exit(2, f"gait-env: error: {message}\n")


def _module(name: str):
    return importlib.import_module(f"gait_env.commands.{name.replace('-', '_')}")


def build_parser(commands: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser; ``commands`` limits which subcommands get their arguments."""
    parser = _Parser(prog="gait-env", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, help_text in COMMANDS.items():
        command_parser = sub.add_parser(name, help=help_text, description=help_text)
        if commands is None or name in commands:
            _module(name).add_arguments(command_parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gait-env`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    chosen = [a for a in argv if a in COMMANDS][:1]
    parser = build_parser(chosen or [])
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0), or a one-line error (2)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(_module(args.command).run(args) or 0)
    except (ConfigError, UsageError) as exc:
        print(f"gait-env: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gait-env: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
