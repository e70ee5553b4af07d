"""Reasoning: HermiT through owlready2 when ``java`` is on PATH, else OWL 2 RL with owlrl.
HermiT's result is closed under the OWL 2 RL rules too, so both give every entailed type
(``?x a :Robot`` finds the arms and CAPDI either way); HermiT adds what RL cannot derive.

Either way the result lands in the inferred graph only, which is cleared first, so it can
always be rebuilt from the asserted graphs (ontology + instances). State and history are not
reasoned over: they change often and carry no terminological knowledge.
"""
from __future__ import annotations

import shutil

import owlready2
import owlrl
import rdflib
from rdflib import BNode, Literal, URIRef
from rdflib.namespace import OWL, RDF, RDFS, XSD

from .errors import KnowledgeError
from .vocab import CASSIA, INFERRED_GRAPH, INSTANCES_GRAPH, ONTOLOGY_GRAPH

_BUILTIN = (str(RDF), str(RDFS), str(OWL), str(XSD))


def java_available() -> bool:
    return shutil.which("java") is not None


def run_reasoner(kb, reasoner: str) -> str:
    """Rebuild the inferred graph with ``reasoner`` ("auto", "hermit" or "owlrl")."""
    if reasoner == "auto":
        reasoner = "hermit" if java_available() else "owlrl"
    if reasoner == "hermit" and not java_available():
        raise KnowledgeError("HermiT needs java on PATH", term="hermit")
    graph = URIRef(INFERRED_GRAPH)
    # The rebuilt graph, the note of who built it and of which asserted revision land together.
    with kb._write():
        # Read first: a write after this point (even one in this transaction) is not in the
        # result, and it leaves the store stale.
        asserted = kb.revisions().asserted
        if reasoner == "hermit":
            _hermit(kb)
            # owlready2 keeps only HermiT's most specific new types: without the RL closure
            # on top, "?x a :Robot" found no robot (only "a :RobotArm" did).
            _owlrl(kb, over_inferred=True)
        else:
            _owlrl(kb)
        _drop_punned_types(kb)
        kb.add_triples([(graph, CASSIA.producedBy, Literal(reasoner))], graph=INFERRED_GRAPH,
                       remove=[(graph, CASSIA.producedBy, None)])
        kb._mark_reasoned(asserted)
    return reasoner


def _drop_punned_types(kb) -> None:
    """Capability classes are also used as values of hasCapability / requiresCapability (OWL 2
    punning). Types the reasoners then give those class names as individuals (owlready2 even
    copies a class's superclasses as rdf:type) carry no meaning here and confuse instance
    queries, so they are dropped."""
    kb.update(f"""
        PREFIX owl: <{OWL}>
        DELETE {{ GRAPH <{INFERRED_GRAPH}> {{ ?c a ?t }} }}
        WHERE {{ GRAPH <{INFERRED_GRAPH}> {{ ?c a ?t }} GRAPH <{ONTOLOGY_GRAPH}> {{ ?c a owl:Class }} }}""")


def last_reasoner(kb) -> str | None:
    """Which reasoner built the stored inferred graph (kept across restarts), if any."""
    rows = kb.query("SELECT ?r WHERE { ?g <%s> ?r }" % CASSIA.producedBy,
                    default_graph_uris=[INFERRED_GRAPH],
                    init_bindings={"g": URIRef(INFERRED_GRAPH)})
    return next((str(r[0]) for r in rows), None)


def _asserted(kb) -> rdflib.Graph:
    g = rdflib.Graph()
    for t in kb.query("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }",
                      default_graph_uris=[ONTOLOGY_GRAPH, INSTANCES_GRAPH]).graph:
        g.add(t)
    return g


def _keep(t) -> bool:
    """Drop the RL closure's bookkeeping: axiomatic triples about built-in vocabulary,
    literal or blank subjects, and reflexive sameAs/equivalence/subclass triples."""
    s, p, o = t
    if isinstance(s, (Literal, BNode)) or isinstance(o, BNode):
        return False
    if str(s).startswith(_BUILTIN):
        return False
    if s == o and p in (OWL.sameAs, OWL.equivalentClass, RDFS.subClassOf,
                        OWL.equivalentProperty, RDFS.subPropertyOf):
        return False
    return not (p == RDF.type and o in (OWL.Thing, RDFS.Resource, RDFS.Class))


def _owlrl(kb, over_inferred: bool = False) -> None:
    """OWL 2 RL materialization (owlrl.DeductiveClosure, W3C OWL 2 RL rules) of the asserted
    graphs, and with ``over_inferred`` of what the inferred graph holds already (HermiT's
    classification): the inferred graph becomes everything that follows but is not asserted."""
    base = _asserted(kb)
    closed = rdflib.Graph()
    for t in base:
        closed.add(t)
    if over_inferred:
        for t in kb.query("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }",
                          default_graph_uris=[INFERRED_GRAPH]).graph:
            closed.add(t)
    owlrl.DeductiveClosure(owlrl.OWLRL_Semantics, axiomatic_triples=False,
                           datatype_axioms=False).expand(closed)
    new = [t for t in closed if t not in base and _keep(t)]
    with kb._write():
        kb.clear_inferred()
        kb.add_triples(new, graph=INFERRED_GRAPH)


def _hermit(kb) -> None:
    """HermiT via owlready2.sync_reasoner: inferred class and individual types (and, with
    infer_property_values, object property values) go to the inferred ontology."""
    world = kb._world
    with kb._write():
        kb.clear_inferred()
        inferred = world.get_ontology(INFERRED_GRAPH)
        sources = [world.get_ontology(ONTOLOGY_GRAPH), world.get_ontology(INSTANCES_GRAPH)]
        try:
            with inferred:
                owlready2.sync_reasoner_hermit(sources, infer_property_values=True,
                                               debug=0)
        except owlready2.OwlReadyInconsistentOntologyError as exc:
            raise KnowledgeError("the ontology is inconsistent (HermiT)",
                                 term="ontology") from exc
