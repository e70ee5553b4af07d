"""The ontology as a semantic-web user reads it: every Cassia term labelled and commented, in
cassia.ttl and in the graph the service serves, and one OWL ontology header (with a version
IRI) however the graph is exported, with none of owlready2's bookkeeping in any graph."""
from __future__ import annotations

import re
import sqlite3

import pytest
import rdflib
from rdflib import RDF, RDFS, Literal, URIRef
from rdflib.namespace import OWL

from ontology import GRAPHS, INSTANCES_GRAPH, ONTOLOGY_GRAPH, STATE_GRAPH, KnowledgeBase, crud
from ontology.kb import ONTOLOGY_FILE
from ontology.reasoning import java_available
from ontology.vocab import CASSIA, DATA, SPARQL_PREFIXES
from test_server_support import AUTH, _client, anyio_backend, app, client  # noqa: F401

ONT = URIRef("http://cassia.dev/ont")
OWL_ONTOLOGY_SQL = ("SELECT COUNT(*) FROM objs, resources WHERE objs.s = resources.storid AND "
                    "resources.iri = ? AND objs.p = 6 AND objs.o = 80")  # rdf:type, owl:Ontology


def cassia_terms(g: rdflib.Graph) -> set[URIRef]:
    """The terms the graph declares in the Cassia namespace (classes and properties)."""
    return {s for s in g.subjects(RDF.type, None)
            if isinstance(s, URIRef) and str(s).startswith(str(CASSIA))}


def documentation_problems(g: rdflib.Graph) -> list[str]:
    terms = cassia_terms(g)
    out, by_label = [], {}
    for term in sorted(terms):
        labels = list(g.objects(term, RDFS.label))
        comments = [c for c in g.objects(term, RDFS.comment) if str(c).strip()]
        if len(labels) != 1:
            out.append(f"{term} has {len(labels)} labels: {labels}")
        if not comments:
            out.append(f"{term} has no comment")
        for label in labels:
            text = str(label)
            # natural words, not the local name again: "pick and place", not "PickAndPlace"
            if not isinstance(label, Literal) or label.language not in (None, "en") or \
                    not text.strip() or re.search(r"[a-z][A-Z]", text) or text[0].isupper():
                out.append(f"{term}: label {label!r} is not English lower-case words")
            by_label.setdefault(text.lower(), []).append(term)
    out += [f"label {k!r} names {v}" for k, v in by_label.items() if len(v) > 1]
    # every Cassia IRI the graph uses is one of its documented terms
    used = {t for triple in g for t in triple
            if isinstance(t, URIRef) and str(t).startswith(str(CASSIA))}
    out += [f"{t} is used but not declared" for t in sorted(used - terms)]
    return out


def header_problems(g: rdflib.Graph) -> list[str]:
    headers = list(g.subjects(RDF.type, OWL.Ontology))
    if headers != [ONT]:
        return [f"ontology headers {headers}, not just {ONT}"]
    versions = list(g.objects(ONT, OWL.versionIRI))
    out = [] if len(versions) == 1 and isinstance(versions[0], URIRef) else \
        [f"{ONT} has version IRIs {versions}"]
    if len(list(g.objects(ONT, OWL.versionInfo))) != 1:
        out.append(f"{ONT} has no single owl:versionInfo")
    return out


def test_the_ontology_file_has_no_blank_nodes():
    """Upgrades merge the file's triples as they are (ontology.upgrade): a blank node would
    never compare equal between two parses, nor between the file and a store."""
    for path in (ONTOLOGY_FILE, *sorted((ONTOLOGY_FILE.parent / "versions").glob("*.ttl"))):
        g = rdflib.Graph().parse(path)
        assert not [t for t in g if any(isinstance(x, rdflib.BNode) for x in t)], path


def test_the_ontology_file_documents_every_term_and_has_a_version():
    g = rdflib.Graph().parse(ONTOLOGY_FILE)
    assert len(cassia_terms(g)) > 100  # the whole ontology, not an empty parse
    assert documentation_problems(g) == []
    assert header_problems(g) == []


async def graph_of(client, params: dict, accept: str, fmt: str) -> rdflib.Graph:
    r = await client.get("/graph-store", params=params, headers={"Accept": accept})
    assert r.status_code == 200, r.text
    return rdflib.Graph().parse(data=r.content, format=fmt)


FORMATS = [("text/turtle", "turtle"), ("application/rdf+xml", "xml"),
           ("application/n-triples", "nt")]


