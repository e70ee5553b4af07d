"""``cassia executions``: the executions the service keeps (running and past); ``show ID``
gives one task by task, ``follow ID`` follows a running one with a progress bar until it ends,
``cancel ID`` stops one (its running tasks are recorded as aborted, the pending ones
cancelled) and waits until it has stopped."""
from __future__ import annotations

import argparse
import sys

from clients.client import CassiaClient, dumps
from clients.console import (FAILED, OK, add_connection_args, add_id_actions, emit,
                             follow_execution, run_client, table, why_ended)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "executions", help="list executions, or show, follow or cancel one",
        description="Without an action: every execution the service keeps, running or ended.")
    add_connection_args(parser)
    add_id_actions(parser, (("show", "one execution, task by task"),
                            ("follow", "follow a running execution until it ends"),
                            ("cancel", "stop a running execution and wait until it has stopped")),
                   id_help="the execution id (cassia executions lists them)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    action = getattr(args, "action", None)
    work = {None: _list, "show": _show, "follow": _follow, "cancel": _cancel}[action]
    prog = "cassia executions" + (f" {action}" if action else "")
    return run_client(prog, args, lambda c: work(c, args))


def _done(execution) -> int:
    return sum(1 for t in execution.tasks.values() if t.state not in ("pending", "running"))


def _list(client: CassiaClient, args: argparse.Namespace) -> int:
    rows = client.executions()
    emit(args, rows, lambda: table(
        ("execution", "recipe", "status", "tasks ended"),
        [(e.id, e.recipe, e.status, f"{_done(e)}/{len(e.tasks)}") for e in rows]))
    return OK


def _show(client: CassiaClient, args: argparse.Namespace) -> int:
    execution = client.execution(args.id)
    emit(args, execution, lambda: (
        f"execution {execution.id}: {execution.recipe} {execution.status} "
        f"(request {execution.request})\n" + table(
            ("Task", "Agent", "State", "Planned start(s)", "Planned finish(s)"),
            [(task, "+".join(t.agents or [t.robot]),
              t.state + (f": {t.error}" if t.error else ""),
              f"{t.planned_start:.1f}", f"{t.planned_finish:.1f}")
             for task, t in sorted(execution.tasks.items(),
                                   key=lambda kv: (kv[1].planned_start, kv[0]))])))
    return OK


def _follow(client: CassiaClient, args: argparse.Namespace) -> int:
    execution = client.execution(args.id)  # 404 for an unknown id, before any progress bar
    status, events = follow_execution(client, execution.id, len(execution.tasks),
                                      quiet=args.json)
    return _ended(client, args, execution.id, status, events)


def _cancel(client: CassiaClient, args: argparse.Namespace) -> int:
    client.cancel_execution(args.id)  # 409 when it has already ended
    status, events = follow_execution(client, args.id, quiet=True)
    return _ended(client, args, args.id, status, events, wanted="cancelled")


def _ended(client: CassiaClient, args: argparse.Namespace, execution_id: str, status: str,
           events: list[dict], wanted: str = "succeeded") -> int:
    execution = client.execution(execution_id)
    if args.json:
        print(dumps({"execution": execution, "events": events}))
    else:
        print(f"execution {execution_id}: {status} ({_done(execution)}/{len(execution.tasks)} "
              f"tasks ended){why_ended(events)}")
    if status != wanted:
        print(f"cassia executions {args.action}: the execution ended {status}", file=sys.stderr)
        return FAILED
    return OK
