"""The fast parser of INSERT DATA / DELETE DATA (ontology.sparql_data) against rdflib's: the
same algebra and the same store for everything it takes, rdflib's parser for anything else."""
from __future__ import annotations

import time

import pytest
from rdflib import Literal

import ontology.sparql as ksparql
from ontology import INFERRED_GRAPH, INSTANCES_GRAPH, STATE_GRAPH, KnowledgeBase
from ontology.errors import KnowledgeError, SparqlSyntaxError, UpdateTooLarge
from ontology.sparql_data import DataSyntaxError, parse_data_update

EX = "http://example.org/fast#"
P = f"PREFIX ex: <{EX}>\nPREFIX xsd: <http://www.w3.org/2001/XMLSchema#>\n"

# Each is applied in turn to two stores, fast and slow; they must stay identical.
CASES = [
    P + 'INSERT DATA { ex:a ex:p "plain", "en"@en, "US"@en-US, "typed"^^xsd:token, '
        '"7"^^xsd:integer, "x"^^<http://example.org/dt> ; ex:q ex:b , ex:c . }',
    P + "INSERT DATA { ex:n ex:v 1, 007, 1.5, .5, 1e3, 2.5E-2, +2, +1.5, -3, -1e3, "
        "true, false, TRUE }",
    P + r'INSERT DATA { ex:s ex:p "tab\there \"quoted\" back\\slash \n new\rline\b\f", '
        r"'single \'q\'', '''long 'one'" + "\nline two''', \"\"\"long \"dq\" x\"\"\" }",
    P + r'INSERT DATA { ex:u ex:p "caf\u00e9 \U0001F600 ☕ 日本語 ß", "\u0041BC"@de }',
    P + "INSERT DATA { ex:a.b ex:p ex:c.d. ex:e ex:p 1. ex:f ex:p 1.5. ex:g ex:p ex:%41 ; "
        "a ex:Class ; rdfs:label 'default prefixes, as rdflib' . }",
    "BASE <http://example.org/base/dir/>\nPREFIX r: <rel/>\nINSERT DATA { <x> <p> <../y#z> . "
    "r:a <p> <urn:abs> ; <p> \"d\"^^<dt> . <http://h/x:y> <p> <#frag> }",
    P + f"INSERT DATA {{ ex:d ex:p 1 . GRAPH <{STATE_GRAPH}> {{ ex:s ex:p 'state' ; ex:q 2 }} "
        f"GRAPH <{INSTANCES_GRAPH}> {{ ex:i ex:p 'inst' }} . ex:d2 ex:p 2 "
        f"GRAPH <{STATE_GRAPH}> {{ ex:s2 ex:p 'more' }} GRAPH <{INSTANCES_GRAPH}> {{ }} }}",
    P + "INSERT DATA { ex:x ex:p 1 } ;\nPREFIX e2: <http://example.org/two#>\n"
        "insert data { e2:y e2:p 'two' . ex:x ex:p 'still bound' } ; "
        "DELETE DATA { ex:x ex:p 1 } ;",
    P + "# a comment\nINSERT DATA { # inside\n ex:c ex:p ex:o . . ex:c ex:q ex:o ;; ex:r 'r' ; "
        "}  # after",
    P + "INSERT DATA { _:b1 ex:p 'bnode' . _:b1 ex:q _:b2 . ex:z ex:p _:b2 }",
    P + f"INSERT DATA {{ GRAPH <{INFERRED_GRAPH}> {{ ex:inf ex:p 'the store allows it' }} }}",
    P + f"DELETE DATA {{ ex:a ex:p \"plain\" , \"en\"@en ; ex:q ex:b . "
        f"GRAPH <{STATE_GRAPH}> {{ ex:s ex:p 'state' }} ex:n ex:v 1.5, true, 1e3 }}",
    P + "DELETE DATA { GRAPH <http://example.org/no-such-graph> { ex:a ex:q ex:c } }",
]
# Refused by the store or by rdflib's translation: the same error both ways, nothing changes.
FAILING = [
    P + "INSERT DATA { ex:ok ex:p 1 } ; "
        "INSERT DATA { GRAPH <http://example.org/no-such-graph> { ex:a ex:p 2 } }",
    P + "INSERT DATA { ex:a ex:p nope:x }",
    "INSERT DATA { <http://a> <http://p> -1.5 }",  # rdflib cannot negate a decimal
    P + "INSERT DATA { ex:a ex:p 1 . ex:b }",
]


def _dump(kb: KnowledgeBase) -> list:
    rows = kb.query("SELECT ?g ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }")
    return sorted((tuple(r) for r in rows), key=lambda r: tuple(x.n3() for x in r))


def _algebra(update) -> list:
    return [(op.name, list(op.triples), {g: list(t) for g, t in op.quads.items()})
            for op in update.algebra]


@pytest.fixture(scope="module")
def kbs():
    fast, slow = KnowledgeBase.open(None, seed=False), KnowledgeBase.open(None, seed=False)
    yield fast, slow
    fast.close()
    slow.close()