@pytest.mark.anyio
@pytest.mark.parametrize("accept,fmt", FORMATS)
async def test_the_served_ontology_graph_is_documented_with_one_header(client, accept, fmt):
    """Exported, the ontology graph held owlready2's ``<http://cassia.dev/graph/ontology> a
    owl:Ontology`` next to cassia.ttl's header: the OWL API named the ontology after the one
    from Turtle and the other from RDF/XML."""
    g = await graph_of(client, {"graph": ONTOLOGY_GRAPH}, accept, fmt)
    assert cassia_terms(g) == cassia_terms(rdflib.Graph().parse(ONTOLOGY_FILE))
    assert documentation_problems(g) == []
    assert header_problems(g) == []


@pytest.mark.anyio
async def test_no_graph_and_no_query_sees_owlready2s_headers(client):
    """Each of the five graphs held an ``<its IRI> a owl:Ontology`` of owlready2's: the union
    of all graphs had six ontology headers, and the instances graph one of its own."""
    union = await graph_of(client, {"default": ""}, "application/n-triples", "nt")
    assert header_problems(union) == []
    for graph in GRAPHS:
        if graph != ONTOLOGY_GRAPH:
            g = await graph_of(client, {"graph": graph}, "application/n-triples", "nt")
            assert list(g.subjects(RDF.type, OWL.Ontology)) == [], graph
    r = await client.get("/sparql", params={
        "query": "SELECT ?o WHERE { ?o a <http://www.w3.org/2002/07/owl#Ontology> }"},
        headers={"Accept": "application/sparql-results+json"})
    assert [b["o"]["value"] for b in r.json()["results"]["bindings"]] == [str(ONT)]


def test_owlready2s_headers_are_gone_from_the_file_after_every_open(tmp_path):
    """owlready2 writes them again each time it opens a store, a store of an older version
    has them at rest: none may be left in the file, for any reader of it."""
    path = tmp_path / "kb.sqlite3"
    KnowledgeBase.open(path, seed=False).close()
    db = sqlite3.connect(path)
    try:
        assert [db.execute(OWL_ONTOLOGY_SQL, (g,)).fetchone()[0] for g in GRAPHS] == [0] * 5
        assert db.execute(OWL_ONTOLOGY_SQL, (str(ONT),)).fetchone()[0] == 1
        # as an older version left the store: owlready2's header in the state graph
        c = db.execute("SELECT c FROM ontologies WHERE iri=?", (STATE_GRAPH + "#",)).fetchone()[0]
        s = db.execute("SELECT storid FROM resources WHERE iri=?", (STATE_GRAPH,)).fetchone()[0]
        db.execute("INSERT INTO objs VALUES (?, ?, 6, 80)", (c, s))
        db.commit()
    finally:
        db.close()
    kb = KnowledgeBase.open(path, seed=False)
    try:
        assert kb.count(STATE_GRAPH) == 0
        assert kb.query("ASK { ?g a <http://www.w3.org/2002/07/owl#Ontology> }",
                        default_graph_uris=[STATE_GRAPH]).askAnswer is False
    finally:
        kb.close()


def test_drop_graph_leaves_it_empty():
    """DROP GRAPH kept every triple about the graph's own IRI (to spare owlready2's header)."""
    kb = KnowledgeBase.open(None, seed=False)
    try:
        kb.update(SPARQL_PREFIXES + "INSERT DATA { GRAPH <%s> { <%s> rdfs:comment 'notes' . "
                  "data:cup cassia:colour 'red' } }" % (STATE_GRAPH, STATE_GRAPH))
        assert kb.count(STATE_GRAPH) == 2
        kb.update("DROP GRAPH <%s>" % STATE_GRAPH)
        assert kb.count(STATE_GRAPH) == 0
    finally:
        kb.close()


def test_a_graph_of_one_triple_counts_as_filled(tmp_path):
    """Guard for the set-up step's emptiness test, now that a graph holds no header of
    owlready2's: one triple of the user's in the instances graph keeps the kitchen out."""
    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase.open(path, seed=False)
    kb.add_triples([(DATA.cup, CASSIA.mass, Literal(0.3))], graph=INSTANCES_GRAPH)
    kb.close()
    kb = KnowledgeBase.open(path, seed=True, reasoner="owlrl")
    try:
        assert kb.count(INSTANCES_GRAPH) == 1
    finally:
        kb.close()


@pytest.mark.parametrize("reasoner", ["owlrl", pytest.param("hermit", marks=pytest.mark.skipif(
    not java_available(), reason="HermiT needs java"))])
