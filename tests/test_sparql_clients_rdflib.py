"""rdflib's SPARQLStore / SPARQLUpdateStore and SPARQLWrapper against a real ``cassia serve``:
the Graph API (add, ``in``, objects, remove with a context) with literals a user writes, and
the SPARQL text those clients send for them. Each test is a round trip a user would make:
write a triple, then find it or delete it by the same term."""
from __future__ import annotations

import hashlib
import json
import socket
from urllib.error import HTTPError

import httpx
import pytest
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import XSD
from rdflib.plugins.stores.sparqlstore import SPARQLStore, SPARQLUpdateStore
from SPARQLWrapper import JSON, POST, RDFXML, TURTLE, SPARQLWrapper
from SPARQLWrapper.SPARQLExceptions import QueryBadFormed

from ontology import HISTORY_GRAPH, STATE_GRAPH
from service_process import ServiceProcess, cassia_serve_command, seeded_copy

EX = "http://example.org/rdflib-clients#"
TOKEN = "rdflib-clients-token"
TIMEOUT_S = 10


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    base = tmp_path_factory.mktemp("rdflib-clients")
    data = seeded_copy(tmp_path_factory.getbasetemp(), base / "data")
    svc = ServiceProcess(data, base / "serve.log", command=cassia_serve_command(data),
                         env={"CASSIA_API_TOKEN": TOKEN})
    svc.start()
    # rdflib's SPARQL connector passes no timeout to urlopen: bound its requests here
    previous = socket.getdefaulttimeout()
    socket.setdefaulttimeout(TIMEOUT_S)
    try:
        yield svc
    finally:
        socket.setdefaulttimeout(previous)
        svc.stop()


def state_graph(service) -> Graph:
    endpoint = f"{service.url}/sparql"
    store = SPARQLUpdateStore(endpoint, endpoint, headers={"Authorization": f"Bearer {TOKEN}"})
    # the state graph: not reasoned over, so a read after a write waits for no reasoner run
    return Graph(store=store, identifier=URIRef(STATE_GRAPH))


def ask(service, pattern: str, method: str = "GET") -> bool:
    sw = SPARQLWrapper(f"{service.url}/sparql")
    sw.setMethod(method)
    sw.setTimeout(TIMEOUT_S)
    sw.setReturnFormat(JSON)
    sw.setQuery(f"ASK {{ {pattern} }}")
    return sw.query().convert()["boolean"]


# rdflib's SPARQL parser (pyparsing) expanded a raw tab to spaces, so the query's literal was
# another one than the literal INSERT DATA stored; rdflib's Literal.n3() writes tabs raw.
TAB = Literal("a\tb")
# Stored as the SQL float 1.5 they read back as "1.5" / "2.0": other RDF terms.
DECIMALS = [Literal("1.50", datatype=XSD.decimal), Literal("2", datatype=XSD.decimal)]
OK = [Literal("1.5", datatype=XSD.decimal), Literal("tab-free"), Literal("x", lang="en-GB")]


@pytest.mark.parametrize("literal", [TAB, *DECIMALS, *OK], ids=repr)
def test_graph_finds_and_removes_the_literal_it_added(service, literal):
    graph = state_graph(service)
    key = hashlib.sha1(literal.n3().encode()).hexdigest()  # one subject and predicate a case
    s, p = URIRef(f"{EX}s{key}"), URIRef(f"{EX}value{key}")
    graph.add((s, p, literal))
    stored = list(graph.objects(s, p))
    assert stored == [literal] and stored[0].datatype == literal.datatype
    assert (s, p, literal) in graph
    assert [t for t, _ in graph.store.triples((None, p, literal), graph)] == [(s, p, literal)]
    graph.remove((s, p, literal))
    assert list(graph.objects(s, p)) == []


def test_sparqlwrapper_query_with_a_raw_tab_matches_inserted_data(service):
    sw = SPARQLWrapper(f"{service.url}/sparql")
    sw.setMethod(POST)
    sw.setTimeout(TIMEOUT_S)
    sw.addCustomHttpHeader("Authorization", f"Bearer {TOKEN}")
    sw.setQuery(f'INSERT DATA {{ GRAPH <{STATE_GRAPH}> {{ <{EX}tabbed> <{EX}note> "one\ttwo" }} }}')
    sw.query()
    assert ask(service, f'<{EX}tabbed> <{EX}note> "one\ttwo"')
    assert not ask(service, f'<{EX}tabbed> <{EX}note> "one{" " * 6}two"')
    assert ask(service, f'<{EX}tabbed> <{EX}note> ?o FILTER(CONTAINS(?o, "\t"))', POST)


def test_decimal_keeps_its_lexical_form_through_select(service):
    graph = state_graph(service)
    s, p = URIRef(f"{EX}price"), URIRef(f"{EX}amount")
    graph.add((s, p, Literal("1.50", datatype=XSD.decimal)))
    reader = Graph(store=SPARQLStore(f"{service.url}/sparql"))
    rows = list(reader.query(f"SELECT ?o WHERE {{ <{s}> <{p}> ?o }}"))
    assert [str(o) for o, in rows] == ["1.50"]
    # the value is still a number: a numeric comparison finds it
    assert ask(service, f"<{s}> <{p}> ?o FILTER(?o = 1.5)")


