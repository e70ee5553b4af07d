"""Quantities carry their units as data: every ``xsd:double`` property of the ontology names a
QUDT unit (``qudt:hasUnit``), and each unit used is declared with QUDT's ``qudt:symbol`` and
an English label, so a client shows "1.5 kg" without fetching QUDT. A store made with ontology
1.2 gets them on its next open, with or without the merge base newer stores keep."""
from __future__ import annotations

import re

import rdflib
from rdflib import RDF, RDFS, Namespace, URIRef
from rdflib.namespace import OWL, XSD

from clients import units as client_units
from ontology import KnowledgeBase, crud, opening, setup, upgrade
from ontology.kb import ONTOLOGY_FILE
from ontology.vocab import CASSIA, ONTOLOGY_GRAPH

QUDT = Namespace("http://qudt.org/schema/qudt/")
UNIT = Namespace("http://qudt.org/vocab/unit/")
ONT = URIRef("http://cassia.dev/ont")
# qudt:symbol of each unit chosen, as QUDT's unit vocabulary has it (VOCAB_QUDT-UNITS-ALL.ttl:
# unit:N-M is "N·m", with U+00B7, like every product unit there).
QUDT_SYMBOLS = {UNIT.KiloGM: "kg", UNIT.M: "m", UNIT["M-PER-SEC"]: "m/s",
                UNIT["N-M"]: "N\u00b7m", UNIT.SEC: "s"}
# The paper's quantities (Tables 1-3) and the object and place geometry, in SI units.
PAPER_UNITS = {"payload": "KiloGM", "mass": "KiloGM", "gripperOpening": "M", "width": "M",
               "reach": "M", "maxSpeed": "M-PER-SEC", "maxWristTorque": "N-M",
               "duration": "SEC", "depth": "M", "height": "M", "x": "M", "y": "M", "z": "M",
               "extentX": "M", "extentY": "M", "extentZ": "M"}
ONE_TWO = upgrade.VERSIONS_DIR / "cassia-1.2.ttl"


def unit_problems(g: rdflib.Graph) -> list[str]:
    """What keeps a number of ``g`` from having a clear unit with a symbol."""
    out = [f"{p} is not an owl:AnnotationProperty" for p in (QUDT.hasUnit, QUDT.symbol)
           if (p, RDF.type, OWL.AnnotationProperty) not in g]
    for prop in sorted(set(g.subjects(RDFS.range, XSD.double))):
        units = list(g.objects(prop, QUDT.hasUnit))
        if len(units) != 1:
            out.append(f"{prop} has units {units}, not one")
            continue
        unit = units[0]
        symbols = [str(s) for s in g.objects(unit, QUDT.symbol)]
        labels = [lb for lb in g.objects(unit, RDFS.label) if getattr(lb, "language", None) == "en"]
        if (unit, RDF.type, QUDT.Unit) not in g:
            out.append(f"{unit} (unit of {prop}) is not declared a qudt:Unit")
        if symbols != [QUDT_SYMBOLS.get(unit)]:
            out.append(f"{unit} (unit of {prop}) has symbols {symbols}, "
                       f"not QUDT's {QUDT_SYMBOLS.get(unit)!r}")
        if len(labels) != 1:
            out.append(f"{unit} has English labels {labels}, not one")
    return out


def file_graph() -> rdflib.Graph:
    return rdflib.Graph().parse(ONTOLOGY_FILE)


def test_every_number_of_the_ontology_has_a_qudt_unit_with_its_symbol():
    g = file_graph()
    assert len(set(g.subjects(RDFS.range, XSD.double))) >= len(PAPER_UNITS)
    assert unit_problems(g) == []


def test_a_new_number_without_a_unit_is_named():
    g = file_graph()
    g.add((CASSIA.temperature, RDF.type, OWL.DatatypeProperty))
    g.add((CASSIA.temperature, RDFS.range, XSD.double))
    g.add((CASSIA.payload, QUDT.hasUnit, UNIT.GM))  # a second unit, with no symbol
    problems = unit_problems(g)
    assert any(str(CASSIA.temperature) in p and "not one" in p for p in problems)
    assert any(str(CASSIA.payload) in p and "not one" in p for p in problems)


def test_the_units_are_the_papers_and_the_ones_the_comments_name():
    g = file_graph()
    for name, unit in PAPER_UNITS.items():
        assert g.value(CASSIA[name], QUDT.hasUnit) == UNIT[unit], name
    for prop, unit in g.subject_objects(QUDT.hasUnit):
        # "Gamma_max, N m (Table 2, p6)": the comment writes the symbol's dot as a space
        symbol = str(g.value(unit, QUDT.symbol)).replace("\u00b7", " ")
        comment = str(g.value(prop, RDFS.comment))
        assert re.search(r"(?<![\w/])%s(?![\w/])" % re.escape(symbol), comment), (prop, comment)


