"""owlready2's native SPARQL engine as the knowledge base uses it: which queries it answers
exactly like rdflib (:func:`native_safe`), and its raw rows mapped to rdflib terms through the
store's term mapping (:func:`native_rows`), read on the store's own connection."""
from __future__ import annotations

import re

from rdflib import Literal, Variable
from rdflib.plugins.sparql.parserutils import CompValue
from rdflib.query import Result

from .store import QuadStore

# Algebra owlready2's engine answers exactly like rdflib. Anything else (FILTER expressions,
# VALUES, BIND, aggregates, ORDER BY, OPTIONAL, MINUS, GRAPH, literals in patterns) is left to
# rdflib: owlready2 mistypes VALUES literals, fails on some aggregates in SQL, and orders and
# compares typed literals its own way.
_NATIVE_NODES = frozenset({"SelectQuery", "Project", "Distinct", "Reduced", "Slice", "BGP",
                           "Join", "Union"})


def native_safe(algebra) -> bool:
    """Whether a query's algebra only uses nodes that owlready2 evaluates like rdflib."""
    if not isinstance(algebra, CompValue) or algebra.name not in _NATIVE_NODES:
        return False
    if algebra.name == "BGP":
        return all(not isinstance(term, Literal) for triple in algebra.triples for term in triple)
    if algebra.name == "SelectQuery" and dict.get(algebra, "datasetClause"):
        return False
    # dict.get: CompValue.get raises for a missing key
    children = (dict.get(algebra, k) for k in ("p", "p1", "p2"))
    return all(native_safe(child) for child in children if child is not None)


def native_rows(store: QuadStore, prepared, params) -> tuple[list[str], list[tuple]] | None:
    """Run an owlready2 prepared SELECT and map its raw rows (storids, values and datatypes)
    to tuples of rdflib terms with the store's term mapping; None if it has computed columns
    (aggregates, BIND: rdflib keeps their exact datatypes)."""
    types = list(prepared.column_types)
    if not types or any(t not in ("objs", "datas", "quads") for t in types):
        return None
    names = [n.lstrip("?") for n in prepared.column_names]
    raws = []
    # on the store's connection: a concurrent read's own (never owlready2's, which
    # execute_raw would use)
    for n, raw in enumerate(prepared.execute_raw_with_db(params, store.db)):
        if n % 128 == 0:
            store._tick()
        raws.append(raw)
    ids: set[int] = set()  # one lookup for all IRIs instead of one per cell
    for raw in raws:
        i = 0
        while i < len(types):
            if types[i] == "objs":
                ids.add(raw[i])
                i += 1
            else:
                if raw[i + 1] == "o":
                    ids.add(raw[i])
                i += 2
    nodes = store.nodes({x for x in ids if isinstance(x, int)})
    rows = []
    for raw in raws:
        row, i = [], 0
        while i < len(types):
            if types[i] == "objs":
                row.append(None if raw[i] is None else nodes[raw[i]])
                i += 1
            else:
                value, d = raw[i], raw[i + 1]
                row.append(None if value is None else nodes[value] if d == "o"
                           else store.to_literal(value, d))
                i += 2
        rows.append(tuple(row))
    return names, rows


def native_result(store: QuadStore, prepared, params) -> Result | None:
    """:func:`native_rows` as an ``rdflib.query.Result``."""
    got = native_rows(store, prepared, params)
    if got is None:
        return None
    names, rows = got
    variables = [Variable(n) for n in names]
    result = Result("SELECT")
    result.vars = variables
    result.bindings = [{v: x for v, x in zip(variables, row) if x is not None} for row in rows]
    return result


_PARAM = re.compile(r"\?([A-Za-z_][A-Za-z0-9_]*)\b")


def _native_text(text: str, names: list[str]) -> str:
    """The same query for owlready2's engine: bound variables become ``??1``, ``??2``...
    (owlready2's parameter syntax). Only our constant query texts are rewritten."""
    index = {name: i + 1 for i, name in enumerate(names)}
    return _PARAM.sub(lambda m: f"??{index[m.group(1)]}" if m.group(1) in index
                      else m.group(0), text)
