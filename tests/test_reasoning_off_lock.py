"""A reasoning run holds the knowledge base's locks only to take its snapshot and to write its
result: reads and writes go on while the reasoner computes (it used to hold the write lock for
the whole run, about a second with the kitchen), a write landing meanwhile leaves the store
stale, and the result is what it was (same entailments, inconsistency still refused).

No timing thresholds: the compute phase is held on an event while the test reads and writes.
"""
from __future__ import annotations

import threading

import owlready2
import owlrl
import pytest
from rdflib import Literal, URIRef
from rdflib.namespace import RDF

from ontology import CASSIA, DATA, INFERRED_GRAPH, INSTANCES_GRAPH, KnowledgeBase, \
    KnowledgeError, reasoning
from ontology.reasoning import java_available

SOMA = "http://www.ease-crc.org/ont/SOMA.owl#"
P = f"""PREFIX : <{CASSIA}>
PREFIX data: <{DATA}>
PREFIX soma: <{SOMA}>
"""
JOIN_S = 30.0  # generous bounds on waits, never a measure of speed
REASONERS = ["owlrl", pytest.param("hermit", marks=pytest.mark.skipif(
    not java_available(), reason="HermiT needs java"))]


def _inferred_ask(kb: KnowledgeBase, pattern: str) -> bool:
    return kb.query(P + f"ASK {{ {pattern} }}", default_graph_uris=[INFERRED_GRAPH]).askAnswer


def _inferred_set(kb: KnowledgeBase) -> set:
    return {tuple(r) for r in kb.query("SELECT ?s ?p ?o WHERE { ?s ?p ?o }",
                                       default_graph_uris=[INFERRED_GRAPH])}


class _Run(threading.Thread):
    """``kb.reason(reasoner)`` in a thread, keeping its result or error."""

    def __init__(self, kb: KnowledgeBase, reasoner: str) -> None:
        super().__init__(daemon=True)
        self.kb, self.reasoner = kb, reasoner
        self.used: str | None = None
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.used = self.kb.reason(self.reasoner)
        except BaseException as exc:  # reported by the test thread
            self.error = exc


@pytest.mark.parametrize("reasoner", REASONERS)
def test_reads_and_writes_go_on_while_the_reasoner_computes(monkeypatch, reasoner):
    kb = KnowledgeBase.open(None, seed=True, reasoner="owlrl")
    started, release = threading.Event(), threading.Event()
    expand = owlrl.DeductiveClosure.expand

    def held(self, graph):  # the RL closure: the compute phase of either reasoner
        started.set()
        assert release.wait(4 * JOIN_S), "the test never released the reasoner"
        return expand(self, graph)

    monkeypatch.setattr(owlrl.DeductiveClosure, "expand", held)
    run = _Run(kb, reasoner)
    done: dict[str, object] = {}

    def read_and_write() -> None:
        done["count"] = kb.count()
        done["ask"] = kb.query(P + "ASK { data:fridge a :Fridge }").askAnswer
        kb.add_triples([(DATA.late_fridge, RDF.type, CASSIA.Fridge)], graph=INSTANCES_GRAPH)
        done["released_before"] = release.is_set()

    try:
        run.start()
        assert started.wait(JOIN_S), "the reasoner never reached its compute phase"
        before = kb.last_revisions
        ops = threading.Thread(target=read_and_write, daemon=True)
        ops.start()
        ops.join(JOIN_S)
        # Done while the reasoner is still held: it holds no lock while computing.
        assert not ops.is_alive(), "a read or write waited for the reasoner's compute phase"
        assert done["released_before"] is False and not release.is_set()
        assert done["count"] > 0 and done["ask"] is True
        assert run.is_alive()
    finally:
        release.set()
        run.join(4 * JOIN_S)
    assert not run.is_alive() and run.error is None, run.error
    assert run.used == reasoner
    # The write came after the snapshot: not in the result, and the store says so.
    revs = kb.revisions()
    assert revs.asserted == before.asserted + 1 and revs.inferred == before.asserted
    assert kb.stale
    assert not _inferred_ask(kb, "data:late_fridge a soma:Refrigerator")
    assert _inferred_ask(kb, "data:fridge a soma:Refrigerator")  # the run's own result landed
    kb.reason(reasoner)  # the next run covers the write
    assert not kb.stale
    assert _inferred_ask(kb, "data:late_fridge a soma:Refrigerator")
    kb.close()