def test_reasoning_works_over_the_documented_ontology(reasoner):
    kb = KnowledgeBase.open(None, seed=False, reasoner=reasoner)
    try:
        kb.update(SPARQL_PREFIXES + "INSERT DATA { data:arm a cassia:RobotArm ; "
                  "cassia:hasCapability cassia:PickAndPlace }")
        assert kb.reason() == reasoner
        assert kb.query(SPARQL_PREFIXES + "ASK { GRAPH <http://cassia.dev/graph/inferred> "
                        "{ data:arm a cassia:Actor } }").askAnswer
        assert kb.query("ASK { GRAPH <http://cassia.dev/graph/inferred> { ?s ?p ?o "
                        "FILTER(?p IN (<%s>, <%s>)) } }" % (RDFS.label, RDFS.comment)).askAnswer \
            is False  # documentation is asserted, never inferred
    finally:
        kb.close()


def test_a_capability_update_keeps_what_its_fields_do_not_hold():
    """A PATCH of a capability rewrote the class from its fields alone: its rdfs:comment
    went, and a label kept as it was lost its language tag."""
    file = rdflib.Graph().parse(ONTOLOGY_FILE)
    comment = file.value(CASSIA.PickAndPlace, RDFS.comment)
    kb = KnowledgeBase.open(None, seed=False, reasoner="owlrl")
    try:
        label_of = lambda c: list(kb.query("SELECT ?l WHERE { GRAPH <%s> { ?c <%s> ?l } }"  # noqa: E731
                                           % (ONTOLOGY_GRAPH, RDFS.label),
                                           init_bindings={"c": c}))
        comments = lambda c: {r[0] for r in kb.query(  # noqa: E731
            "SELECT ?x WHERE { ?c <%s> ?x }" % RDFS.comment, init_bindings={"c": c})}
        assert crud.get(kb, "capability", "PickAndPlace")["label"] == \
            str(file.value(CASSIA.PickAndPlace, RDFS.label))
        crud.update(kb, "capability", "PickAndPlace", {"parents": ["Manipulation", "Grasping"]})
        assert label_of(CASSIA.PickAndPlace) == [(file.value(CASSIA.PickAndPlace, RDFS.label),)]
        assert comments(CASSIA.PickAndPlace) == {comment}
        got = crud.update(kb, "capability", "PickAndPlace", {"label": "pick & place"})
        assert got["label"] == "pick & place" and got["parents"] == ["Grasping", "Manipulation"]
        assert label_of(CASSIA.PickAndPlace) == [(Literal("pick & place"),)]
        assert comments(CASSIA.PickAndPlace) == {comment}
    finally:
        kb.close()


@pytest.mark.anyio
async def test_rest_capabilities_carry_the_ontology_labels(client):
    file = rdflib.Graph().parse(ONTOLOGY_FILE)
    caps = (await client.get("/capabilities")).json()
    below_the_root = set(file.transitive_subjects(RDFS.subClassOf, CASSIA.Capability))
    assert {CASSIA[c["id"]] for c in caps} == below_the_root - {CASSIA.Capability}
    for cap in caps:
        assert cap["label"] == str(file.value(CASSIA[cap["id"]], RDFS.label)), cap
    r = await client.patch("/capabilities/Heating", json={"label": "cooking heat"},
                           headers=AUTH)
    assert r.status_code == 200 and r.json()["label"] == "cooking heat"
    g = await graph_of(client, {"graph": ONTOLOGY_GRAPH}, "text/turtle", "turtle")
    assert documentation_problems(g) == []  # still one label each, every comment kept


