"""Differential test of the SPARQL read path: every query of a SPARQL 1.1 corpus answers on the
seeded kitchen as plain rdflib answers over an exported copy of the same quads, whichever
engine the knowledge base picks (owlready2's SQL or rdflib over the quadstore); where rdflib
itself strays from SPARQL 1.1, the expected answer is written out by hand.

Solutions compare as multisets of variable -> term maps (in order under ORDER BY); LIMIT
without ORDER BY and REDUCED allow what SPARQL allows (any subset of that size; any count
between DISTINCT's and the full one); fresh blank nodes compare by their pattern only.
"""
from __future__ import annotations

from collections import Counter

import pytest
from rdflib import BNode, Dataset
from rdflib.compare import isomorphic

import ontology.sparql as ksparql
from ontology import INSTANCES_GRAPH, STATE_GRAPH, KnowledgeBase

C = "http://cassia.dev/ont#"
D = "http://cassia.dev/data#"
P = (f"PREFIX c: <{C}> PREFIX d: <{D}> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> "
     "PREFIX xsd: <http://www.w3.org/2001/XMLSchema#> PREFIX owl: <http://www.w3.org/2002/07/owl#> "
     "PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>\n")

# Realistic additions to the kitchen: labels in several languages, typed values, times with
# and without a time zone, and one fact asserted in two graphs (instances and state).
EXTRA = P + f"""INSERT DATA {{
  d:fridge rdfs:label "Kühlschrank"@de, "fridge"@en, "frigo"@fr-BE .
  d:milk c:mass "1.03"^^xsd:decimal ; c:note "keep cold"^^xsd:string .
  d:sugar c:mass "1"^^xsd:integer ; c:bestBefore "2027-01-01T00:00:00Z"^^xsd:dateTime .
  d:milk c:bestBefore "2026-12-20T09:00:00+02:00"^^xsd:dateTime .
  d:pasta c:bestBefore "2028-06-30T12:00:00"^^xsd:dateTime .
  d:milk c:partOf d:fridge_shelf .
  GRAPH <{STATE_GRAPH}> {{ d:milk c:partOf d:fridge_shelf . d:fridge c:doorState "closed" }}
}}"""

