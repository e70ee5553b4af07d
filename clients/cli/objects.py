"""``cassia objects``: the objects the knowledge base knows, where each is now, its mass and
size; ``objects show ID``: one object's facts, each quantity with its unit from the ontology.
(An object a recipe moves needs mass, width, depth and height to be simulated and to get Φ
maps: the list shows which lack them.)"""
from __future__ import annotations

import argparse

from clients.client import CassiaClient
from clients.console import OK, add_connection_args, add_id_actions, emit, run_client, table
from clients.units import facts_with_units

SIZE = ("width", "depth", "height")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "objects", help="list objects with where they are, or show one",
        description="Without an action: every object, where it is now, its mass (kg) and its "
                    "width x depth x height (m). 'show ID' prints one object's facts, "
                    "quantities with their units.")
    add_connection_args(parser)
    add_id_actions(parser, (("show", "one object's facts, quantities with their units"),),
                   id_help="the object id, e.g. milk")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if getattr(args, "action", None) == "show":
        return run_client("cassia objects show", args, lambda c: _show(c, args))
    return run_client("cassia objects", args, lambda c: _list(c, args))


def _where(client: CassiaClient) -> dict[str, dict]:
    """Object -> ``{"relation", "surface"}`` now."""
    return {o: p.model_dump(mode="json") for o, p in client.state().objects.items()}


def _words(where: dict | None) -> str:
    return f"{where['relation']} {where['surface']}" if where else "not recorded"


def _list(client: CassiaClient, args: argparse.Namespace) -> int:
    where = _where(client)
    rows = [{**o.model_dump(mode="json"), "where": where.get(o.id)}
            for o in client.objects.list()]

    def size(o: dict) -> str:
        return ("" if any(o.get(k) is None for k in SIZE)
                else " x ".join(str(o[k]) for k in SIZE))
    emit(args, rows, lambda: table(
        ("object", "type", "where", "mass (kg)", "size (m)"),
        [(o["id"], o.get("type"), _words(o["where"]), o.get("mass"), size(o)) for o in rows]))
    return OK


def _show(client: CassiaClient, args: argparse.Namespace) -> int:
    record = client.objects.get(args.id).model_dump(mode="json")
    where = _where(client).get(args.id)

    def human() -> str:
        facts = facts_with_units(client, record, "cassia objects show")
        facts.append(("where", _words(where)))
        return f"object {args.id}\n" + table(("fact", "value"), facts)
    emit(args, {**record, "where": where}, human)
    return OK