@pytest.mark.parametrize("reasoner", REASONERS)
def test_every_robot_arm_is_a_robot_and_an_actor(reasoner):
    # Opening seeds and reasons inside the seed's transaction: the snapshot sees the
    # uncommitted kitchen.
    kb = KnowledgeBase.open(None, seed=True, reasoner=reasoner)
    try:
        assert kb.reasoner_used == reasoner and not kb.stale
        arms = {r[0] for r in kb.query(P + "SELECT ?a WHERE { ?a a :RobotArm }",
                                       default_graph_uris=[INSTANCES_GRAPH])}
        assert arms
        for arm in arms:
            assert _inferred_ask(kb, f"<{arm}> a :Robot . <{arm}> a :Actor")
        assert _inferred_ask(kb, "data:CAPDI a :Robot")  # asserted a MobileManipulator
        assert reasoning.last_reasoner(kb) == reasoner
    finally:
        kb.close()


@pytest.mark.skipif(not java_available(), reason="HermiT needs java")
def test_both_reasoners_infer_the_same_types():
    kb = KnowledgeBase.open(None, seed=True, reasoner="owlrl")
    try:
        types = {}
        for reasoner in ("owlrl", "hermit"):
            kb.reason(reasoner)
            types[reasoner] = {t for t in _inferred_set(kb) if t[1] == RDF.type}
        assert types["owlrl"] == types["hermit"]
        assert (DATA.fridge, RDF.type, URIRef(SOMA + "Refrigerator")) in types["hermit"]
    finally:
        kb.close()


@pytest.mark.parametrize("reasoner", REASONERS)
def test_a_run_inside_a_transaction_sees_it_and_rolls_back_with_it(reasoner):
    kb = KnowledgeBase.open(None, seed=True, reasoner="owlrl")
    try:
        before, inferred = kb.revisions(), _inferred_set(kb)
        with pytest.raises(RuntimeError):
            with kb.transaction():
                kb.add_triples([(DATA.fridge9, RDF.type, CASSIA.Fridge)])
                kb.reason(reasoner)
                assert _inferred_ask(kb, "data:fridge9 a soma:Refrigerator")
                assert not kb.stale
                raise RuntimeError("abort")
        assert kb.revisions() == before and _inferred_set(kb) == inferred
    finally:
        kb.close()


@pytest.mark.skipif(not java_available(), reason="only HermiT detects the inconsistency")
def test_an_inconsistent_ontology_is_refused_and_the_last_graph_stays(monkeypatch):
    worlds: list[owlready2.World] = []
    world_class = owlready2.World

    def recorded(*args, **kwargs):
        worlds.append(world_class(*args, **kwargs))
        return worlds[-1]

    kb = KnowledgeBase.open(None, seed=True, reasoner="owlrl")
    try:
        kb.reason("hermit")
        last, revs = _inferred_set(kb), kb.revisions()
        monkeypatch.setattr(reasoning.owlready2, "World", recorded)
        # payload is functional: a second value for CAPDI's makes the ontology inconsistent
        rows = kb.query(P + "SELECT ?v WHERE { data:CAPDI :payload ?v }",
                        default_graph_uris=[INSTANCES_GRAPH])
        second = (DATA.CAPDI, CASSIA.payload, Literal(float(next(iter(rows))[0]) + 0.5))
        kb.add_triples([second])
        with pytest.raises(KnowledgeError, match="inconsistent") as err:
            kb.reason("hermit")
        assert err.value.term == "ontology" and "HermiT" in str(err.value)
        assert _inferred_set(kb) == last and reasoning.last_reasoner(kb) == "hermit"
        assert kb.stale and kb.revisions().inferred == revs.inferred
        kb.add_triples([], remove=[second])
        assert kb.reason("hermit") == "hermit" and not kb.stale
        # One temporary world per HermiT run, each closed (its SQLite connection too),
        # the failed run's as well.
        assert len(worlds) == 2
        for world in worlds:
            with pytest.raises(Exception, match="closed"):
                world.graph.db.execute("SELECT 1")
    finally:
        kb.close()
