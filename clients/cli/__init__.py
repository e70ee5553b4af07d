"""The ``cassia`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers) -> None``, which adds its parser and sets ``func`` to a callable
``(args) -> int`` returning the process exit code. Exit codes: 0 success, 1 the work failed,
2 bad input (argparse uses 2 too), 3 the service could not be reached.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

# Only light imports here: the subcommands' (numpy, httpx, pydantic, ...) happen in main(),
# where a Ctrl-C is answered like any other.
from clients.exit_codes import FAILED, INTERRUPTED

# One line per subcommand module; a module is imported only to register its parser.
SUBCOMMANDS: tuple[str, ...] = (
    "plan",
    "serve",
    "demo",
    "services",
    "executions",
    "state",
    "actors",
    "objects",
    "sparql",
    "kb",
    "simulate",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cassia",
        description="Capability-aware service scheduling for intelligent assistive environments.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"clients.cli.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    command = "cassia"
    try:
        args = build_parser().parse_args(argv)
        command = f"cassia {args.command}"
        code = int(args.func(args))
        sys.stdout.flush()  # a closed stdout fails here, where it is answered, not at exit
        return code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:  # stdout closed early (``cassia ... | head``): not a failure to report
        _silence_stdout()
        return FAILED
    except Exception as exc:  # a bug or an unforeseen fault: one line, never a traceback
        message = " ".join(f"{type(exc).__name__}: {exc}".split())
        print(f"{command}: failed: {message[:300]}", file=sys.stderr)
        return FAILED


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # no real file descriptor (a test's capture)
        pass


if __name__ == "__main__":
    sys.exit(main())
