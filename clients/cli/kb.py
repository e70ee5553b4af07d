"""``cassia kb``: the knowledge base from the command line.

``cassia kb demo [--data DIR]`` opens (seeding on first open) a store, reasons, says which
reasoner ran and prints a few named-query answers and a state-at-time answer.
``cassia kb query SPARQL [--data DIR] [--timeout S]`` runs one SPARQL query and prints rows.
"""
from __future__ import annotations

import argparse
import sys
from datetime import datetime, timedelta, timezone
from pathlib import Path

from clients.cli.paths import directory_problem


def register(subparsers: argparse._SubParsersAction) -> None:
    from clients.console import positive_float

    parser = subparsers.add_parser(
        "kb", help="knowledge base: demo and SPARQL queries",
        description="The knowledge base without the service: 'demo' seeds, reasons and answers "
                    "a few questions; 'query' runs one SPARQL query on a store (a data "
                    "directory's, or a fresh one in memory).")
    sub = parser.add_subparsers(dest="kb_command", metavar="ACTION", required=True)
    demo = sub.add_parser("demo", help="seed, reason and answer a few questions",
                          description="Open (seeding on first open) a store, reason, say which "
                                      "reasoner ran and answer a few named queries and a "
                                      "state-at-a-time question.")
    demo.add_argument("--data", help="directory of the store file (default: in memory)")
    demo.add_argument("--reasoner", default="auto", choices=("auto", "hermit", "owlrl"))
    demo.set_defaults(func=run_demo)
    query = sub.add_parser("query", help="run one SPARQL query",
                           description="Run one SPARQL query on the store and print its rows "
                                       "(tab-separated), true/false, or a graph as Turtle.")
    query.add_argument("sparql", help="the query text ('-' reads standard input)")
    query.add_argument("--data", help="directory of the store file (default: in memory)")
    query.add_argument("--timeout", type=positive_float, default=10.0,
                       help="seconds (default 10)")
    query.set_defaults(func=run_query)
    parser.set_defaults(func=lambda args: parser.print_help() or 2)


class _BadData(Exception):
    pass


def _store_path(data: str | None) -> str | None:
    from ontology import STORE_FILE  # the service's file too: one store per data directory

    if not data:
        return None
    if why := directory_problem(Path(data)):
        raise _BadData(f"--data {data}: {why}")
    return str(Path(data) / STORE_FILE)


def _open(args: argparse.Namespace, **options):
    """The store of ``--data`` (seeded on first open); :class:`_BadData` if it cannot be."""
    from ontology import KnowledgeBase
    path = _store_path(args.data)
    try:
        return KnowledgeBase.open(path, **options)
    except OSError as exc:  # e.g. a directory that cannot be created
        raise _BadData(f"--data {args.data}: {exc.strerror or exc}") from None


def run_demo(args: argparse.Namespace) -> int:
    from ontology import KnowledgeError, queries, state
    try:
        kb = _open(args, reasoner=args.reasoner)
    except _BadData as exc:
        print(f"cassia kb demo: {exc}", file=sys.stderr)
        return 2
    except KnowledgeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    try:
        # open() reasons after seeding; reason again only when static facts changed since
        used = kb.reasoner_used if kb.reasoner_used and not kb.stale else kb.reason(args.reasoner)
        print(f"reasoner: {used} ({kb.count()} triples, "
              f"{kb.count('http://cassia.dev/graph/inferred')} inferred)")
        print("Manipulation:", ", ".join(queries.actors_with_capability(kb, "Manipulation")))
        print("Transport:", ", ".join(queries.actors_with_capability(kb, "Transport")))
        print("reach the fridge:", ", ".join(queries.actors_reaching(kb, "fridge")))
        print("handle the juice:", ", ".join(queries.actors_handling(kb, "juice")))
        for r in queries.possible_recipes(kb, environment="kitchen-sim2"):
            print(f"recipe {r['recipe']} in kitchen-sim2: "
                  f"{'possible' if r['possible'] else 'missing ' + ', '.join(r['missing'])}")
        before = datetime.now(timezone.utc)
        state.record_event(kb, "milk", "location", "fridge_shelf", relation="on",
                           at=before + timedelta(seconds=1))
        then = state.state(kb, at=before)["objects"]["milk"]
        now = state.state(kb)["objects"]["milk"]
        print(f"milk at {before:%H:%M:%S}: {then['relation']} {then['surface']}; "
              f"now: {now['relation']} {now['surface']}")
        return 0
    except KnowledgeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        kb.close()


def run_query(args: argparse.Namespace) -> int:
    from ontology import KnowledgeError, QueryTimeout, SparqlSyntaxError
    from ontology.sparql import parse_query
    text = sys.stdin.read() if args.sparql == "-" else args.sparql
    try:
        parse_query(text)  # bad input fails fast, before a store is opened or seeded
    except SparqlSyntaxError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        kb = _open(args)
    except _BadData as exc:
        print(f"cassia kb query: {exc}", file=sys.stderr)
        return 2
    try:
        result = kb.query(text, timeout_s=args.timeout)
    except (SparqlSyntaxError, QueryTimeout) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, SparqlSyntaxError) else 1
    except KnowledgeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        kb.close()
    if result.type == "ASK":
        print("true" if result.askAnswer else "false")
    elif result.type == "SELECT":
        print("\t".join(str(v) for v in result.vars))
        for row in result:
            print("\t".join("" if v is None else str(v) for v in row))
    else:
        print(result.graph.serialize(format="turtle"))
    return 0