CORPUS = [
    # REGEX, strings, language tags, datatypes
    'SELECT ?s ?l WHERE { ?s rdfs:label ?l FILTER REGEX(?l, "^fridge") }',
    'SELECT ?s ?l WHERE { ?s rdfs:label ?l FILTER REGEX(?l, "ARM", "i") }',
    'SELECT ?s WHERE { ?s rdfs:label ?l FILTER REGEX(STR(?s), "cupboard_", "i") }',
    "SELECT (STR(?l) AS ?t) (LANG(?l) AS ?g) (DATATYPE(?l) AS ?dt) "
    "WHERE { d:fridge rdfs:label ?l }",
    'SELECT ?l WHERE { d:fridge rdfs:label ?l FILTER(LANGMATCHES(LANG(?l), "fr")) }',
    'SELECT ?s WHERE { ?s rdfs:label "fridge"@EN }',
    'SELECT ?s WHERE { ?s rdfs:label "fridge" }',
    'SELECT ?s WHERE { ?s c:note "keep cold" }',
    'SELECT ?s ?l WHERE { ?s rdfs:label ?l FILTER STRSTARTS(?l, "fridge") }',
    'SELECT ?s ?l WHERE { ?s rdfs:label ?l FILTER CONTAINS(LCASE(?l), "arm") }',
    "SELECT (SUBSTR(?l, 2, 3) AS ?x) (UCASE(?l) AS ?u) (STRLEN(?l) AS ?n) "
    '(REPLACE(?l, "e", "E") AS ?r) WHERE { d:fridge rdfs:label ?l }',
    # numbers: type promotion, functions, term equality in patterns
    "SELECT ?s (?m * 2 AS ?d) (DATATYPE(?m + 1) AS ?t) WHERE { ?s c:mass ?m }",
    "SELECT ?s (ROUND(?m) AS ?r) (CEIL(?m) AS ?c) (ABS(-?m) AS ?a) WHERE { ?s c:mass ?m }",
    "SELECT ?s WHERE { ?s c:mass 1 }",
    "SELECT ?s ?m WHERE { ?s c:mass ?m FILTER(?m = 1) }",
    "SELECT (1.0/4 AS ?y) (2/4 AS ?z) (DATATYPE(2/4) AS ?zt) WHERE {}",
    # dateTime
    'SELECT ?s WHERE { ?s c:bestBefore ?t FILTER(?t > "2026-12-31T00:00:00Z"^^xsd:dateTime) }',
    "SELECT ?s (YEAR(?t) AS ?y) (HOURS(?t) AS ?h) (TZ(?t) AS ?z) WHERE { ?s c:bestBefore ?t }",
    "SELECT (COUNT(?t) AS ?n) WHERE { ?s c:eventTime ?t "
    'FILTER(?t > "2000-01-01T00:00:00Z"^^xsd:dateTime) }',
    # BOUND / COALESCE / IF, OPTIONAL, MINUS, NOT EXISTS, UNION
    "SELECT ?s ?l WHERE { ?s a c:Device OPTIONAL { ?s c:doorState ?l } FILTER(!BOUND(?l)) }",
    'SELECT ?s (COALESCE(?l, "none") AS ?x) (IF(BOUND(?l), 1, 0) AS ?b) '
    "WHERE { ?s a c:Device OPTIONAL { ?s c:doorState ?l } }",
    'SELECT ?s ?l WHERE { ?s a c:Robot OPTIONAL { ?s rdfs:label ?l FILTER(LANG(?l) = "de") } }',
    "SELECT ?s WHERE { ?s a c:Device MINUS { ?s c:doorState ?x } }",
    "SELECT ?s WHERE { ?s a c:Device FILTER NOT EXISTS { ?s c:doorState ?x } }",
    "SELECT ?s ?o WHERE { { ?s c:doorState ?o } UNION { ?s c:deviceState ?o } }",
    "SELECT ?s ?x WHERE { { ?s a c:Robot } UNION { ?x a c:Fridge } }",
    "SELECT ?s ?c ?x WHERE { { ?s a c:Robot } UNION { ?x a c:Fridge } ?s c:hasCapability ?c }",
    "SELECT ?s ?c WHERE { { ?s a c:Robot } UNION { ?s a c:Fridge } ?s c:hasCapability ?c }",
    # plain patterns (the native engine's share) and property paths
    "SELECT ?a WHERE { ?a a c:RobotArm }",
    "SELECT * WHERE { ?s a c:Robot . ?s c:hasCapability ?c }",
    "SELECT ?x WHERE { [] c:partOf ?x }",
    "SELECT ?x ?y WHERE { ?x ^c:partOf ?y }",
    "SELECT ?s ?v WHERE { ?s c:doorState ?v }",
    "SELECT DISTINCT ?x WHERE { ?x c:partOf ?y }",
    "SELECT ?y WHERE { d:milk c:partOf* ?y }",
    "SELECT ?x WHERE { ?x c:partOf+ d:fridge }",
    "SELECT ?x WHERE { d:fridge_shelf c:partOf? ?x }",
    "SELECT ?x ?y WHERE { ?x c:hasStep/c:actsOn ?y }",
    "SELECT ?x ?y WHERE { ?x c:partOf|c:atLocation ?y }",
    "SELECT ?x WHERE { d:milk c:partOf*/c:partOf ?x }",
    "SELECT ?x WHERE { ?x (c:partOf|^c:partOf)+ d:fridge }",
    "SELECT ?x WHERE { c:Fridge rdfs:subClassOf+ ?x }",
    "SELECT ?x ?t WHERE { ?x a ?t . ?t rdfs:subClassOf+ c:Device }",
    "SELECT ?x WHERE { d:fridge ^(c:partOf+) ?x }",
    "SELECT ?s WHERE { ?s c:hasCapability/rdfs:subClassOf* c:Operation }",
    "SELECT ?x ?y WHERE { ?x !rdf:type ?y . ?x a c:Fridge }",
    "SELECT ?c WHERE { ?c a c:Robot . c:Robot c:hasNextStep* d:milk }",
    "SELECT DISTINCT ?b ?c WHERE { ?b a/rdfs:subClassOf* ?c }",
    "SELECT ?a ?b WHERE { { ?c rdf:type ?a } UNION { ?c c:hasStep ?b } }",
    "SELECT * WHERE { { ?s c:doorState ?o } UNION { ?d c:deviceState ?v } }",
    "SELECT ?c ?b WHERE { { ?c rdf:type c:Robot } UNION { ?c c:hasStep/c:actsOn ?b } }",
    # aggregates, subqueries, VALUES, BIND
    "SELECT ?a (COUNT(DISTINCT ?c) AS ?n) WHERE { ?a c:hasCapability ?c } GROUP BY ?a "
    "HAVING (COUNT(DISTINCT ?c) > 3)",
    "SELECT ?a (SAMPLE(?c) AS ?x) WHERE { ?a c:hasCapability ?c FILTER(?a = d:fridge) } "
    "GROUP BY ?a",
    'SELECT (GROUP_CONCAT(?l; SEPARATOR="|") AS ?x) WHERE { d:fridge rdfs:label ?l '
    'FILTER(LANG(?l) = "de") }',
    "SELECT (MIN(?m) AS ?lo) (MAX(?m) AS ?hi) (SUM(?m) AS ?sm) (AVG(?m) AS ?av) "
    "WHERE { ?s c:mass ?m }",
    "SELECT (COUNT(*) AS ?n) (SUM(?m) AS ?sm) WHERE { ?s c:nosuch ?m }",
    "SELECT ?s ?n WHERE { { SELECT ?s (COUNT(?c) AS ?n) WHERE { ?s c:hasCapability ?c } "
    "GROUP BY ?s } FILTER(?n > 4) }",
    "SELECT ?x WHERE { VALUES ?x { d:fridge d:milk 1 } ?x ?p ?o }",
    "SELECT ?x ?y WHERE { VALUES (?x ?y) { (d:fridge UNDEF) (UNDEF 2) } }",
    "SELECT ?s ?z WHERE { ?s c:mass ?m BIND(?m * 10 AS ?z) FILTER(?z > 5) }",
    # ORDER BY (unbound first, mixed types), LIMIT / OFFSET
    "SELECT ?s ?m WHERE { ?s a c:Item OPTIONAL { ?s c:mass ?m } } ORDER BY ?m ?s",
    "SELECT ?s ?m WHERE { ?s a c:Item OPTIONAL { ?s c:mass ?m } } ORDER BY DESC(?m) ?s",
    "SELECT ?s ?v WHERE { ?s c:mass|c:doorState|c:bestBefore ?v } ORDER BY ?v ?s",
    "SELECT ?s WHERE { ?s a c:Item } ORDER BY ?s LIMIT 3 OFFSET 2",
    "SELECT ?s WHERE { ?s a c:Robot } LIMIT 2 OFFSET 1",
    "SELECT ?x ?y WHERE { ?x c:partOf ?y } LIMIT 4",
    "SELECT DISTINCT ?c WHERE { ?a c:hasCapability ?c } LIMIT 3",
    "SELECT REDUCED ?t WHERE { ?s a ?t }",
    # other query forms
    'ASK { d:fridge c:doorState "closed" }',
    "ASK { d:fridge a/rdfs:subClassOf* c:Device }",
    "ASK { c:Fridge rdfs:subClassOf+ c:Fridge }",
    "CONSTRUCT { ?s c:partOf ?o } WHERE { ?s c:partOf+ ?o }",
    "CONSTRUCT WHERE { d:milk ?p ?o }",
    "DESCRIBE d:milk",
    "SELECT ?s (BNODE() AS ?b) WHERE { ?s a c:Robot }",
]


