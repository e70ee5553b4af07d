"""``cassia actors``: list the actors and their capabilities; ``actors show ID``: one actor's
facts, each quantity with its unit from the ontology; ``actors offline ID`` / ``actors online
ID`` record an availability change (the services offered change at once)."""
from __future__ import annotations

import argparse

from clients.client import CassiaClient
from clients.console import OK, add_connection_args, add_id_actions, emit, run_client, table
from clients.units import facts_with_units


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "actors", help="list actors, show one, or take one offline / online",
        description="Without an action: every actor, its type, capabilities and whether it is "
                    "available now. 'show ID' prints one actor's facts (quantities with their "
                    "units); 'offline ID' / 'online ID' record an availability change; "
                    "the services offered change at once.")
    add_connection_args(parser)
    add_id_actions(parser, (("show", "one actor's facts, quantities with their units"),
                            ("offline", "mark an actor unavailable"),
                            ("online", "mark an actor available again")),
                   id_help="the actor id, e.g. M1")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    action = getattr(args, "action", None)
    if action in ("offline", "online"):
        return run_client(f"cassia actors {action}", args, lambda c: _set(c, args))
    if action == "show":
        return run_client("cassia actors show", args, lambda c: _show(c, args))
    return run_client("cassia actors", args, lambda c: _list(c, args))


def _list(client: CassiaClient, args: argparse.Namespace) -> int:
    actors = client.actors.list()
    available = client.state().actors
    rows = [{**a.model_dump(mode="json"), "available": available.get(a.id)} for a in actors]
    emit(args, rows, lambda: table(
        ("actor", "type", "available", "capabilities"),
        [(a["id"], a["type"], {True: "yes", False: "no"}.get(a["available"], "?"),
          ", ".join(a["capabilities"] or [])) for a in rows]))
    return OK


def _show(client: CassiaClient, args: argparse.Namespace) -> int:
    actor = client.actors.get(args.id).model_dump(mode="json")
    available = client.state().actors.get(args.id)

    def human() -> str:
        facts = facts_with_units(client, actor, "cassia actors show")
        facts.append(("available", {True: "yes", False: "no"}.get(available, "?")))
        return f"actor {args.id}\n" + table(("fact", "value"), facts)
    emit(args, {**actor, "available": available}, human)
    return OK


def _set(client: CassiaClient, args: argparse.Namespace) -> int:
    client.actors.get(args.id)  # a clear 404 for an unknown actor, before any write
    event = client.set_available(args.id, args.action == "online")
    emit(args, event, lambda: f"{args.id} is {args.action} (since {event.time.isoformat()})")
    return OK
