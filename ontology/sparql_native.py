"""owlready2's native SPARQL engine as the knowledge base uses it: which queries it answers
exactly like rdflib (:func:`native_safe`), and its raw rows mapped to rdflib terms through the
store's term mapping (:func:`native_rows`), read on the store's own connection."""
from __future__ import annotations

import re

from rdflib import BNode, Literal, URIRef, Variable
from rdflib.paths import (AlternativePath, InvPath, MulPath, OneOrMore, Path,
                          SequencePath)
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
        return all(_native_triple(*triple) for triple in algebra.triples)
    if algebra.name == "SelectQuery" and dict.get(algebra, "datasetClause"):
        return False
    if algebra.name == "Union" and _vars(algebra.p1) != _vars(algebra.p2):
        # owlready2 gets a union whose branches bind different variables wrong: joined, as
        # if each branch bound them all (a solution without ?s must join every ?s); or
        # projected, it dropped a branch or counted a path's solutions once
        return False
    # dict.get: CompValue.get raises for a missing key
    children = (dict.get(algebra, k) for k in ("p", "p1", "p2"))
    return all(native_safe(child) for child in children if child is not None)


def _native_triple(s, p, o) -> bool:
    """A pattern of constants only (``c:Robot c:hasNextStep* d:milk``) owlready2 takes as
    true whether it holds or not; for a ``*`` / ``?`` path between two variables its SQL
    walks the wrong way (``?b a/rdfs:subClassOf* ?c`` only reached classes used as types)."""
    free = [isinstance(t, (Variable, BNode)) for t in (s, p, o)]
    if any(isinstance(t, Literal) for t in (s, p, o)) or not any(free):
        return False
    if _repeats(p) and free[0] and free[2]:
        return False
    return _native_path(p)


def _repeats(path) -> bool:
    if isinstance(path, MulPath):
        return True
    if isinstance(path, InvPath):
        return _repeats(path.arg)
    return isinstance(path, (SequencePath, AlternativePath)) and any(map(_repeats, path.args))


def _native_path(path) -> bool:
    """Whether owlready2 evaluates a predicate (an IRI, a variable, a property path) exactly.
    Not ``p+``: its SQL counts the steps, so on a cycle (``rdfs:subClassOf`` between
    equivalent classes) it never ends; and an inverse only of a single IRI (``^(p+)`` missed
    the longer paths)."""
    if not isinstance(path, Path):
        return True
    if isinstance(path, InvPath):
        return isinstance(path.arg, URIRef)
    if isinstance(path, SequencePath):
        return all(_native_path(step) for step in path.args)
    if isinstance(path, AlternativePath):
        return all(isinstance(a, URIRef) or isinstance(a, InvPath) and isinstance(a.arg, URIRef)
                   for a in path.args)
    if isinstance(path, MulPath):
        inner = path.path.args if isinstance(path.path, AlternativePath) else [path.path]
        return path.mod != OneOrMore and all(isinstance(a, URIRef) for a in inner)
    return False  # negated property sets


def _vars(algebra) -> set:
    """The variables a BGP / Join / Union pattern can bind."""
    return set(dict.get(algebra, "_vars") or ())


def _predicates(algebra) -> set[URIRef] | None:
    """The IRIs in predicate position of a native-safe pattern, paths included; None when a
    predicate is a variable."""
    if not isinstance(algebra, CompValue):
        return set()
    if algebra.name == "BGP":
        found: set[URIRef] = set()
        for _, p, _ in algebra.triples:
            if isinstance(p, Variable):
                return None
            found |= _path_iris(p)
        return found
    found = set()
    for k in ("p", "p1", "p2"):
        got = _predicates(dict.get(algebra, k))
        if got is None:
            return None
        found |= got
    return found


def _path_iris(path) -> set[URIRef]:
    if isinstance(path, URIRef):
        return {path}
    if isinstance(path, (InvPath, MulPath)):
        return _path_iris(path.arg if isinstance(path, InvPath) else path.path)
    return set().union(*(_path_iris(a) for a in path.args))


def _distinct(algebra) -> bool:
    while isinstance(algebra, CompValue) and algebra.name in ("SelectQuery", "Slice"):
        algebra = algebra.p
    return isinstance(algebra, CompValue) and algebra.name == "Distinct"


def native_exact(store: QuadStore, algebra) -> bool:
    """Whether owlready2's answer to a native-safe query is SPARQL's for the store as it is.

    owlready2 matches a pattern against each quad, so a triple stored in two graphs (in
    ``instances`` and in ``state``) makes two solutions; in the union default graph (an RDF
    merge) it is one triple. Exact when the query is DISTINCT or no triple with a predicate
    the query names is in more than one graph (a scan of those predicates' quads). With a
    variable predicate, only when DISTINCT: the check would scan every quad, and rdflib
    answers such a pattern through the store's indexes anyway."""
    if _distinct(algebra):
        return True
    predicates = _predicates(algebra)
    if predicates is None:
        return False
    ids = [i for i in (store.storid(str(p)) for p in predicates) if i is not None]
    if not ids:
        return True
    where = "a.p IN (%s) AND " % ",".join("?" * len(ids))
    for table, same in (("objs", ""), ("datas", " AND b.d IS a.d")):
        row = store.execute(f"SELECT 1 FROM {table} a WHERE {where}EXISTS (SELECT 1 FROM "
                            f"{table} b WHERE b.o=a.o AND b.p=a.p AND b.s=a.s{same} AND "
                            f"b.c<>a.c) LIMIT 1", ids).fetchone()
        if row is not None:
            return False
    return True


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
