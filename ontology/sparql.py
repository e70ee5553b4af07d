"""SPARQL 1.1 Query and Update over the quadstore: owlready2's native engine where it can,
rdflib's engine otherwise.

owlready2 compiles a SELECT to one SQL statement (fast) but lacks ASK, CONSTRUCT, DESCRIBE,
INSERT DATA, DELETE DATA, MINUS and others (owlready2 docs, "SPARQL" chapter); rdflib's engine
covers all of SPARQL 1.1 and runs here over :class:`ontology.store.QuadStore`. Both paths return
an ``rdflib.query.Result`` built from the same term mapping, so answers are identical.

Time limits: rdflib's path checks a deadline inside every triple scan; the native path aborts
its SQL statement through ``sqlite3.Connection.set_progress_handler`` (Python docs, sqlite3),
on the connection of that read only (:mod:`ontology.readers`).
"""
from __future__ import annotations

import re
import sqlite3
import threading
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from functools import lru_cache

from pyparsing import ParseException
from rdflib import URIRef
from rdflib.graph import Dataset
import rdflib.plugins.sparql as rdflib_sparql
from rdflib.plugins.sparql import parser as sparql_parser
from rdflib.plugins.sparql.algebra import translateQuery, translateUpdate
from rdflib.plugins.sparql.evaluate import evalQuery
from rdflib.plugins.sparql.parserutils import CompValue
from rdflib.plugins.sparql.processor import SPARQLResult
from rdflib.plugins.sparql.sparql import Prologue, Query, Update
from rdflib.plugins.sparql.update import evalUpdate
from rdflib.query import Result

from . import sparql_algebra  # noqa: F401  (rdflib fixes: FILTER(false), empty VALUES, CONSTRUCT)
from .errors import KnowledgeError, SparqlSyntaxError, UpdateTooLarge
from .readers import check_timeout, deadline_guard  # noqa: F401  (part of this module's API)
from .sparql_data import DataSyntaxError, DataTermError, parse_data_update
from .sparql_native import _native_text, native_exact, native_result, native_rows, native_safe
from .store import QuadStore
from .vocab import BASE_IRI, GRAPHS

# FROM and USING name graphs of this store: rdflib must never fetch them from the web. With
# this off, rdflib's USING copies the named graph of the dataset into the WHERE's default graph.
rdflib_sparql.SPARQL_LOAD_GRAPHS = False
# pyparsing expands every tab in the text to spaces before parsing unless told to keep them:
# a literal with a raw tab ("a<TAB>b", valid SPARQL) was read as "a" + 7 spaces + "b", so a
# query or DELETE never matched the "a<TAB>b" that INSERT DATA (the fast parser) had stored.
sparql_parser.Query.parse_with_tabs()
sparql_parser.UpdateUnit.parse_with_tabs()

# rdflib's pyparsing grammar is not thread-safe (concurrent parses fail with
# "Param.postParse2() missing ... tokenList"): parse one query at a time per process.
PARSE_LOCK = threading.Lock()


@lru_cache(maxsize=512)
def parse_query(text: str) -> Query:
    """Parse and translate a SPARQL query; a syntax error raises :class:`SparqlSyntaxError`.
    Cached by text: parsing costs milliseconds, far more than most evaluations here."""
    try:
        with PARSE_LOCK:
            return translateQuery(sparql_parser.parseQuery(text), base=BASE_IRI)
    except ParseException as exc:
        if _looks_like_update(text):
            raise SparqlSyntaxError("this is a SPARQL update; use update(), not query()",
                                    term="sparql") from exc
        raise SparqlSyntaxError(f"SPARQL syntax error at line {exc.lineno}, column {exc.col}: "
                                f"{exc.msg}", term=_near(text, exc.loc)) from exc
    except Exception as exc:  # rdflib raises plain Exceptions for unknown prefixes etc.
        raise SparqlSyntaxError(f"bad SPARQL query: {exc}", term=_term_of(exc)) from exc


# Data-only updates (INSERT DATA / DELETE DATA) up to this size report a syntax error with
# rdflib's own message (its parser is still quick there); longer ones with the fast parser's.
FAST_ERRORS_FROM_CHARS = 32 * 1024


