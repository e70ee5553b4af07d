"""An rdflib ``Store`` over owlready2's SQLite quadstore, with named graphs and a deadline.

owlready2 keeps triples in two tables, ``objs(c, s, p, o)`` and ``datas(c, s, p, o, d)``, where
``c`` is the ontology (our named graph), ``s``/``p``/``o`` are integer "storids" from the
``resources(storid, iri)`` table (negative for blank nodes) and ``d`` is a literal's datatype
storid or ``"@lang"``. This store maps rdflib terms to those rows directly, so rdflib's SPARQL
1.1 engine (Query and Update) runs over the very file owlready2 and HermiT use.

A store instance is a *view*: ``default_cs`` are the graphs whose merge is the default graph
(SPARQL protocol ``default-graph-uri``) and ``named_cs`` the graphs ``GRAPH ?g`` ranges over
(``named-graph-uri``). ``deadline`` (a ``time.monotonic()`` value) bounds every ``triples()``
scan: a heavy query raises :class:`QueryTimeout` instead of running on. ``touched`` collects
the graphs a write through the view may have changed (so the knowledge base knows whether an
update touched asserted facts, which the inferred graph depends on).
"""
from __future__ import annotations

import math
import re
import time
from collections.abc import Iterator, Sequence
from decimal import Decimal

import owlready2
from rdflib import BNode, Literal, URIRef
from rdflib.graph import DATASET_DEFAULT_GRAPH_ID, Graph
from rdflib.namespace import OWL, RDF, RDFS, XSD
from rdflib.store import Store

from .errors import KnowledgeError, QueryTimeout


def _sql_number(value: int | float) -> bool:
    """Whether SQLite stores ``value`` as the same number."""
    if isinstance(value, int):
        return -2**63 <= value < 2**63
    return math.isfinite(value)


_XSD_SPECIAL = {"nan": "NaN", "inf": "INF", "-inf": "-INF"}
_NUMERIC = {str(XSD.integer), str(XSD.int), str(XSD.long), str(XSD.short), str(XSD.double),
            str(XSD.float), str(XSD.decimal), str(XSD.nonNegativeInteger),
            str(XSD.positiveInteger)}
_BNODE_PREFIX = "ob"
_CHECK_EVERY = 128  # rows between deadline checks: cheap, yet a timeout fires within ~1 ms
# Characters no IRI may hold (RFC 3987; Turtle's and N-Triples' IRIREF): a Turtle "\u0020"
# escape or an RDF/XML rdf:about can still carry them in, and then no export of the graph in
# Turtle or N-Triples could be written (rdflib refuses to) or read back.
_NOT_IN_IRI = re.compile(r'[\x00-\x20<>"{}|\\^`]')


def check_iri(term) -> None:
    """KnowledgeError when ``term`` (an IRI, or a literal's datatype) is not a valid IRI."""
    iri = term.datatype if isinstance(term, Literal) else term
    bad = _NOT_IN_IRI.search(iri) if isinstance(iri, URIRef) else None
    if bad:
        raise KnowledgeError(f"{str(iri)!r} is not a valid IRI: it holds {bad.group()!r}",
                             term=str(iri))


def drop_graph_headers(quadstore, graph_cs: dict[str, int]) -> None:
    """Delete the ``<graph> a owl:Ontology`` row owlready2 writes into each graph whenever
    it instantiates the graph's ontology (on every open of the store). Exported, the ontology
    graph then had two ontology headers, owlready2's and cassia.ttl's ``<http://cassia.dev/ont>``,
    and OWL tools named the ontology after whichever they met first; the union of all graphs
    had six. owlready2 itself reads the ``ontologies`` table, not this row. Call it inside the
    transaction that re-created the rows, so no other connection ever sees them."""
    for iri, c in graph_cs.items():
        quadstore.execute("DELETE FROM objs WHERE c=? AND p=? AND o=? AND s=(SELECT storid "
                          "FROM resources WHERE iri=?)",
                          (c, owlready2.rdf_type, owlready2.owl_ontology, iri))


