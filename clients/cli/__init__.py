"""The ``cassia`` command line.

Each subcommand lives in its own module of this package and exposes
``register(subparsers) -> None``, which adds its parser and sets ``func`` to a callable
``(args) -> int`` returning the process exit code. Exit codes: 0 success, 1 the work failed,
2 bad input (argparse uses 2 too), 3 the service could not be reached.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from clients.console import INTERRUPTED

# One line per subcommand module; a module is imported only to register its parser.
SUBCOMMANDS: tuple[str, ...] = (
    "plan",
    "serve",
    "demo",
    "services",
    "executions",
    "state",
    "actors",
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
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return INTERRUPTED
    except Exception as exc:  # a bug or an unforeseen fault: one line, never a traceback
        print(f"cassia {args.command}: failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