def parse_update(text: str, *, slow_max_chars: int | None = None) -> Update:
    """Parse and translate a SPARQL update; a syntax error raises :class:`SparqlSyntaxError`.

    INSERT DATA / DELETE DATA requests go through :func:`ontology.sparql_data.
    parse_data_update` (linear, no parse lock; the same ``Update`` as rdflib's), everything
    else through rdflib's parser. With ``slow_max_chars``, an update longer than that which
    the fast parser does not take raises :class:`UpdateTooLarge` instead of being parsed."""
    try:
        fast = parse_data_update(text)
    except DataSyntaxError as exc:
        if len(text) > FAST_ERRORS_FROM_CHARS:
            raise SparqlSyntaxError(f"SPARQL update syntax error at line {exc.lineno}, column "
                                    f"{exc.col}: {exc.msg}", term=_near(exc.text, exc.loc)) \
                from exc
        fast = None  # small: rdflib's parser finds the error and words it
    except DataTermError as exc:
        if len(text) > FAST_ERRORS_FROM_CHARS:
            raise SparqlSyntaxError(f"bad SPARQL update: {exc}", term=_term_of(exc)) from exc
        fast = None
    if fast is not None:
        return fast
    if slow_max_chars is not None and len(text) > slow_max_chars:
        raise UpdateTooLarge(f"the update has {len(text)} characters; at most {slow_max_chars} "
                             "are parsed unless it is only INSERT DATA / DELETE DATA",
                             term="update")
    return parse_update_slow(text)


def parse_update_slow(text: str) -> Update:
    """:func:`parse_update` by rdflib's parser only (the reference for the fast path)."""
    try:
        with PARSE_LOCK:
            translated = translateUpdate(sparql_parser.parseUpdate(text), base=BASE_IRI)
    except ParseException as exc:
        raise SparqlSyntaxError(f"SPARQL update syntax error at line {exc.lineno}, column "
                                f"{exc.col}: {exc.msg}", term=_near(text, exc.loc)) from exc
    except Exception as exc:
        raise SparqlSyntaxError(f"bad SPARQL update: {exc}", term=_term_of(exc)) from exc
    # An empty request (only whitespace or comments) is a valid update that does nothing;
    # rdflib answers it with a bare list instead of an Update.
    return translated if isinstance(translated, Update) else Update(Prologue(), [])


def _names(x):
    if isinstance(x, CompValue):
        yield x.name
        for v in x.values():
            yield from _names(v)
    elif isinstance(x, (list, tuple)):
        for v in x:
            yield from _names(v)


def split_dataset(query: Query) -> tuple[list[str] | None, list[str] | None, Query]:
    """The query's ``FROM`` / ``FROM NAMED`` graphs and the query without them.

    rdflib would *fetch* those IRIs from the web; here they select graphs of the store (as
    the protocol's default-graph-uri / named-graph-uri do). ``SERVICE`` (a remote call) is
    refused. ``(None, None, query)`` when the query names no graphs."""
    if "ServiceGraphPattern" in set(_names(query.algebra)):
        raise KnowledgeError("SERVICE (federated query) is not supported", term="SERVICE")
    # CompValue.get() answers a missing key with the key itself: test membership instead
    clauses = query.algebra["datasetClause"] if "datasetClause" in query.algebra else None
    if not clauses:
        return None, None, query
    default = [str(d["default"]) for d in clauses if "default" in d]
    named = [str(d["named"]) for d in clauses if "named" in d]
    algebra = CompValue(query.algebra.name,
                        **{k: v for k, v in query.algebra.items() if k != "datasetClause"})
    return default, named, Query(query.prologue, algebra)