@pytest.fixture(scope="module")
def kb_and_oracle():
    kb = KnowledgeBase.open(None, reasoner="owlrl")
    kb.update(EXTRA)
    oracle = Dataset(default_union=True)
    for g, s, p, o in kb.query("SELECT ?g ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }"):
        oracle.graph(g).add((s, p, o))
    yield kb, oracle
    kb.close()


def _cell(term) -> str:
    return "_:" if isinstance(term, BNode) else term.n3()


def _solutions(result) -> list[frozenset]:
    return [frozenset((str(v), _cell(t)) for v, t in row.items()) for row in result.bindings]


def _check(query: str, got, oracle) -> None:
    want = oracle.query(P + query)
    assert got.type == want.type
    if want.type == "ASK":
        assert got.askAnswer is want.askAnswer
        return
    if want.type in ("CONSTRUCT", "DESCRIBE"):
        assert len(got.graph) > 0 and isomorphic(got.graph, want.graph)
        return
    g, w = _solutions(got), _solutions(want)
    upper = query.upper()
    if "ORDER BY" in upper:
        assert g == w
    elif "LIMIT" in upper:  # as many solutions, each one of the query without LIMIT/OFFSET
        full = oracle.query(P + query[:upper.index("LIMIT")])
        assert len(g) == len(w) and not Counter(g) - Counter(_solutions(full))
    elif "REDUCED" in upper:  # between DISTINCT's solutions and all of them
        full = oracle.query(P + query.replace("REDUCED", ""))
        assert set(g) == set(w) and not Counter(g) - Counter(_solutions(full))
    else:
        assert Counter(g) == Counter(w)


@pytest.mark.parametrize("query", CORPUS)
def test_answers_as_rdflib_over_a_copy(kb_and_oracle, query):
    kb, oracle = kb_and_oracle
    _check(query, kb.query(P + query, timeout_s=60), oracle)


