"""Corrections to rdflib's SPARQL engine (rdflib 7), installed on import.

Both wrong answers came up when Apache Jena checked the endpoint against its own engine:

* ``FILTER(false)`` was dropped: rdflib tests the collected filter with ``if filters:``, and a
  constant whose Python truth is false (``false``, ``0``, ``""``) read as "no filter", so
  ``SELECT * { ?s ?p ?o FILTER(false) }`` answered every triple and ``ASK { FILTER(false) }``
  true. The constant is now wrapped in an expression that is always there and has the same
  effective boolean value.
* An empty ``VALUES ?x { }`` (no solutions) became a bare list that the evaluator cannot read
  (``AttributeError: 'list' object has no attribute 'name'``, a 500); it is now the empty
  multiset it stands for, so the query has no solutions (``VALUES () { () }``: one).
* ``CONSTRUCT WHERE { ... } LIMIT n`` (or with ORDER BY, OFFSET) failed ("TypeError:
  'NoneType' object is not iterable", a 400 for a valid query): rdflib takes the template of
  the short form from ``query.p.p``, the pattern only when no solution modifier wraps it.
* ``p*`` and ``p?`` from a given node answered that node twice when a path led back to it
  (``c:Fridge owl:equivalentClass* ?x``: Fridge, Fridge, Refrigerator): rdflib yields the
  zero-length match without recording it among the matches it removes duplicates from. A
  path's solutions are a set (SPARQL 1.1 §18.4, ALP); each pair now comes once.
* ``BNODE("x")`` answered one blank node for the whole query: SPARQL 1.1 §17.4.2.9 wants the
  same one for the same string within one solution only, a new one in every other solution.
  A solution is told apart by its bindings other than the blank nodes ``BNODE(str)`` made
  (so two identical solutions of a bag still share theirs).
* ``SUM`` / ``AVG`` over a value that is no number (``"a"``, ``true``) let rdflib's
  SPARQLTypeError escape the evaluation: a 500 for a valid query. SPARQL 1.1 §18.5.1
  makes the aggregate an error, so its variable is unbound in that group; the others stand.

rdflib looks these functions up by name inside its algebra and evaluate modules (and the path
and bindings classes' attributes), so replacing them there changes every query, and the WHERE
of updates alike.
"""
from __future__ import annotations

from typing import Any

from rdflib import Literal
from rdflib.paths import MulPath
from rdflib.plugins.sparql import aggregates, algebra, evaluate
from rdflib.plugins.sparql.operators import and_
from rdflib.plugins.sparql.parserutils import CompValue
from rdflib.plugins.sparql.sparql import FrozenBindings, SPARQLError

_collect_filters = algebra.collectAndRemoveFilters
_translate_values = algebra.translateValues
_eval_construct = evaluate.evalConstructQuery
_mul_path_eval = MulPath.eval


def collect_filters(parts: list[CompValue]) -> Any:
    """rdflib's filter collection, with a constant false-looking filter kept."""
    expr = _collect_filters(parts)
    if expr is not None and not expr:  # a Literal whose Python value is false
        expr = and_(expr, Literal(True))  # same EBV, and a non-empty expression object
    return expr


def translate_values(values: CompValue) -> CompValue:
    """rdflib's VALUES translation, with no rows the empty multiset, not a bare list."""
    translated = _translate_values(values)
    if isinstance(translated, CompValue):
        return translated
    # No variables: each row (only "()" is possible) is one empty solution.
    rows = [] if values.var else [{} for _ in values.value or ()]
    return algebra.Values(rows)


def eval_construct_query(ctx: Any, query: CompValue) -> Any:
    """rdflib's CONSTRUCT, with the template of ``CONSTRUCT WHERE`` found under any solution
    modifiers (the WHERE of the short form is one basic graph pattern)."""
    if not query.template:
        node = query.p
        while isinstance(node, CompValue) and node.name != "BGP":
            node = node.get("p")
        if isinstance(node, CompValue):
            query["template"] = node.triples  # the cached query keeps it: same every time
    return _eval_construct(ctx, query)


def mul_path_eval(self: MulPath, graph: Any, subj: Any = None, obj: Any = None,
                  first: bool = True) -> Any:
    """rdflib's ``*`` / ``+`` / ``?`` path, each (start, end) pair once."""
    seen = set()
    for pair in _mul_path_eval(self, graph, subj, obj, first):
        if pair not in seen:
            seen.add(pair)
            yield pair


class _SolutionBNodes:
    """``BNODE(str)``'s table of blank nodes for one solution (rdflib's ``ctx.bnodes[str]``),
    kept in the query's table under (string, solution)."""

    def __init__(self, solution: FrozenBindings) -> None:
        self.solution = solution

    def __getitem__(self, label: Any) -> Any:
        query = self.solution.ctx
        made = query.__dict__.setdefault("_cassia_bnodes_made", set())
        key = (label, frozenset(item for item in self.solution.items() if item[1] not in made))
        node = query.bnodes[key]
        made.add(node)
        return node


def aggregator_update(self: aggregates.Aggregator, row: FrozenBindings) -> None:
    """rdflib's ``Aggregator.update``, where an accumulator that meets an error leaves the
    group: its variable stays unbound (rdflib's SAMPLE leaves the same way)."""
    for key, acc in list(self.accumulators.items()):
        if acc.use_row(row):
            try:
                acc.update(row, self)
            except SPARQLError:
                self.accumulators.pop(key, None)


algebra.collectAndRemoveFilters = collect_filters
algebra.translateValues = translate_values
evaluate.evalConstructQuery = eval_construct_query
MulPath.eval = mul_path_eval
FrozenBindings.bnodes = property(_SolutionBNodes)  # type: ignore[assignment]
aggregates.Aggregator.update = aggregator_update  # type: ignore[method-assign]
