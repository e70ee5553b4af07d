"""What the client subcommands of the ``cassia`` CLI share: the connection options, turning a
:class:`~clients.client.CassiaError` into one line on stderr and an exit code, plain tables,
and following an execution's event stream with a progress bar.

Exit codes (see ``clients.cli``): 0 ok, 1 the work failed, 2 bad input, 3 unreachable.
"""
from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from clients.client import CassiaClient, CassiaError, dumps
from clients.exit_codes import BAD_INPUT, FAILED, INTERRUPTED, OK, UNREACHABLE  # noqa: F401


def positive_float(text: str) -> float:
    """An argparse ``type``: a finite number > 0 (a bad one is a usage error, exit 2)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0 < value < math.inf:  # also refuses nan
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def identifier(text: str) -> str:
    """An argparse ``type`` for an id: not empty (an empty one would name the collection)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an id must not be empty")
    return text


def port_number(text: str) -> int:
    """An argparse ``type``: a TCP port, 0 (any free one) to 65535."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be 0..65535, got {value}")
    return value


def add_connection_args(parser: argparse.ArgumentParser, *, nested: bool = False) -> None:
    """``--url``, ``--token``, ``--data``, ``--timeout`` and ``--json`` on a client subcommand.

    ``nested``: for an action's parser under a subcommand that has them already; its defaults
    are suppressed so that options given before the action are not overwritten (argparse
    applies a subparser's defaults over its parent's values).
    """
    unset: dict = {"default": argparse.SUPPRESS} if nested else {}
    group = parser.add_argument_group("connection")
    group.add_argument("--url", help="service URL (default: CASSIA_URL or http://127.0.0.1:8000)",
                       **unset)
    group.add_argument("--token", help="bearer token for writes (default: CASSIA_API_TOKEN, "
                                       "else DATA_DIR/api-token)", **unset)
    group.add_argument("--data", metavar="DIR", **unset,
                       help="where the api-token file is (default: CASSIA_DATA_DIR or ./data)")
    group.add_argument("--timeout", type=positive_float, help="seconds (default 30)",
                       **(unset or {"default": 30.0}))
    parser.add_argument("--json", action="store_true", help="machine-readable JSON on stdout",
                        **unset)


def connect(args: argparse.Namespace) -> CassiaClient:
    return CassiaClient(args.url, token=args.token, data_dir=args.data, timeout=args.timeout)


def exit_code(error: CassiaError) -> int:
    if error.unreachable:
        return UNREACHABLE
    if error.status is not None and 400 <= error.status < 500 and error.status != 409:
        return BAD_INPUT
    return FAILED


def report(prog: str, error: CassiaError) -> int:
    """One line (plus one per named field) on stderr; the exit code for ``error``."""
    # One line even when something else answered (an HTML error page from another server).
    message = " ".join(str(error).split())
    print(f"{prog}: {message[:240]}{'...' if len(message) > 240 else ''}", file=sys.stderr)
    for item in error.errors:
        loc = ".".join(str(part) for part in item.get("loc", []))
        print(f"  {loc}: {item.get('msg', '')}", file=sys.stderr)
    if error.status == 401:
        print("  give the token: --token, CASSIA_API_TOKEN, or --data DIR holding the service's "
              "api-token file", file=sys.stderr)
    return exit_code(error)


def add_id_actions(parser: argparse.ArgumentParser, actions: Sequence[tuple[str, str]],
                   id_help: str) -> None:
    """Actions ``NAME ID`` (``args.action``, ``args.id``) under a client subcommand, each
    taking the connection options too; ``actions`` are ``(name, help)`` pairs."""
    sub = parser.add_subparsers(dest="action", metavar="ACTION")
    for name, text in actions:
        action = sub.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".")
        action.add_argument("id", type=identifier, help=id_help)
        add_connection_args(action, nested=True)


def run_client(prog: str, args: argparse.Namespace,
               work: Callable[[CassiaClient], int]) -> int:
    """Run ``work`` with a connected client, mapping :class:`CassiaError` to exit codes."""
    try:
        client = connect(args)
    except ValueError as exc:  # a --url (or CASSIA_URL) no request can go to
        print(f"{prog}: --url (or CASSIA_URL): {exc}", file=sys.stderr)
        return BAD_INPUT
    try:
        with client:
            return work(client)
    except CassiaError as error:
        return report(prog, error)


def emit(args: argparse.Namespace, value: Any, human: Callable[[], str]) -> None:
    """Print ``value`` as JSON with ``--json``, else the text ``human()`` makes."""
    print(dumps(value) if args.json else human())


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A plain aligned text table."""
    cells = [[("" if v is None else str(v)) for v in row] for row in rows]
    widths = [max([len(h)] + [len(row[i]) for row in cells]) for i, h in enumerate(headers)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(headers, widths)).rstrip(),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    return "\n".join(lines)


def follow_execution(client: CassiaClient, execution_id: str, total: int | None = None, *,
                     quiet: bool = False) -> tuple[str, list[dict[str, Any]]]:
    """Follow an execution's event stream with a progress bar on stderr (finished tasks of
    ``total``) until ``execution_finished``. Returns the final status and every event's data,
    in order; a stream that ends without ``execution_finished`` reports the execution's
    status as the service then gives it."""
    from tqdm import tqdm

    events: list[dict[str, Any]] = []
    with tqdm(total=total, desc="executing", unit="task", file=sys.stderr,
              disable=quiet) as bar:
        for event in client.execution_events(execution_id):
            data = event.json()
            events.append(data)
            if event.event == "task_finished":
                bar.update(1)
                bar.set_postfix_str(f"task {data.get('task')} by {data.get('robot')}: "
                                    f"{data.get('outcome')}")
            elif event.event == "execution_finished":
                return str(data.get("status")), events
    return client.execution(execution_id).status, events


def why_ended(events: list[dict[str, Any]]) -> str:
    """``": <why>"`` when the last event ended the execution with a reason the service gave
    (the kitchen cannot run it, its recipe was deleted meanwhile), else ``""``."""
    last = events[-1] if events else {}
    return f": {last['detail']}" if last.get("type") == "execution_finished" \
        and last.get("detail") else ""


def schedule_table(assignments: list[dict[str, Any]]) -> str:
    """A schedule as the paper's Table 4: tasks by start time, start, finish, agent (a task
    split by a handover lists its agents as ``A+B``); the makespan on the last line."""
    by_task: dict[str, list[dict[str, Any]]] = {}
    for a in assignments:
        by_task.setdefault(str(a["task"]), []).append(a)
    rows = []
    for task, segs in by_task.items():
        segs.sort(key=lambda s: s["start"])
        rows.append((segs[0]["start"], task, segs[-1]["finish"],
                     "+".join(dict.fromkeys(s["robot"] for s in segs))))
    rows.sort(key=lambda row: (row[0], int(row[1]) if row[1].isdigit() else 0, row[1]))
    makespan = max((row[2] for row in rows), default=0.0)
    return (table(("Task", "Start time(s)", "Finish time(s)", "Agent"),
                  [(t, f"{s:.1f}", f"{f:.1f}", agent) for s, t, f, agent in rows])
            + f"\nmakespan {makespan:.1f} s")