def test_the_clients_find_a_fields_property_as_crud_maps_it():
    """The web page and the CLI name a record's field's property by its snake_case (and know
    the vector fields' parts): that is how ontology/crud.py maps every number."""
    kinds = [k["fields"] for k in crud.KINDS.values()] + [crud.TASK_FIELDS]
    vectors = {}
    for fields in kinds:
        for field, (pred, vtype) in fields.items():
            if vtype == "float":
                assert pred == CASSIA[client_units._property_of(field)], field
            if vtype.startswith("vec3:"):
                vectors[field] = tuple(vtype[len("vec3:"):].split(","))
    assert vectors == client_units.VECTORS
    js = (ONTOLOGY_FILE.parents[1] / "clients" / "web" / "units.js").read_text()
    for field, parts in vectors.items():
        assert f"{field}: [{', '.join(f'{p!r}'.replace(chr(39), chr(34)) for p in parts)}]" in js


def test_the_clients_query_answers_every_number_with_its_symbol():
    kb = KnowledgeBase.open(None, seed=False)
    try:
        rows = {(str(p), str(s)) for p, s in kb.query(client_units.QUERY)}
    finally:
        kb.close()
    g = file_graph()
    assert rows == {(str(p), QUDT_SYMBOLS[u]) for p, u in g.subject_objects(QUDT.hasUnit)}


def store_graph(kb) -> rdflib.Graph:
    return kb.query("CONSTRUCT { ?s ?p ?o } WHERE { GRAPH <%s> { ?s ?p ?o } }" % ONTOLOGY_GRAPH,
                    await_inference=False).graph


def make_1_2_store(path, monkeypatch, *, with_base: bool) -> None:
    """A store as ontology 1.2 made it, with a triple of its user's; ``with_base=False``: as
    it was before stores kept the file they took (the merge base)."""
    old = rdflib.Graph().parse(ONE_TWO)
    assert str(old.value(ONT, OWL.versionInfo)) == "1.2"
    assert not list(old.subject_objects(QUDT.hasUnit))
    with monkeypatch.context() as m:
        m.setattr(opening, "ONTOLOGY_FILE", ONE_TWO)
        kb = KnowledgeBase.open(path, seed=False)
    try:
        kb.add_triples([(CASSIA.mass, RDFS.seeAlso, URIRef("http://example.org/scales"))],
                       graph=ONTOLOGY_GRAPH)
        if not with_base:
            with kb.transaction():
                kb._db.execute(f"DELETE FROM {upgrade.BASE_TABLE}")
        g = store_graph(kb)
        assert str(g.value(ONT, OWL.versionInfo)) == "1.2"
        assert not list(g.subject_objects(QUDT.hasUnit))
        assert upgrade.step_name("http://cassia.dev/ont/1.2") in setup.done(kb._db)
    finally:
        kb.close()


def assert_upgraded(path) -> None:
    kb = KnowledgeBase.open(path, seed=False)
    try:
        g = store_graph(kb)
        assert str(g.value(ONT, OWL.versionInfo)) == "1.3"
        assert unit_problems(g) == []
        assert g.value(CASSIA.maxWristTorque, QUDT.hasUnit) == UNIT["N-M"]
        assert (CASSIA.mass, RDFS.seeAlso, URIRef("http://example.org/scales")) in g  # theirs
        assert set(file_graph()) <= set(g)
    finally:
        kb.close()


def test_a_store_made_with_ontology_1_2_gets_the_units(tmp_path, monkeypatch):
    path = tmp_path / "kb.sqlite3"
    make_1_2_store(path, monkeypatch, with_base=True)
    assert_upgraded(path)


def test_a_1_2_store_older_than_the_merge_base_gets_the_units(tmp_path, monkeypatch):
    """A store made with 1.2 before stores kept the file as they took it merges against the
    shipped copy of 1.2 (ontology/versions/cassia-1.2.ttl); without it, it got only the
    labels and comments of terms it had: no unit at all."""
    path = tmp_path / "kb.sqlite3"
    make_1_2_store(path, monkeypatch, with_base=False)
    assert_upgraded(path)


def test_a_1_1_store_gets_the_axioms_of_1_2_and_the_units_of_1_3(tmp_path, monkeypatch):
    """No store of 1.1 kept a merge base (stores kept it from 1.2 on): it merges against the
    shipped copy of 1.1; without it, it got only labels and comments, so never 1.2's
    disjointness or transitive partOf, nor 1.3's units."""
    one_one = upgrade.VERSIONS_DIR / "cassia-1.1.ttl"
    path = tmp_path / "kb.sqlite3"
    with monkeypatch.context() as m:
        m.setattr(opening, "ONTOLOGY_FILE", one_one)
        kb = KnowledgeBase.open(path, seed=False)
    try:
        with kb.transaction():
            kb._db.execute(f"DELETE FROM {upgrade.BASE_TABLE}")
        g = store_graph(kb)
        assert str(g.value(ONT, OWL.versionInfo)) == "1.1"
        assert (CASSIA.partOf, RDF.type, OWL.TransitiveProperty) not in g
    finally:
        kb.close()
    kb = KnowledgeBase.open(path, seed=False)
    try:
        g = store_graph(kb)
        assert str(g.value(ONT, OWL.versionInfo)) == "1.3"
        assert unit_problems(g) == []
        assert (CASSIA.partOf, RDF.type, OWL.TransitiveProperty) in g
        assert set(file_graph()) <= set(g)
    finally:
        kb.close()