def _column(kb, query: str) -> list[str]:
    return sorted(str(row[0]) for row in kb.query(P + query, timeout_s=60))


def test_fresh_blank_nodes_differ_per_solution(kb_and_oracle):
    kb, _ = kb_and_oracle
    rows = list(kb.query(P + "SELECT ?s (BNODE() AS ?b) WHERE { ?s a c:Robot }"))
    assert len(rows) > 1 and all(isinstance(b, BNode) for _, b in rows)
    assert len({b for _, b in rows}) == len(rows)


def test_triple_in_two_graphs_is_one_solution(kb_and_oracle):
    """The union default graph is an RDF merge: milk partOf fridge_shelf, stored in instances
    and in state, is one triple (owlready2's SQL matched each quad: two solutions)."""
    kb, _ = kb_and_oracle
    graphs = _column(kb, "SELECT ?g WHERE { GRAPH ?g { d:milk c:partOf d:fridge_shelf } }")
    assert graphs == sorted([INSTANCES_GRAPH, STATE_GRAPH])
    assert _column(kb, "SELECT ?x WHERE { ?x c:partOf d:fridge_shelf }") == [D + "milk"]
    assert _column(kb, "SELECT ?o WHERE { d:fridge c:doorState ?o }") == ["closed"]
    assert _column(kb, "SELECT ?x WHERE { d:milk c:partOf*/c:partOf ?x }") == \
        [D + "fridge", D + "fridge_shelf"]


def test_distinct_patterns_still_take_the_native_path(kb_and_oracle, monkeypatch):
    """The duplicate check keeps plain patterns native where it can: DISTINCT, or no triple
    of the query's predicates in two graphs."""
    kb, _ = kb_and_oracle
    answered = []
    real = ksparql.native_result
    monkeypatch.setattr(ksparql, "native_result", lambda *a: answered.append(1) or real(*a))
    assert _column(kb, "SELECT DISTINCT ?x WHERE { ?x c:partOf d:fridge_shelf }") == \
        [D + "milk"]
    assert len(_column(kb, "SELECT ?a WHERE { ?a a c:RobotArm }")) > 0
    assert len(answered) == 2
    _column(kb, "SELECT ?x WHERE { ?x c:partOf d:fridge_shelf }")
    assert len(answered) == 2  # the duplicated partOf triple: rdflib answered


def test_one_or_more_path_over_a_cycle_ends(kb_and_oracle):
    """Equivalent classes are subclasses of each other: owlready2's SQL for ``p+`` counted
    steps around that cycle until the time limit (a 503 at the endpoint)."""
    kb, _ = kb_and_oracle
    supers = _column(kb, "SELECT ?x WHERE { c:Fridge rdfs:subClassOf+ ?x }")
    assert len(supers) == len(set(supers))
    assert {C + "Fridge", C + "Device", "http://www.ease-crc.org/ont/SOMA.owl#Refrigerator"} \
        <= set(supers)
    kb.update(P + "INSERT DATA { d:loop_a c:partOf d:loop_b . d:loop_b c:partOf d:loop_a }")
    try:
        assert _column(kb, "SELECT ?x WHERE { d:loop_a c:partOf+ ?x }") == \
            [D + "loop_a", D + "loop_b"]
    finally:
        kb.update(P + "DELETE DATA { d:loop_a c:partOf d:loop_b . d:loop_b c:partOf d:loop_a }")


def test_inverse_of_a_grouped_path(kb_and_oracle):
    kb, _ = kb_and_oracle  # milk partOf fridge_shelf partOf fridge
    assert _column(kb, "SELECT ?x WHERE { d:fridge ^(c:partOf+) ?x }") == \
        [D + "fridge_shelf", D + "milk"]


def test_union_joined_where_a_branch_leaves_a_variable_unbound(kb_and_oracle):
    """A solution of ``{ ?x a c:Fridge }`` has no ?s, so it joins every capability triple."""
    kb, _ = kb_and_oracle
    query = "SELECT ?s ?c WHERE { { ?s a c:Robot } UNION { ?x a c:Fridge } ?s c:hasCapability ?c }"
    robots = len(list(kb.query(P + "SELECT * WHERE { ?s a c:Robot ; c:hasCapability ?c }")))
    every = len(list(kb.query(P + "SELECT * WHERE { ?s c:hasCapability ?c }")))
    fridges = len(list(kb.query(P + "SELECT * WHERE { ?x a c:Fridge }")))
    assert robots > 0 and fridges == 1
    assert len(list(kb.query(P + query))) == robots + every * fridges


