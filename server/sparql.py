"""The SPARQL 1.1 Protocol (https://www.w3.org/TR/sparql11-protocol/), independent of HTTP
framework details: which operation a request carries, and how a result is serialized.

§2.1 query operation: GET ``?query=``, POST form-encoded ``query=``, POST
``application/sparql-query`` (query in the body, other parameters in the URL), each with any
number of ``default-graph-uri`` / ``named-graph-uri``. §2.2 update operation: POST
form-encoded ``update=`` or ``application/sparql-update``, with ``using-graph-uri`` /
``using-named-graph-uri``. Exactly one query or update string per request; anything else is a
malformed request (400), an unknown body type is 415.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import Any

from rdflib import Literal
from rdflib.namespace import XSD
from rdflib.plugins.serializers.turtle import TurtleSerializer

# rdflib's pyparsing grammar is not thread-safe; every parse in the process shares one lock.
from ontology.sparql import PARSE_LOCK
from server import sparql_xml
from server.errors import ApiError
from server.negotiation import Offer

FORM = "application/x-www-form-urlencoded"
SPARQL_QUERY = "application/sparql-query"
SPARQL_UPDATE = "application/sparql-update"

# SELECT and ASK (SPARQL 1.1 Query Results JSON, XML, CSV/TSV). Server preference first.
RESULT_OFFERS: tuple[Offer, ...] = (
    Offer("application/sparql-results+json", "json", "application/sparql-results+json"),
    Offer("application/sparql-results+xml", "xml", "application/sparql-results+xml"),
    Offer("application/json", "json", "application/sparql-results+json"),
    Offer("text/csv", "csv", "text/csv; charset=utf-8"),
    Offer("text/tab-separated-values", "tsv", "text/tab-separated-values; charset=utf-8"),
    Offer("application/xml", "xml", "application/sparql-results+xml"),
    Offer("text/xml", "xml", "application/sparql-results+xml"),
)
# CONSTRUCT and DESCRIBE: an RDF graph.
GRAPH_OFFERS: tuple[Offer, ...] = (
    Offer("text/turtle", "turtle", "text/turtle; charset=utf-8"),
    Offer("application/n-triples", "nt", "application/n-triples"),
    Offer("application/ld+json", "json-ld", "application/ld+json"),
    Offer("application/rdf+xml", "xml", "application/rdf+xml"),
    Offer("application/turtle", "turtle", "text/turtle; charset=utf-8"),
    Offer("application/x-turtle", "turtle", "text/turtle; charset=utf-8"),
    Offer("application/x-json+ld", "json-ld", "application/ld+json"),
    Offer("text/plain", "nt", "application/n-triples"),
)
ALL_OFFERS = RESULT_OFFERS + GRAPH_OFFERS

QUERY_GRAPH_PARAMS = ("default-graph-uri", "named-graph-uri")
UPDATE_GRAPH_PARAMS = ("using-graph-uri", "using-named-graph-uri")


@dataclass(frozen=True)
class Operation:
    """One protocol operation: ``kind`` is "query" or "update"; ``graphs`` maps each
    graph parameter present to its URIs."""

    kind: str
    text: str
    graphs: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def uris(self, param: str) -> tuple[str, ...]:
        return self.graphs.get(param, ())


def _bad(detail: str, loc: list[str], msg: str | None = None) -> ApiError:
    return ApiError(400, detail, errors=[{"loc": loc, "msg": msg or detail}],
                    kind="sparql-protocol")


def _single(params: dict[str, list[str]], name: str, where: str) -> str:
    values = params.get(name, [])
    if len(values) != 1:
        raise _bad(f"Exactly one '{name}' parameter is allowed; got {len(values)}.",
                   [where, name])
    return values[0]


def parse_operation(method: str, content_type: str | None, url_params: dict[str, list[str]],
                    form: dict[str, list[str]] | None, body: str | None) -> Operation:
    """The operation a request carries, or :class:`ApiError` 400/405/415 saying why not.

    ``url_params`` and ``form`` map each parameter to all of its values; ``body`` is the
    decoded body of a ``application/sparql-query`` / ``-update`` POST.
    """
    media = (content_type or "").split(";")[0].strip().lower()
    if method == "GET":
        if "update" in url_params:
            raise _bad("An update must be POSTed (form 'update=' or application/sparql-update),"
                       " never sent with GET.", ["query", "update"])
        return _operation("query", _single(url_params, "query", "query"), url_params, "query")
    if method != "POST":
        raise ApiError(405, f"{method} is not a SPARQL protocol method; use GET or POST.",
                       headers={"Allow": "GET, POST"})
    if media == FORM:
        # Every value counts, wherever sent: a 'query' in the URL and another in the body are
        # two query strings (400), and URL graphs join the body's (the body's used to replace
        # them, and the URL's query was silently dropped).
        params = {k: url_params.get(k, []) + (form or {}).get(k, [])
                  for k in {**url_params, **(form or {})}}
        has_query, has_update = "query" in params, "update" in params
        if has_query == has_update:
            raise _bad("A form POST carries exactly one of 'query' and 'update'.",
                       ["body", "query" if has_query else "update"])
        kind = "query" if has_query else "update"
        return _operation(kind, _single(params, kind, "body"), params, "body")
    if media in (SPARQL_QUERY, SPARQL_UPDATE):
        kind = "query" if media == SPARQL_QUERY else "update"
        other = "update" if kind == "query" else "query"
        if other in url_params or kind in url_params:
            raise _bad(f"With {media}, the {kind} is the body; no '{other}' or '{kind}' "
                       "parameter is allowed.", ["query", other if other in url_params else kind])
        return _operation(kind, body or "", url_params, "query")
    raise ApiError(415, f"Content-Type {media or '(none)'!r} is not one of {FORM}, "
                   f"{SPARQL_QUERY}, {SPARQL_UPDATE}.",
                   errors=[{"loc": ["header", "Content-Type"], "msg": "unsupported media type"}],
                   kind="unsupported-media-type")


def _operation(kind: str, text: str, params: dict[str, list[str]], where: str) -> Operation:
    allowed, forbidden = ((QUERY_GRAPH_PARAMS, UPDATE_GRAPH_PARAMS) if kind == "query"
                          else (UPDATE_GRAPH_PARAMS, QUERY_GRAPH_PARAMS))
    for name in forbidden:
        if name in params:
            raise _bad(f"'{name}' belongs to the other operation; a {kind} takes "
                       f"{' / '.join(allowed)}.", [where, name])
    graphs = {name: tuple(params[name]) for name in allowed if params.get(name)}
    return Operation(kind, text, graphs)


def misplaced_operation(kind: str, text: str) -> str | None:
    """When ``text`` fails to parse as a ``kind``, say so if it is the other kind."""
    from rdflib.plugins.sparql.parser import parseQuery, parseUpdate

    other, parse = ("update", parseUpdate) if kind == "query" else ("query", parseQuery)
    try:
        with PARSE_LOCK:
            parsed = parse(text)
    except Exception:  # it is not the other kind either: the parser's message stands
        return None
    if other == "update" and not parsed.request:  # empty (blank or comments): no update
        return None
    return (f"This is a SPARQL {other}, sent as a {kind}; send it as "
            f"{'update= or application/sparql-update' if other == 'update' else 'query= or application/sparql-query'}.")


def serialize_result(result: Any, offer: Offer) -> bytes:
    """Serialize an rdflib query ``result`` as ``offer.format``.

    For ASK, CSV/TSV follow Apache Jena's convention (a ``_askResult`` column), since the
    W3C CSV/TSV format defines SELECT only.
    """
    if result.type == "ASK" and offer.format in ("csv", "tsv"):
        head = "_askResult" if offer.format == "csv" else "?_askResult"
        end = "\r\n" if offer.format == "csv" else "\n"
        return f"{head}{end}{'true' if result.askAnswer else 'false'}{end}".encode()
    if result.type == "SELECT" and offer.format == "tsv":
        return _tsv(result)
    if result.type in ("SELECT", "ASK") and offer.format == "xml":
        try:
            return sparql_xml.serialize(result)  # rdflib's emptied 0 and false
        except sparql_xml.NotRepresentable as exc:  # it used to go out as unreadable XML
            raise ApiError(406, f"The results cannot be written as XML: {exc}; ask for JSON, "
                           f"CSV or TSV.", errors=[{"loc": ["header", "Accept"],
                                                    "msg": str(exc)}],
                           kind="not-acceptable") from None
    if result.type in ("SELECT", "ASK"):
        return result.serialize(format=offer.format, encoding="utf-8")
    return serialize_graph(result.graph, offer.format)


def serialize_graph(graph: Any, fmt: str) -> bytes:
    """An rdflib graph as ``fmt`` (an rdflib serializer name), Turtle through
    :class:`_Turtle`; RDF/XML through :func:`_rdf_xml`."""
    if fmt == "xml":
        return _rdf_xml(graph)
    if fmt != "turtle":
        return graph.serialize(format=fmt, encoding="utf-8")
    out = io.BytesIO()
    _Turtle(graph).serialize(out, encoding="utf-8")
    return out.getvalue()


def _rdf_xml(graph: Any) -> bytes:
    """RDF/XML, or 406 for a graph it cannot carry: a predicate whose IRI ends in no XML name
    (``<http://e/1>``, ``<http://e/p#>``: rdflib's ValueError was a 500), or a character
    XML 1.0 cannot hold (rdflib wrote U+0001 raw: XML no parser reads)."""
    try:
        for triple in graph:
            for term in triple:
                sparql_xml.check_text(str(term))
                if isinstance(term, Literal) and term.datatype is not None:
                    sparql_xml.check_text(str(term.datatype))
        return graph.serialize(format="xml", encoding="utf-8")
    except ValueError as exc:  # NotRepresentable, or rdflib's "no valid way to shorten"
        raise ApiError(406, f"The graph cannot be written as RDF/XML: {exc}; ask for Turtle, "
                       "N-Triples or JSON-LD.", errors=[{"loc": ["header", "Accept"],
                                                          "msg": str(exc)}],
                       kind="not-acceptable") from None


class _ObjectList(list):
    """One predicate's objects, which the Turtle serializer sorts: rdflib's literal ordering
    raises on some mixes ("NaN"^^xsd:double next to an xsd:decimal compares a float NaN with
    a Decimal: InvalidOperation), which failed the whole answer with a 500."""

    def sort(self, *args: Any, **kwargs: Any) -> None:
        try:
            super().sort(*args, **kwargs)
        except (ArithmeticError, TypeError):
            super().sort(key=lambda node: node.n3())


class _Turtle(TurtleSerializer):
    """rdflib's Turtle serializer, with object lists that always sort and doubles kept whole."""

    def buildPredicateHash(self, subject: Any) -> dict:
        return {p: _ObjectList(objects)
                for p, objects in super().buildPredicateHash(subject).items()}

    def label(self, node: Any, position: int) -> str:
        if isinstance(node, Literal) and node.datatype == XSD.double:
            # rdflib's short form of a double is printf's "%e", six decimals: 1.23456789
            # went out as 1.234568e+00, so a Graph Store GET and PUT back lost digits. The
            # quoted form keeps the lexical form as stored.
            return node._literal_n3(use_plain=False,
                                    qname_callback=lambda dt: self.get_pname(dt, False))
        return super().label(node, position)


_TSV_ESCAPES = str.maketrans({"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r",
                              "\t": "\\t"})


def _tsv_term(term: Any) -> str:
    """One term in Turtle syntax on one line. rdflib's ``n3()`` writes a literal with a line
    break as a \"\"\"long string\"\"\" holding the raw newline, which split the row in two (Jena:
    "The result row has 1 values instead of the expected 3")."""
    if term is None:
        return ""
    text = term.n3()
    if not isinstance(term, Literal) or not text.startswith('"'):
        return text  # an IRI or a blank node
    quoted = f'"{str(term).translate(_TSV_ESCAPES)}"'
    if term.language:
        return f"{quoted}@{term.language}"
    if term.datatype is not None and term.datatype != XSD.string:
        return f"{quoted}^^<{term.datatype}>"
    return quoted


def _tsv(result: Any) -> bytes:
    """SPARQL 1.1 Query Results TSV (https://www.w3.org/TR/sparql11-results-csv-tsv/ §3):
    rdflib ships a TSV parser but no serializer. Terms in Turtle syntax, unbound = empty."""
    names = [str(v) for v in result.vars]
    lines = ["\t".join(f"?{n}" for n in names)]
    for row in result:
        lines.append("\t".join(_tsv_term(term) for term in row))
    return ("\n".join(lines) + "\n").encode("utf-8")


def not_acceptable(accept: str | None, offers: tuple[Offer, ...], what: str) -> ApiError:
    """The 406 answered when none of ``offers`` suits ``accept``; names what is offered."""
    return ApiError(406, f"None of Accept {accept!r} can be produced for {what}.",
                    errors=[{"loc": ["header", "Accept"], "msg": "no acceptable format; offered: "
                             + ", ".join(dict.fromkeys(o.accept for o in offers))}],
                    kind="not-acceptable")


def offers_for(result_type: str) -> tuple[Offer, ...]:
    return RESULT_OFFERS if result_type in ("SELECT", "ASK") else GRAPH_OFFERS


def declares_dataset(update: str) -> bool:
    """Whether an update names its own dataset (USING, USING NAMED or WITH), which the
    protocol forbids combining with ``using-graph-uri`` / ``using-named-graph-uri`` (§2.2.3)."""
    from rdflib.plugins.sparql.parser import parseUpdate

    from ontology.sparql_data import parse_data_update

    try:
        if parse_data_update(update) is not None:
            return False  # only INSERT DATA / DELETE DATA: no dataset clauses
    except Exception:  # a syntax error: the knowledge base reports it
        return False
    try:
        with PARSE_LOCK:
            parsed = parseUpdate(update)
    except Exception:  # a syntax error is the knowledge base's to report, with its message
        return False
    return any("using" in op or "withClause" in op for op in parsed.request)


_FORMATS = "http://www.w3.org/ns/formats/"
_RESULT_FORMATS = ("SPARQL_Results_JSON", "SPARQL_Results_XML", "SPARQL_Results_CSV",
                   "SPARQL_Results_TSV", "Turtle", "N-Triples", "JSON-LD", "RDF_XML")


def service_description(endpoint: str, graphs: tuple[str, ...]) -> Any:
    """The SPARQL 1.1 Service Description (https://www.w3.org/TR/sparql11-service-description/
    §2: answered to a GET of the endpoint without parameters) as an rdflib graph: the query
    and update languages, the result formats, the union default graph and the named graphs."""
    from rdflib import BNode, Graph, Namespace, URIRef
    from rdflib.namespace import RDF

    sd = Namespace("http://www.w3.org/ns/sparql-service-description#")
    g = Graph()
    g.bind("sd", sd)
    me, dataset, default = URIRef(endpoint), BNode(), BNode()
    g.add((me, RDF.type, sd.Service))
    g.add((me, sd.endpoint, me))
    for language in (sd.SPARQL11Query, sd.SPARQL11Update):
        g.add((me, sd.supportedLanguage, language))
    for name in _RESULT_FORMATS:
        g.add((me, sd.resultFormat, URIRef(_FORMATS + name)))
    g.add((me, sd.feature, sd.UnionDefaultGraph))  # the default graph is the union
    # The store's graphs are fixed: CLEAR, DROP or a Graph Store DELETE leaves a graph empty,
    # never removed (it was not said; a client could expect a 404 after a DELETE).
    g.add((me, sd.feature, sd.EmptyGraphs))
    g.add((me, sd.defaultDataset, dataset))
    g.add((dataset, RDF.type, sd.Dataset))
    g.add((dataset, sd.defaultGraph, default))
    g.add((default, RDF.type, sd.Graph))
    for iri in graphs:
        named = BNode()
        g.add((dataset, sd.namedGraph, named))
        g.add((named, RDF.type, sd.NamedGraph))
        g.add((named, sd.name, URIRef(iri)))
    return g