def test_a_store_loaded_from_an_older_ontology_file_gets_its_documentation(tmp_path):
    """A data directory made with the ontology before 1.0 (no labels, most comments missing,
    no version) gets the file's labels and comments on the next open, once; a label its user
    gave a term stays the only one, and the axioms are as they were."""
    from ontology import setup, upgrade

    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase.open(path, seed=False)
    version = upgrade.file_version(ONTOLOGY_FILE)[1]
    # back to how an older version left it
    kb.add_triples([], graph=ONTOLOGY_GRAPH, remove=[(None, RDFS.label, None),
                                                     (None, RDFS.comment, None),
                                                     (ONT, OWL.versionIRI, None)])
    kb.add_triples([(CASSIA.PickAndPlace, RDFS.label, Literal("grab"))], graph=ONTOLOGY_GRAPH)
    with kb.transaction():
        kb._db.execute(f"DELETE FROM {setup.TABLE} WHERE step = ?", (upgrade.step_name(version),))
        kb._db.execute(f"DELETE FROM {upgrade.BASE_TABLE}")  # older stores have none
    axioms = {t for t in kb_graph(kb) if t[1] not in (RDFS.label, RDFS.comment, OWL.versionIRI)}
    kb.close()

    kb = KnowledgeBase.open(path, seed=False)
    try:
        g = kb_graph(kb)
        assert list(g.objects(CASSIA.PickAndPlace, RDFS.label)) == [Literal("grab")]
        assert list(g.objects(CASSIA.Transport, RDFS.label)) == [Literal("transport", lang="en")]
        assert all(g.value(t, RDFS.comment) is not None for t in cassia_terms(g))
        assert str(g.value(ONT, OWL.versionIRI)) == version
        assert {t for t in g if t[1] not in (RDFS.label, RDFS.comment, OWL.versionIRI)} == axioms
        assert upgrade.step_name(version) in setup.done(kb._db)
        # the user empties the graph: it stays empty on the next open, the step is done
        kb.add_triples([], graph=ONTOLOGY_GRAPH, remove=[(None, None, None)])
    finally:
        kb.close()
    kb = KnowledgeBase.open(path, seed=False)
    try:
        assert kb.count(ONTOLOGY_GRAPH) == 0
    finally:
        kb.close()


def kb_graph(kb) -> rdflib.Graph:
    return kb.query("CONSTRUCT { ?s ?p ?o } WHERE { GRAPH <%s> { ?s ?p ?o } }" % ONTOLOGY_GRAPH,
                    await_inference=False).graph


def test_a_store_made_with_ontology_1_0_gets_the_new_axioms_and_keeps_its_users_changes(
        tmp_path):
    """A data directory made with ontology 1.0 got only new labels and comments: never the
    fridge as a container, the disjointness, the transitive partOf. Now it gets the file's
    changes since 1.0 (the shipped 1.0 file is the base), and what its user changed stays."""
    from ontology import setup, upgrade

    ex = rdflib.Namespace("http://example.org/mine#")
    path = tmp_path / "kb.sqlite3"
    kb = KnowledgeBase.open(path, seed=False)
    old = rdflib.Graph().parse(upgrade.VERSIONS_DIR / "cassia-1.0.ttl")
    assert str(old.value(ONT, OWL.versionInfo)) == "1.0"
    mine = [(CASSIA.PickAndPlace, RDFS.label, Literal("grab")),
            (CASSIA.Fridge, RDFS.comment, Literal("my fridge")),
            (CASSIA.Box, RDFS.subClassOf, ex.Crate)]
    dropped = [(CASSIA.Cupboard, RDFS.subClassOf, CASSIA.Container)]  # in 1.0 and now
    kb.add_triples(list(old), graph=ONTOLOGY_GRAPH, remove=[(None, None, None)])
    kb.add_triples(mine, graph=ONTOLOGY_GRAPH, remove=dropped + [
        (CASSIA.PickAndPlace, RDFS.label, None), (CASSIA.Fridge, RDFS.comment, None)])
    version = upgrade.file_version(ONTOLOGY_FILE)[1]
    with kb.transaction():  # as 1.0 left a store: no base, no step for this version
        kb._db.execute(f"DELETE FROM {setup.TABLE} WHERE step = ?", (upgrade.step_name(version),))
        kb._db.execute(f"DELETE FROM {upgrade.BASE_TABLE}")
    kb.close()

    kb = KnowledgeBase.open(path, seed=False)
    try:
        g = set(kb_graph(kb))
        current = set(upgrade.file_version(ONTOLOGY_FILE)[0])
        theirs = {(CASSIA.PickAndPlace, RDFS.label, o) for o in [Literal("pick and place",
                                                                         lang="en")]}
        theirs |= {t for t in current if t[:2] == (CASSIA.Fridge, RDFS.comment)}
        assert theirs <= current  # the file's versions of what the user changed
        assert g == (current - set(dropped) - theirs) | set(mine)
        assert (CASSIA.Fridge, RDFS.subClassOf, CASSIA.Container) in g
        assert (CASSIA.partOf, RDF.type, OWL.TransitiveProperty) in g
        assert {o for s, p, o in g if (s, p) == (ONT, OWL.versionIRI)} == {URIRef(version)}
    finally:
        kb.close()
    kb = KnowledgeBase.open(path, seed=False)  # once per version: nothing more happens
    try:
        assert set(kb_graph(kb)) == g
    finally:
        kb.close()
