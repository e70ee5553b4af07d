"""What a SPARQL client of the endpoint sees of the read path's corrections (see
tests/test_kb_sparql_native_diff.py): on the seeded kitchen, over the protocol."""
from __future__ import annotations

import httpx
import pytest

from server.app import create_app
from test_server_support import (AUTH, _client, anyio_backend, seeded_settings,  # noqa: F401
                                 seeded_template)

pytestmark = pytest.mark.anyio

P = ("PREFIX c: <http://cassia.dev/ont#> PREFIX d: <http://cassia.dev/data#> "
     "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> "
     "PREFIX owl: <http://www.w3.org/2002/07/owl#>\n")
JSON = {"Accept": "application/sparql-results+json"}


@pytest.fixture
async def client(seeded_settings):  # noqa: F811
    seeded_settings.sparql_timeout_s = 5.0  # bounds the old endless case; no speed is asserted
    async for c in _client(create_app(seeded_settings)):
        yield c


async def _values(client: httpx.AsyncClient, query: str) -> list[str]:
    r = await client.get("/sparql", params={"query": P + query}, headers=JSON)
    assert r.status_code == 200, r.text
    name = r.json()["head"]["vars"][0]
    return sorted(b[name]["value"] for b in r.json()["results"]["bindings"])


async def test_one_or_more_path_over_equivalent_classes(client):
    """Was a 503 after the time limit: owlready2's SQL went round the subclass cycle."""
    supers = await _values(client, "SELECT ?x WHERE { c:Fridge rdfs:subClassOf+ ?x }")
    assert len(supers) == len(set(supers))
    assert {"http://cassia.dev/ont#Fridge", "http://cassia.dev/ont#Device"} <= set(supers)


async def test_triple_in_two_graphs_answers_once(client):
    r = await client.post("/sparql", content=P + "INSERT DATA { GRAPH "
                          "<http://cassia.dev/graph/instances> { d:fridge c:doorState 'closed' } }",
                          headers={**AUTH, "Content-Type": "application/sparql-update"})
    assert r.status_code == 204, r.text
    graphs = await _values(client, "SELECT ?g WHERE { GRAPH ?g { d:fridge c:doorState ?o } }")
    assert graphs == ["http://cassia.dev/graph/instances", "http://cassia.dev/graph/state"]
    assert await _values(client, "SELECT ?o WHERE { d:fridge c:doorState ?o }") == ["closed"]


async def test_zero_or_more_path_answers_a_node_once(client):
    got = await _values(client, "SELECT ?x WHERE { c:Fridge owl:equivalentClass* ?x "
                                "FILTER(isIRI(?x)) }")
    assert got == ["http://cassia.dev/ont#Fridge",
                   "http://www.ease-crc.org/ont/SOMA.owl#Refrigerator"]


async def test_a_literal_reads_back_as_the_term_written(client):
    """A dateTime written with "Z" read back as "+00:00", rdflib's normal form: another
    RDF term, so a join on it, or a lookup of the term just answered, matched nothing. The
    same instant written the other way is another term (a join keeps them apart), while a
    FILTER compares values (it finds both)."""
    r = await client.post("/sparql", content=P + "INSERT DATA { GRAPH "
                          "<http://cassia.dev/graph/instances> { "
                          "d:milk c:bestBefore '2027-01-01T00:00:00Z'^^<http://www.w3.org/2001/"
                          "XMLSchema#dateTime> . d:juice c:bestBefore '2027-01-01T00:00:00+00:00'"
                          "^^<http://www.w3.org/2001/XMLSchema#dateTime> } }",
                          headers={**AUTH, "Content-Type": "application/sparql-update"})
    assert r.status_code == 204, r.text
    assert await _values(client, "SELECT ?t WHERE { ?s c:bestBefore ?t }") == [
        "2027-01-01T00:00:00+00:00", "2027-01-01T00:00:00Z"]
    joined = await _values(client, "SELECT ?x WHERE { d:milk c:bestBefore ?t ; a ?k . "
                                   "?x c:bestBefore ?t }")
    assert set(joined) == {"http://cassia.dev/data#milk"}
    same = await _values(client, "SELECT ?x WHERE { d:milk c:bestBefore ?t . ?x c:bestBefore ?u "
                                 "FILTER(?t = ?u) }")
    assert set(same) == {"http://cassia.dev/data#milk", "http://cassia.dev/data#juice"}