def _slow_update(kb, text, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(ksparql, "parse_data_update", lambda _text: None)
        kb.update(text)


@pytest.mark.parametrize("text", CASES)
def test_fast_and_slow_paths_agree(kbs, text, monkeypatch):
    fast_kb, slow_kb = kbs
    parsed = parse_data_update(text)
    assert parsed is not None, "the fast path should take this"
    assert _algebra(parsed) == _algebra(ksparql.parse_update_slow(text))
    fast_kb.update(text)
    _slow_update(slow_kb, text, monkeypatch)
    assert _dump(fast_kb) == _dump(slow_kb)


@pytest.mark.parametrize("text", FAILING)
def test_refusals_are_the_same(kbs, text, monkeypatch):
    fast_kb, slow_kb = kbs
    before = _dump(fast_kb)
    with pytest.raises(KnowledgeError) as slow_err:
        _slow_update(slow_kb, text, monkeypatch)
    with pytest.raises(KnowledgeError) as fast_err:
        fast_kb.update(text)
    assert str(fast_err.value) == str(slow_err.value)
    assert fast_err.value.term == slow_err.value.term
    assert _dump(fast_kb) == before == _dump(slow_kb)


def test_values_land_as_written(kbs):
    kb = kbs[0]
    rows = {(str(r[0]), r[1]) for r in kb.query(f"SELECT ?p ?o WHERE {{ <{EX}u> ?p ?o }}")}
    assert (f"{EX}p", Literal("café \U0001F600 ☕ 日本語 ß")) in rows
    assert (f"{EX}p", Literal("ABC", lang="de")) in rows
    got = kb.query(f"SELECT ?o WHERE {{ GRAPH <{STATE_GRAPH}> {{ <{EX}s2> <{EX}p> ?o }} }}")
    assert [str(r[0]) for r in got] == ["more"]


@pytest.mark.parametrize("text", [
    "INSERT DATA { ?s <http://p> <http://o> }",
    "INSERT DATA { GRAPH ?g { <http://s> <http://p> <http://o> } }",
    "INSERT DATA { <http://s> <http://p> [ <http://q> 1 ] }",
    "INSERT DATA { <http://s> <http://p> ( 1 2 ) }",
    "DELETE DATA { _:b <http://p> <http://o> }",
    "INSERT { <http://s> <http://p> <http://o> } WHERE { }",
    "DELETE WHERE { ?s ?p ?o }",
    "LOAD <http://example.org/x>",
    "CLEAR GRAPH <http://example.org/x>",
    "INSERT DATA { <http://s> <http://p> 1 } ; DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }",
    "INSERT DATA { 'literal' <http://p> <http://o> }",
    "PREFIX graph: <http://g/> INSERT DATA { graph:s graph:p graph:o }",
    r"PREFIX e: <http://e/> INSERT DATA { e:a\-b e:p e:o }",
    "", "  # only a comment\n",
    "SELECT * WHERE { ?s ?p ?o }",
])
def test_anything_else_goes_to_rdflib(text):
    assert parse_data_update(text) is None


@pytest.mark.parametrize("text", [
    'INSERT DATA { <http://a> <http://b> "unterminated }',
    "INSERT DATA { <http://a> <http://b> <http://c> ",
    "INSERT DATA { <http://a> <http://b c> <http://d> }",
    "INSERT DATA { <http://a> <http://b> <http://c> <http://d> <http://e> <http://f> }",
    "INSERT DATA { <http://a> <http://b> <http://c> } garbage",
    'INSERT DATA { <http://a> <http://b> "x"@ }',
])
def test_small_syntax_errors_keep_rdflib_messages(text):
    with pytest.raises(DataSyntaxError):
        parse_data_update(text)
    with pytest.raises(SparqlSyntaxError) as slow:
        ksparql.parse_update_slow(text)
    with pytest.raises(SparqlSyntaxError) as fast:
        ksparql.parse_update(text)
    assert str(fast.value) == str(slow.value)


def _bulk(n: int, graph: str = STATE_GRAPH) -> str:
    lines = [f'<{EX}s{i % 101}> <{EX}p{i % 7}> "value {i} é"@en .' if i % 3 == 0 else
             f"<{EX}s{i % 101}> <{EX}p{i % 7}> {i} ." if i % 3 == 1 else
             f"<{EX}s{i % 101}> <{EX}p{i % 7}> <{EX}o{i}> ." for i in range(n)]
    return f"INSERT DATA {{ GRAPH <{graph}> {{\n" + "\n".join(lines) + "\n} }"


def test_big_syntax_error_is_reported_fast_with_its_place():
    text = _bulk(3000).replace(f'"value 2997 é"@en', '"value 2997 é', 1)
    assert len(text) > ksparql.FAST_ERRORS_FROM_CHARS
    t0 = time.perf_counter()
    with pytest.raises(SparqlSyntaxError) as err:
        ksparql.parse_update(text)
    assert time.perf_counter() - t0 < 5
    assert "line 2999" in str(err.value) and "string" in str(err.value)
    assert err.value.term.startswith('"value 2997')


def test_slow_max_chars_refuses_only_what_the_fast_path_does_not_take():
    data = _bulk(200)
    assert ksparql.parse_update(data, slow_max_chars=100) is not None
    other = "INSERT { <http://a> <http://b> <http://c> } WHERE { }" + " " * 200
    with pytest.raises(UpdateTooLarge):
        ksparql.parse_update(other, slow_max_chars=100)


def test_twenty_thousand_triples_in_seconds():
    kb = KnowledgeBase.open(None, seed=False)
    try:
        before = kb.count(STATE_GRAPH)
        text = _bulk(20_000)
        t0 = time.perf_counter()
        kb.update(text, timeout_s=60)
        elapsed = time.perf_counter() - t0
        assert kb.count(STATE_GRAPH) - before == 20_000
        assert elapsed < 60, elapsed  # about 1-2 s; rdflib's parser alone: far over an hour
        kb.update(text.replace("INSERT DATA", "DELETE DATA", 1), timeout_s=60)
        assert kb.count(STATE_GRAPH) == before
    finally:
        kb.close()