@pytest.mark.parametrize("query", [
    "SELECT ?x WHERE { c:Fridge owl:equivalentClass* ?x }",
    "SELECT ?x WHERE { c:Fridge owl:equivalentClass* ?x FILTER(isIRI(?x)) }",  # rdflib's path
    "SELECT ?x WHERE { ?x owl:equivalentClass* c:Fridge FILTER(isIRI(?x)) }",
])
def test_zero_or_more_path_answers_a_node_once(kb_and_oracle, query):
    """A path's solutions are a set (SPARQL 1.1 §18.4): rdflib answered the start node twice
    when the path led back to it."""
    kb, _ = kb_and_oracle
    assert _column(kb, query) == [C + "Fridge", "http://www.ease-crc.org/ont/SOMA.owl#Refrigerator"]


def test_regex_without_flags_and_bnode_are_answered(kb_and_oracle):
    """owlready2's engine fails on REGEX without flags and on BNODE() in a read; neither
    reaches it (a FILTER or BIND goes to rdflib)."""
    kb, _ = kb_and_oracle
    labels = _column(kb, "SELECT ?l WHERE { d:fridge rdfs:label ?l }")
    got = _column(kb, 'SELECT ?l WHERE { d:fridge rdfs:label ?l FILTER REGEX(?l, "^f") }')
    assert got == [label for label in labels if label.startswith("f")]
    assert len(got) >= 2 and len(labels) > len(got)
    (b,), = kb.query(P + "SELECT (BNODE() AS ?b) WHERE {}")
    assert isinstance(b, BNode)


def _count(kb, query: str) -> int:
    return len(list(kb.query(P + query, timeout_s=60)))


def test_pattern_of_constants_only_is_tested(kb_and_oracle):
    """``c:Robot c:hasNextStep* d:milk`` does not hold; owlready2 took it as true."""
    kb, _ = kb_and_oracle
    assert kb.query(P + "ASK { c:Robot c:hasNextStep* d:milk }").askAnswer is False
    assert _count(kb, "SELECT ?c WHERE { ?c a c:Robot . c:Robot c:hasNextStep* d:milk }") == 0
    assert _count(kb, "SELECT ?c WHERE { ?c a c:Robot . d:milk c:partOf* d:fridge }") == \
        _count(kb, "SELECT ?c WHERE { ?c a c:Robot }") > 0


def test_repeated_path_between_two_variables(kb_and_oracle):
    """owlready2's SQL for ``?b a/rdfs:subClassOf* ?c`` reached only classes used as types
    (here: not owl:Thing, the superclass of every class)."""
    kb, _ = kb_and_oracle
    unit = "http://qudt.org/vocab/unit/SEC"
    bound = _column(kb, f"SELECT ?c WHERE {{ <{unit}> a/rdfs:subClassOf* ?c }}")
    assert "http://www.w3.org/2002/07/owl#Thing" in bound
    rows = kb.query(P + "SELECT DISTINCT ?b ?c WHERE { ?b a/rdfs:subClassOf* ?c }")
    assert sorted(str(c) for b, c in rows if str(b) == unit) == bound


@pytest.mark.parametrize("select", ["?a ?b", "*"])
def test_union_of_branches_binding_different_variables(kb_and_oracle, select):
    """owlready2 answered only the second branch's solutions (``SELECT ?a ?b``), or only
    some of the variables (``SELECT *``)."""
    kb, _ = kb_and_oracle
    result = kb.query(P + f"SELECT {select} WHERE {{ {{ ?c rdf:type ?a }} UNION "
                      "{ ?c c:hasStep ?b } }")
    assert {str(v) for v in result.vars} >= {"a", "b"}
    assert len(list(result)) == _count(kb, "SELECT * WHERE { ?c a ?a }") + \
        _count(kb, "SELECT * WHERE { ?c c:hasStep ?b }")


def test_bnode_of_a_string_is_one_per_solution(kb_and_oracle):
    """SPARQL 1.1 §17.4.2.9: the same blank node for the same string within one solution, a
    different one in every other solution (rdflib kept one for the whole query)."""
    kb, _ = kb_and_oracle
    rows = list(kb.query(P + 'SELECT ?s (BNODE("x") AS ?b) (BNODE("x") AS ?b2) '
                         '(BNODE("y") AS ?y) WHERE { ?s a c:Robot }'))
    assert len(rows) > 1
    assert all(b == b2 and b != y for _, b, b2, y in rows)
    assert len({b for _, b, _, _ in rows}) == len(rows)
