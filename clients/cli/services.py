"""``cassia services``: the services offered now (paper §3: a recipe is offered when each of
its tasks has a capable, available actor); ``services request ID`` requests one — the service
builds the planning problem from the knowledge base and runs the auction — and follows its
execution with a progress bar on stderr, then prints the schedule."""
from __future__ import annotations

import argparse
import sys

from clients.client import CassiaClient, dumps
from clients.console import (FAILED, INTERRUPTED, OK, add_connection_args, emit, follow_execution,
                             identifier, run_client, schedule_table, table, why_ended)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "services", help="list the services offered now, or request one",
        description="Without an action: every recipe, the service it provides, and whether it "
                    "is offered now (else the capabilities no available actor has).")
    add_connection_args(parser)
    parser.add_argument("--environment", help="only actors that are members of this environment")
    actions = parser.add_subparsers(dest="action", metavar="ACTION")
    request = actions.add_parser(
        "request", help="request a service and follow its execution",
        description="Request a service: the service plans it and starts executing it; follow "
                    "the execution with a progress bar on stderr, then print its schedule. "
                    "Ctrl-C stops following, not the robots.")
    request.add_argument("id", type=identifier,
                         help="the service id, e.g. unpack_groceries_service")
    request.add_argument("--method", help="planner method (default: the planner's)")
    add_connection_args(request, nested=True)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if getattr(args, "action", None) == "request":
        return run_client("cassia services request", args, lambda c: _request(c, args))
    return run_client("cassia services", args, lambda c: _list(c, args))


def offered(client: CassiaClient, environment: str | None = None) -> list[dict]:
    """One row per recipe: ``recipe``, ``service`` it realises, ``possible``, ``missing``,
    ``ready`` (a request now would not be refused as busy), ``busy`` actors and objects
    ``in_use`` by running executions."""
    service_of = {rec.id: rec.realizes for rec in client.recipes.list()}
    return [{"recipe": o.recipe, "service": service_of.get(o.recipe), "possible": o.possible,
             "missing": o.missing, "ready": o.ready, "busy": o.busy, "in_use": o.in_use,
             "done": o.done} for o in client.offers(environment)]


def _now(offer: dict) -> str:
    """Why a request now would be refused although the service is offered, if it would."""
    if offer["done"]:
        return "nothing to do"
    held = [*offer["busy"], *offer["in_use"]]
    return f"busy: {', '.join(held)}" if held else ""


def _list(client: CassiaClient, args: argparse.Namespace) -> int:
    rows = offered(client, args.environment)
    emit(args, rows, lambda: table(
        ("service", "recipe", "offered", "missing capabilities", "not now"),
        [(o["service"], o["recipe"], "yes" if o["possible"] else "no", ", ".join(o["missing"]),
          _now(o)) for o in rows]))
    return OK


def _request(client: CassiaClient, args: argparse.Namespace) -> int:
    options = {"method": args.method, "environment": getattr(args, "environment", None)}
    request = client.request_service(args.id, {k: v for k, v in options.items() if v})
    total = len(request.schedule.get("assignments", []))
    try:
        status, events = follow_execution(client, request.execution, total, quiet=args.json)
    except KeyboardInterrupt:  # stops following only: the robots are not stopped by a Ctrl-C
        print(f"cassia services request: stopped following; execution {request.execution} "
              f"goes on (cassia executions cancel {request.execution} stops it)",
              file=sys.stderr)
        return INTERRUPTED
    execution = client.execution(request.execution)
    if args.json:
        print(dumps({"request": request, "execution": execution, "events": events}))
    else:
        print(f"request {request.id}: {request.service} by recipe {request.recipe}; "
              f"execution {execution.id} {status}")
        for actor, why in sorted(request.excluded.items()):
            print(f"  left out: {actor} ({why})")
        for task, why in request.skipped.items():
            print(f"  skipped: task {task} ({why})")
        print(schedule_table(request.schedule.get("assignments", [])))
    if status != "succeeded":
        print(f"cassia services request: the execution ended {status}{why_ended(events)}",
              file=sys.stderr)
        return FAILED
    return OK