# Predicates of class and property axioms: a write with one of them (a subclass axiom
# inserted into the instances graph, say) may change what the named queries' paths rely on.
TERM_PREDICATES = frozenset({
    RDFS.subClassOf, RDFS.subPropertyOf, RDFS.domain, RDFS.range, OWL.equivalentClass,
    OWL.equivalentProperty, OWL.inverseOf, OWL.intersectionOf, OWL.unionOf, OWL.onProperty,
    OWL.someValuesFrom, OWL.allValuesFrom, OWL.hasValue, OWL.sameAs, OWL.disjointWith,
    OWL.complementOf, OWL.oneOf, OWL.disjointUnionOf, OWL.propertyChainAxiom, OWL.hasKey,
    OWL.hasSelf, OWL.onClass, OWL.onDataRange, OWL.cardinality, OWL.minCardinality,
    OWL.maxCardinality, OWL.qualifiedCardinality, OWL.minQualifiedCardinality,
    OWL.maxQualifiedCardinality, OWL.propertyDisjointWith, OWL.members,
    RDF.first, RDF.rest})  # the last two: an axiom's lists (unionOf, oneOf...)


def may_be_axiom(p, o) -> bool:
    """Whether a triple of predicate ``p`` and object ``o`` may be (part of) a class or
    property axiom; ``None`` (a removal's wildcard) may be anything."""
    if p is None:
        return True
    if p in TERM_PREDICATES:
        return True
    return p == RDF.type and (o is None or (
        isinstance(o, URIRef) and str(o).startswith((str(OWL), str(RDFS)))
        and o != OWL.NamedIndividual))