def check_update(update: Update, using_graph_uris: Sequence[str] = ()) -> None:
    """Refuse update operations that would read from the web (``LOAD``) or that rdflib cannot
    scope here (``USING NAMED``); apply the protocol's ``using-graph-uri`` as ``USING``
    clauses of every ``DELETE/INSERT ... WHERE`` (SPARQL 1.1 Protocol §2.2.3)."""
    update.algebra[:] = [op for op in update.algebra if _graphs_known(op)]
    for op in update.algebra:
        if op.name == "Load":
            raise KnowledgeError("LOAD is not supported: insert the triples instead",
                                 term="LOAD")
        if op.name == "Create" and not dict.get(op, "silent"):
            # rdflib raises a bare Exception for it; the store's graphs are fixed anyway. For
            # one of them the reason is that it exists (Update §3.2.1: a failure unless
            # SILENT); rdflib's Dataset.graph() over SPARQLUpdateStore sends just that.
            if str(op.graphiri) in GRAPHS:
                raise KnowledgeError(f"CREATE GRAPH: <{op.graphiri}> already exists (CREATE "
                                     "SILENT GRAPH succeeds doing nothing)", term="CREATE")
            raise KnowledgeError(f"CREATE GRAPH is not supported: the knowledge base has a "
                                 f"fixed set of graphs; <{op.graphiri}> cannot be created",
                                 term="CREATE")
        if op.name == "Modify" and using_graph_uris:
            op["using"] = [CompValue("UsingClause", default=URIRef(u)) for u in using_graph_uris]
        using = dict.get(op, "using") or []
        if any("named" in clause for clause in using):
            raise KnowledgeError("USING NAMED is not supported: use GRAPH in the WHERE clause",
                                 term="USING NAMED")


def _graphs_known(op: CompValue) -> bool:
    """Whether a graph management operation (CLEAR, DROP, ADD, MOVE, COPY) names only graphs of
    the store; False (skip it) when one is unknown and the operation is SILENT, else
    KnowledgeError. The store has a fixed set of graphs, so an unknown one does not exist: a
    COPY from a mistyped IRI used to clear its destination and copy nothing into it."""
    if op.name in ("Clear", "Drop"):
        named = [op.graphiri]
    elif op.name in ("Add", "Move", "Copy"):
        named = list(op.graph)
    else:
        return True
    unknown = [str(g) for g in named if isinstance(g, URIRef) and str(g) not in GRAPHS]
    if unknown and not dict.get(op, "silent"):
        raise KnowledgeError(f"{op.name.upper()}: unknown graph <{unknown[0]}>; the graphs are "
                             f"{', '.join(GRAPHS)}", term=unknown[0])
    return not unknown


# Update operations that read nothing from the store (no WHERE to match).
_WRITE_ONLY_OPERATIONS = frozenset({"InsertData", "DeleteData", "Clear", "Drop", "Create"})


def reads_store(update: Update) -> bool:
    """Whether an update reads the store (a WHERE, or ADD/MOVE/COPY of a graph)."""
    return any(op.name not in _WRITE_ONLY_OPERATIONS for op in update.algebra)


def _looks_like_update(text: str) -> bool:
    words = {w.upper() for w in text.replace("{", " ").split()}
    return bool(words & {"INSERT", "DELETE", "LOAD", "CLEAR", "DROP", "CREATE"}) and not (
        words & {"SELECT", "ASK", "CONSTRUCT", "DESCRIBE"})


def _near(text: str, loc: int) -> str:
    return text[loc:loc + 20].split("\n")[0] or text[max(0, loc - 20):loc]


def _term_of(exc: Exception) -> str | None:
    """The prefix named by rdflib's "Unknown namespace prefix : foo" message, if any."""
    msg = str(exc)
    return msg.split("prefix", 1)[1].strip(" :'\"") if "prefix" in msg else None


def run_query(store: QuadStore, query: Query, *, init_bindings: Mapping | None = None,
              native_world=None, text: str | None = None) -> Result:
    """Evaluate ``query`` over ``store``; try owlready2's engine first when ``native_world`` is
    given (only for SELECT without bindings). The result is fully materialized, so the time
    limit covers all of the work."""
    if native_world is not None and text is not None and not init_bindings \
            and native_safe(query.algebra):
        result = _native_select(store, native_world, text)
        if result is not None:
            return result
    dataset = Dataset(store=store, default_union=True)
    with _evaluation_errors("query"):
        result = SPARQLResult(evalQuery(dataset, query, dict(init_bindings or {})))
        if result.type == "SELECT":
            result.bindings  # noqa: B018 - materialize inside the deadline
        elif result.type in ("CONSTRUCT", "DESCRIBE"):
            len(result.graph)
    return result


# What rdflib's evaluator lets escape for bad input instead of a SPARQL error: an invalid
# REGEX pattern (re.error), a cast of an ill-typed literal in an expression (ValueError),
# arithmetic on huge numbers (OverflowError).
_EVALUATION_ERRORS = (ValueError, TypeError, ArithmeticError, re.error, RecursionError)


