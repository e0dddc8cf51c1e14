"""The ``thermoteach`` command line: thin subcommands that parse, call the core, print, exit.

Each subcommand lives in its own module with ``register(subparsers)``, which adds an argparse
parser whose ``func`` default takes the parsed namespace and returns an exit code. Errors the
user can act on are raised as :class:`CliError` (or any ``ThermoTeachError``) and printed as one
line on stderr with exit code 2; no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from thermoteach_app import __version__
from thermoteach_app.errors import ThermoTeachError

#: Subcommand modules, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "thermoteach_app.cli.simulate",
    "thermoteach_app.cli.record",
    "thermoteach_app.cli.info",
    "thermoteach_app.cli.process",
    "thermoteach_app.cli.train_segmenter",
    "thermoteach_app.cli.robot",
    "thermoteach_app.cli.calibrate",
)


class CliError(ThermoTeachError):
    """A problem with the user's input that the CLI reports as one line and exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="thermoteach",
        description="Teach a robot a path from the heat trace of a finger: simulate, record, "
        "estimate contact points, plan, check and export robot paths.",
    )
    parser.add_argument("--version", action="version", version=f"thermoteach {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code (0 ok, 1 checks failed, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler below, not at exit
        return rc
    except ThermoTeachError as exc:
        print(f"thermoteach {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"thermoteach {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of stdout went away (``| head``): stop quietly, as Unix tools do; stdout
        # goes to /dev/null so that Python's own flush at exit does not raise again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