def test_create_graph_of_an_existing_graph_says_it_exists(service):
    """rdflib's Dataset.graph(iri) over SPARQLUpdateStore sends CREATE GRAPH (no SILENT) even
    for a graph the store has: SPARQL 1.1 Update §3.2.1 makes that a failure; its reason is
    that the graph exists, not that CREATE is unsupported."""
    sw = SPARQLWrapper(f"{service.url}/sparql")
    sw.setMethod(POST)
    sw.setTimeout(TIMEOUT_S)
    sw.addCustomHttpHeader("Authorization", f"Bearer {TOKEN}")
    sw.setQuery(f"CREATE GRAPH <{STATE_GRAPH}>")
    with pytest.raises(QueryBadFormed) as refused:
        sw.query()
    assert f"<{STATE_GRAPH}> already exists" in str(refused.value)
    sw.setQuery(f"CREATE SILENT GRAPH <{STATE_GRAPH}>")
    assert sw.query().response.status == 204
    sw.setQuery(f"CREATE GRAPH <{EX}new>")
    with pytest.raises(QueryBadFormed) as refused:
        sw.query()
    assert "cannot be created" in str(refused.value)


@pytest.mark.parametrize("construct", [
    f'CONSTRUCT {{ <{EX}s> <{EX}1> "x" }} WHERE {{}}',  # no XML name at the IRI's end
    f'CONSTRUCT {{ <{EX}s> <{EX}p> "\\u0001" }} WHERE {{}}',  # no XML 1.0 character
])
def test_rdf_xml_it_cannot_write_is_406_and_turtle_still_works(service, construct):
    sw = SPARQLWrapper(f"{service.url}/sparql")
    sw.setTimeout(TIMEOUT_S)
    sw.setQuery(construct)
    sw.setReturnFormat(RDFXML)
    with pytest.raises(HTTPError) as refused:  # was EndPointInternalError, or unreadable XML
        sw.query()
    assert refused.value.code == 406
    assert "RDF/XML" in json.loads(refused.value.read())["detail"]
    sw.setReturnFormat(TURTLE)
    assert len(Graph().parse(data=sw.query().convert(), format="turtle")) == 1


def test_graph_store_get_as_rdf_xml_of_a_graph_it_cannot_write_is_406(service):
    graph = state_graph(service)
    triple = (URIRef(f"{EX}s"), URIRef(f"{EX}2"), Literal("y"))
    graph.add(triple)
    try:
        r = httpx.get(f"{service.url}/graph-store", params={"graph": STATE_GRAPH},
                      headers={"Accept": "application/rdf+xml"}, timeout=TIMEOUT_S)
        assert r.status_code == 406, r.text
        r = httpx.get(f"{service.url}/graph-store", params={"graph": STATE_GRAPH},
                      headers={"Accept": "application/n-triples"}, timeout=TIMEOUT_S)
        assert triple in Graph().parse(data=r.text, format="nt")
    finally:
        graph.remove(triple)


def test_update_store_batches_named_graphs_and_rolls_back(service):
    """autocommit=False: addN over two named graphs and a parsed graph go out as one update at
    commit(); rollback() drops what was not sent; remove((None, None, None)) with a context
    empties that graph only (WITH <g> DELETE ... WHERE ...)."""
    endpoint = f"{service.url}/sparql"
    store = SPARQLUpdateStore(endpoint, endpoint, autocommit=False,
                              headers={"Authorization": f"Bearer {TOKEN}"})
    state, history = (Graph(store=store, identifier=URIRef(g))
                      for g in (STATE_GRAPH, HISTORY_GRAPH))
    parsed = Graph().parse(format="turtle", data="".join(
        f'<{EX}batch{i}> <{EX}n> {i} ; <{EX}label> "n\\"{i}\\"\\n"@en .\n' for i in range(150)))
    p = URIRef(f"{EX}mark")
    store.addN([(URIRef(f"{EX}a"), p, Literal("in state"), state),
                (URIRef(f"{EX}a"), p, Literal("in history"), history)])
    history += parsed
    sent = store._updates
    store.commit()
    assert store._updates - sent == 1
    assert list(state.objects(URIRef(f"{EX}a"), p)) == [Literal("in state")]
    assert len(list(history.triples((None, URIRef(f"{EX}n"), None)))) == 150
    store.add((URIRef(f"{EX}a"), p, Literal("never sent")), state)
    store.rollback()
    history.remove((None, None, None))
    store.commit()
    assert len(history) == 0
    assert list(state.objects(URIRef(f"{EX}a"), p)) == [Literal("in state")]


@pytest.mark.parametrize("method", ["GET", POST])
def test_sum_over_a_value_that_is_no_number_leaves_it_unbound(service, method):
    """SPARQL 1.1 §18.5.1: an error in an aggregate makes it unbound in its group; rdflib's
    SPARQLTypeError escaped as a 500 (SPARQLWrapper: EndPointInternalError)."""
    sw = SPARQLWrapper(f"{service.url}/sparql")
    sw.setMethod(method)
    sw.setTimeout(TIMEOUT_S)
    sw.setReturnFormat(JSON)
    sw.setQuery('SELECT ?g (SUM(?v) AS ?sum) (COUNT(?v) AS ?n) WHERE { VALUES (?g ?v) '
                '{ ("a" 1) ("a" "x") ("b" 2) ("b" 3) } } GROUP BY ?g ORDER BY ?g')
    rows = sw.query().convert()["results"]["bindings"]
    assert [(r["g"]["value"], r.get("sum", {}).get("value"), r["n"]["value"]) for r in rows] \
        == [("a", None, "2"), ("b", "5", "2")]