class QuadStore(Store):
    """rdflib view of an owlready2 quadstore (``world.graph``). Not thread-safe by itself:
    :class:`ontology.KnowledgeBase` guards access with its lock. ``db``: the connection it
    reads through (a concurrent read's own, :mod:`ontology.readers`; default: owlready2's);
    ``read_only``: writes raise (a read's view)."""

    context_aware = True
    graph_aware = True
    formula_aware = False
    transaction_aware = False

    def __init__(self, quadstore, graph_cs: dict[str, int], *, default_cs: Sequence[int],
                 named_cs: Sequence[int], write_c: int, deadline: float | None = None,
                 db=None, read_only: bool = False) -> None:
        super().__init__()
        self.qs = quadstore
        self.db = quadstore.db if db is None else db
        self.execute = self.db.execute
        self.read_only = read_only
        self.iri_to_c = dict(graph_cs)
        self.c_to_iri = {c: iri for iri, c in graph_cs.items()}
        self.default_cs = tuple(default_cs)
        self.named_cs = tuple(named_cs)
        self.write_c = write_c
        self.deadline = deadline
        self._bnodes: dict[str, int] = {}
        self._ns: dict[str, URIRef] = {}
        self.touched: set[int] = set()  # graphs added to or removed from (maybe), by c
        self.axioms_touched = False  # maybe a class or property axiom among them

    # ---- term mapping ----
    def storid(self, iri: str, create: bool = False) -> int | None:
        row = self.execute("SELECT storid FROM resources WHERE iri=?", (iri,)).fetchone()
        if row:
            return row[0]
        return self.qs._abbreviate(iri) if create else None

    def iri(self, storid: int) -> str:
        return self.execute("SELECT iri FROM resources WHERE storid=?", (storid,)).fetchone()[0]

    def node_id(self, term, create: bool = False) -> int | None:
        """Storid of a URIRef/BNode (None when it does not exist and ``create`` is False)."""
        if isinstance(term, BNode):
            text = str(term)
            if text.startswith(_BNODE_PREFIX) and text[len(_BNODE_PREFIX):].isdigit():
                return -int(text[len(_BNODE_PREFIX):])
            if text not in self._bnodes:
                if not create:
                    return None
                self._bnodes[text] = self.qs.new_blank_node()
            return self._bnodes[text]
        return self.storid(str(term), create)

    def nodes(self, storids: set[int]) -> dict:
        """Many storids to rdflib nodes with one query per 500 ids."""
        out = {s: BNode(f"{_BNODE_PREFIX}{-s}") for s in storids if s < 0}
        ids = [s for s in storids if s >= 0]
        for k in range(0, len(ids), 500):
            chunk = ids[k:k + 500]
            for sid, iri in self.execute("SELECT storid, iri FROM resources WHERE storid IN "
                                         "(%s)" % ",".join("?" * len(chunk)), chunk):
                out[sid] = URIRef(iri)
        return out

    def to_node(self, storid: int):
        return BNode(f"{_BNODE_PREFIX}{-storid}") if storid < 0 else URIRef(self.iri(storid))

    def literal_raw(self, lit: Literal, create: bool = False) -> tuple[object, object] | None:
        """``(o, d)`` as owlready2 stores the literal (numbers as SQL numbers)."""
        if lit.language:
            return str(lit), f"@{lit.language}"
        if lit.datatype is None or lit.datatype == XSD.string:
            return str(lit), 0
        d = self.storid(str(lit.datatype), create)
        if d is None:
            return None
        if str(lit.datatype) in _NUMERIC:
            try:
                value = lit.toPython()
                if isinstance(value, Decimal):
                    # An SQL float only when it reads back as the same literal: the digits
                    # past a double's ("0.1234567890123456789") are kept as text, and so is
                    # a lexical form the float would not give back ("1.50", "2"): read back
                    # as "1.5" and "2.0", another RDF term, the triple just inserted matched
                    # no pattern naming it (nor a DELETE of it).
                    as_float = float(value)
                    if not math.isfinite(as_float) or repr(as_float) != str(lit):
                        return str(lit), d
                    value = as_float
                if not isinstance(value, (int, float)) or isinstance(value, bool):
                    value = float(value)
                if _sql_number(value):
                    return value, d
                # NaN (SQLite would store NULL) and ±INF keep their XSD lexical form (rdflib
                # normalises it to Python's "nan"), integers past 64 bits (SQLite refuses them:
                # OverflowError) their digits.
                if isinstance(value, float):
                    return _XSD_SPECIAL[str(value)], d
            except (TypeError, ValueError):
                pass
        return str(lit), d

    def to_literal(self, o, d) -> Literal:
        if isinstance(d, str) and d.startswith("@"):
            return Literal(str(o), lang=d[1:])
        if d in (0, "", None):
            return Literal(str(o))
        dt = self.iri(d)
        if dt == str(XSD.string):
            return Literal(str(o))
        if isinstance(o, bytes):
            o = o.decode("utf-8")
        if isinstance(o, float) and dt in (str(XSD.integer), str(XSD.int), str(XSD.long)):
            o = int(o)
        if isinstance(o, str):
            # The lexical form as it was written: rdflib's normalising would read a stored
            # "2027-01-01T00:00:00Z" back as "…+00:00", another RDF term, which then matched
            # nothing (a join on it, or a lookup of the term a query had just answered).
            return Literal(o, datatype=URIRef(dt), normalize=False)
        return Literal(str(o) if not isinstance(o, bool) else str(o).lower(), datatype=URIRef(dt))

    # ---- graphs ----
    def _cs_for(self, context) -> tuple[int, ...]:
        if context is None:
            return self.default_cs
        ident = str(context.identifier if isinstance(context, Graph) else context)
        if ident == str(DATASET_DEFAULT_GRAPH_ID):
            return self.default_cs
        c = self.iri_to_c.get(ident)
        return (c,) if c is not None else ()

    def _write_c_for(self, context) -> int:
        if context is None:
            return self.write_c
        ident = str(context.identifier if isinstance(context, Graph) else context)
        if ident == str(DATASET_DEFAULT_GRAPH_ID):
            return self.write_c
        c = self.iri_to_c.get(ident)
        if c is None:
            raise KnowledgeError(f"unknown graph <{ident}>", term=ident)
        return c

    def contexts(self, triple=None) -> Iterator[URIRef]:
        for c in self.named_cs:
            if triple is None or any(True for _ in self.triples(triple, self.c_to_iri[c])):
                yield URIRef(self.c_to_iri[c])

    def add_graph(self, graph) -> None:
        self._write_c_for(graph)  # only the knowledge base's own graphs exist

    def _check_writable(self) -> None:
        if self.read_only:  # owlready2 would write new terms through its own connection
            raise RuntimeError("a write through a read-only view of the knowledge base")

    def remove_graph(self, graph) -> None:
        self._check_writable()
        c = self._write_c_for(graph)
        self.touched.add(c)
        self.axioms_touched = True
        self.execute("DELETE FROM objs WHERE c=?", (c,))
        self.execute("DELETE FROM datas WHERE c=?", (c,))

    # ---- triples ----
    def _tick(self) -> None:
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise QueryTimeout("query exceeded its time limit", term="timeout_s")

    def _where(self, cs, s, p, o=None, d=None, data=False) -> tuple[str, list]:
        cond, args = [], []
        if len(cs) == 1:
            cond.append("c=?")
            args.append(cs[0])
        else:
            cond.append("c IN (%s)" % ",".join("?" * len(cs)))
            args.extend(cs)
        for name, value in (("s", s), ("p", p), ("o", o)):
            if value is not None:
                cond.append(f"{name}=?")
                args.append(value)
        if data and d is not None:
            cond.append("d=?")
            args.append(d)
        return " AND ".join(cond), args

    def _resolve(self, triple):
        """Pattern to storids; ``False`` when a bound term is unknown (no match possible)."""
        s, p, o = triple
        rs = self.node_id(s) if s is not None else None
        rp = self.node_id(p) if p is not None else None
        if (s is not None and rs is None) or (p is not None and rp is None):
            return False
        if o is None:
            return rs, rp, None, None, "both"
        if isinstance(o, Literal):
            raw = self.literal_raw(o)
            if raw is None:
                return False
            return rs, rp, raw[0], raw[1], "datas"
        ro = self.node_id(o)
        if ro is None:
            return False
        return rs, rp, ro, None, "objs"

    def triples(self, triple, context=None):
        if not isinstance(triple[1], (URIRef, type(None))):  # property paths are rdflib's job
            return
        cs = self._cs_for(context)
        resolved = self._resolve(triple) if cs else False
        if resolved is False:
            return
        rs, rp, ro, rd, table = resolved
        n = 0
        seen: set = set()
        dedupe = len(cs) > 1  # the same triple may sit in several graphs: yield it once
        if table in ("objs", "both"):
            where, args = self._where(cs, rs, rp, ro)
            for s, p, o in self.execute(f"SELECT DISTINCT s,p,o FROM objs WHERE {where}", args):
                n += 1
                if n % _CHECK_EVERY == 0:
                    self._tick()
                if dedupe:
                    if (s, p, o) in seen:
                        continue
                    seen.add((s, p, o))
                yield (self.to_node(s), self.to_node(p), self.to_node(o)), iter(())
        if table in ("datas", "both"):
            where, args = self._where(cs, rs, rp, ro, data=True)
            lit = triple[2]
            for s, p, o, d in self.execute(
                    f"SELECT DISTINCT s,p,o,d FROM datas WHERE {where}", args):
                n += 1
                if n % _CHECK_EVERY == 0:
                    self._tick()
                node = self.to_literal(o, d)
                if lit is not None and node != lit:
                    continue  # plain vs xsd:string etc.: compare as rdflib terms
                if dedupe:
                    if (s, p, o, d) in seen:
                        continue
                    seen.add((s, p, o, d))
                yield (self.to_node(s), self.to_node(p), node), iter(())
        self._tick()

    def __len__(self, context=None) -> int:
        cs = self._cs_for(context)
        if not cs:
            return 0
        marks = ",".join("?" * len(cs))
        return sum(self.execute(f"SELECT COUNT(*) FROM {t} WHERE c IN ({marks})", cs).fetchone()[0]
                   for t in ("objs", "datas"))

    def add(self, triple, context, quoted: bool = False) -> None:
        self._check_writable()
        c = self._write_c_for(context)
        self.touched.add(c)
        s, p, o = triple
        self.axioms_touched = self.axioms_touched or may_be_axiom(p, o)
        if isinstance(s, Literal):
            raise KnowledgeError(f"a literal cannot be a subject: {s!r}", term=str(s))
        for term in triple:
            check_iri(term)
        rs, rp = self.node_id(s, create=True), self.node_id(p, create=True)
        if isinstance(o, Literal):
            ro, rd = self.literal_raw(o, create=True)
            self.execute("INSERT OR IGNORE INTO datas VALUES (?,?,?,?,?)", (c, rs, rp, ro, rd))
        else:
            self.execute("INSERT OR IGNORE INTO objs VALUES (?,?,?,?)",
                         (c, rs, rp, self.node_id(o, create=True)))

    def remove(self, triple, context=None) -> None:
        self._check_writable()
        cs = self._cs_for(context) if context is not None else tuple(self.c_to_iri)
        self.touched.update(cs)
        self.axioms_touched = self.axioms_touched or may_be_axiom(triple[1], triple[2])
        resolved = self._resolve(triple) if cs else False
        if resolved is False:
            return
        rs, rp, ro, rd, table = resolved
        if table in ("objs", "both"):
            where, args = self._where(cs, rs, rp, ro)
            self.execute(f"DELETE FROM objs WHERE {where}", args)
        if table in ("datas", "both"):
            where, args = self._where(cs, rs, rp, ro, rd, data=True)
            if triple[2] is not None and rd == 0:  # plain literal: stored with d 0 or ''
                where = where.replace("d=?", "d IN (0, '')")
                args = args[:-1]
            self.execute(f"DELETE FROM datas WHERE {where}", args)

    # ---- namespaces (kept per view; prefixes come from the query text) ----
    def bind(self, prefix, namespace, override=True, replace=False) -> None:
        self._ns[prefix] = URIRef(namespace)

    def namespace(self, prefix):
        return self._ns.get(prefix)

    def prefix(self, namespace):
        for p, ns in self._ns.items():
            if ns == namespace:
                return p
        return None

    def namespaces(self):
        yield from self._ns.items()