@contextmanager
def _evaluation_errors(kind: str) -> Iterator[None]:
    try:
        yield
    except KnowledgeError:
        raise
    except _EVALUATION_ERRORS as exc:
        raise KnowledgeError(f"the {kind} failed to evaluate: {type(exc).__name__}: {exc}",
                             term=kind) from exc
    except Exception as exc:
        # rdflib's evaluator raises a plain Exception for what it cannot evaluate (a GROUP BY
        # on an expression: "Cannot eval thing: None"); that is the query's problem. A
        # subclass (AttributeError, KeyError...) would be a bug, and stays one.
        if type(exc) is not Exception:
            raise
        raise KnowledgeError(f"the {kind} cannot be evaluated: {exc}", term=kind) from exc


class _UpdateDataset(Dataset):
    """rdflib's update code does ``graph += triples`` on the default graph; with a union
    dataset that lands in ``Dataset.__iadd__``, which expects quads. Triples go to the
    store's default write graph here."""

    def __iadd__(self, other):
        self.store.addN((*t[:3], self.default_context) if len(t) == 3 else t for t in other)
        return self


def run_update(store: QuadStore, update: Update,
               init_bindings: Mapping | None = None) -> None:
    with _evaluation_errors("update"):
        evalUpdate(_UpdateDataset(store=store, default_union=True), update,
                   dict(init_bindings or {}))


def _native_select(store: QuadStore, world, text: str) -> Result | None:
    """owlready2's SQL translation of a SELECT, or None when it cannot handle the query (or
    its answer would count a triple stored in two graphs twice)."""
    prepared = prepare_native(world, text)
    if prepared is None:
        return None
    algebra = parse_query(text).algebra  # cached by text: the algebra run_query was given
    # owlready2's ``SELECT *`` over a UNION keeps only some of the variables as columns
    columns = {n.lstrip("?") if isinstance(n, str) else n for n in prepared.column_names}
    if columns != {str(v) for v in algebra["PV"]} \
            or not native_exact(store, algebra):
        return None
    try:
        return native_result(store, prepared, ())
    except sqlite3.OperationalError as exc:
        if "interrupt" in str(exc):
            raise  # the deadline guard turns this into QueryTimeout
        return None  # owlready2 produced SQL SQLite refuses: rdflib answers instead


def prepare_native(world, text: str):
    """owlready2's prepared query for ``text``, or None when it cannot compile it (a feature
    it lacks, an entity it does not know). Under the parse lock: the translation shares
    owlready2's caches and looks terms up through its one connection (no write runs beside
    a read, and only one read at a time gets here)."""
    try:
        with PARSE_LOCK:
            return world.prepare_sparql(text)
    except Exception:
        return None


def select(kb, text: str, **bindings) -> list[tuple]:
    """Rows (tuples of rdflib terms) of a named query, run under the read lock.

    owlready2's compiled SQL when it can (fast: one statement, recursive CTE for ``*``
    paths; bound IRIs passed as storid parameters), else rdflib's engine; same answers.
    It reads every graph, the inferred one too, but finds classes through ``rdfs:subClassOf*``
    paths itself: first :meth:`KnowledgeBase.wait_fresh` for changed class axioms only."""
    kb.wait_fresh(terminology_only=True)
    with kb._read():
        store = kb._store()
        names = list(bindings)
        if all(isinstance(v, URIRef) for v in bindings.values()):
            params = [store.storid(str(v)) for v in bindings.values()]
            if any(p is None for p in params):
                return []  # a bound IRI the store has never seen matches nothing
            prepared = prepare_native(kb._world, _native_text(text, names))
            if prepared is not None:  # else owlready2 cannot compile it: rdflib answers
                got = native_rows(store, prepared, params)
                if got is not None:
                    return got[1]
        return [tuple(r) for r in run_query(store, parse_query(text), init_bindings=bindings)]


__all__ = ["parse_query", "parse_update", "parse_update_slow", "split_dataset", "check_update",
           "reads_store", "run_query",
           "run_update", "deadline_guard", "check_timeout", "select", "prepare_native",
           "native_rows", "native_result", "PARSE_LOCK"]
