"""The ontology's axioms as a demanding semantic-web user checks them, with the reasoner
(OWL 2 RL, no Java needed; HermiT too where Java is present): kinds of actors and the top
categories are disjoint, so one individual typed twice (or an actor given as a capability)
is reported inconsistent, while what may overlap (a cabinet is a device and a container)
stays consistent; parthood is transitive and aligned to DUL, so a part of a part is found
as a part of the whole in the inferred graph. The OWL API harness of tests/interop/owlapi
checks the same file for the OWL 2 DL profile."""
from __future__ import annotations

import pytest

from ontology import INFERRED_GRAPH, INSTANCES_GRAPH, KnowledgeBase
from ontology.errors import KnowledgeError
from ontology.reasoning import java_available
from ontology.vocab import SPARQL_PREFIXES

needs_java = pytest.mark.skipif(not java_available(), reason="HermiT needs java")
REASONERS = ["owlrl", pytest.param("hermit", marks=needs_java)]


def insert(kb: KnowledgeBase, triples: str) -> None:
    kb.update(SPARQL_PREFIXES + "INSERT DATA { GRAPH <%s> { %s } }" % (INSTANCES_GRAPH, triples))


def inferred_ask(kb: KnowledgeBase, pattern: str) -> bool:
    return bool(kb.query(SPARQL_PREFIXES + "ASK { GRAPH <%s> { %s } }" % (INFERRED_GRAPH, pattern))
                .askAnswer)


@pytest.fixture
def kb():
    k = KnowledgeBase.open(None, seed=False, reasoner="owlrl")
    yield k
    k.close()


# (what is written, the two classes the reasoner names as disjoint)
CLASHES = [
    ("data:x a cassia:RobotArm, cassia:User", "Robot", "Person"),
    ("data:x a cassia:MobileManipulator, cassia:RobotArm", "MobileManipulator", "RobotArm"),
    ("data:x a cassia:UserInterfaceApp, cassia:Camera3D", "Device", "Application"),
    ("data:x a cassia:UserInterfaceApp, cassia:MobileManipulator", "Robot", "Application"),
    ("data:x a cassia:Caregiver, cassia:WaterTap", "Device", "Person"),
    # an actor named where a capability belongs: the range of hasCapability makes it one
    ("data:a a cassia:RobotArm . data:b a cassia:RobotArm . data:a cassia:hasCapability data:b",
     "Actor", "Capability"),
    ("data:t a cassia:PickAndPlaceTask, cassia:Recipe", "Task", "Recipe"),
    ("data:r a cassia:Recipe ; cassia:realizes data:r", "Recipe", "Service"),
    ("data:x a cassia:Shelf, cassia:Skill", "Place", "Skill"),
    ("data:x a cassia:GroceryItem, cassia:Environment", "Item", "Environment"),
    ("data:e a cassia:Environment ; cassia:hasMember data:e", "Actor", "Environment"),
]


@pytest.mark.parametrize("triples,first,second", CLASHES)
def test_an_individual_of_two_disjoint_kinds_is_inconsistent(kb, triples, first, second):
    """Nothing was disjoint: a robot that was also a user (or a task that was a recipe, an
    actor given as the capability of another) reasoned without a word."""
    insert(kb, triples)
    with pytest.raises(KnowledgeError) as err:
        kb.reason("owlrl")
    message = str(err.value)
    assert "inconsistent" in message and "Disjoint classes" in message
    named = {w.rstrip(",;") for w in message.split()}
    assert {f"http://cassia.dev/ont#{first}", f"http://cassia.dev/ont#{second}"} <= named


@needs_java
def test_hermit_finds_the_same_clash():
    k = KnowledgeBase.open(None, seed=False, reasoner="hermit")
    try:
        insert(k, "data:x a cassia:RobotArm, cassia:User")
        with pytest.raises(KnowledgeError, match="inconsistent"):
            k.reason("hermit")
    finally:
        k.close()


# Overlaps the model means: a robotic appliance, a cabinet that holds things, a box that is
# carried, a shelf that is a grasp location... (what is written, a type the reasoner adds)
OPEN = [("data:x a cassia:MobileManipulator, cassia:InductionCooker", "cassia:Actor"),
        ("data:x a cassia:Cabinet", "cassia:Place"),
        ("data:x a cassia:Box, cassia:GroceryItem", "cassia:Container"),
        ("data:x a cassia:Shelf, cassia:Location", "cassia:Surface"),
        ("data:x a cassia:Camera3D, cassia:Item", "cassia:Sensor"),
        ("data:x a cassia:Environment, cassia:Shelf", "dul:PhysicalPlace")]


@pytest.mark.parametrize("triples,inferred", OPEN)
def test_what_may_overlap_stays_consistent(kb, triples, inferred):
    insert(kb, triples)
    assert kb.reason("owlrl") == "owlrl"
    assert inferred_ask(kb, f"data:x a {inferred}")


@pytest.mark.parametrize("reasoner", REASONERS)
def test_the_seeded_kitchen_is_consistent_and_parts_are_dul_parts(reasoner):
    """The seed reasons (an inconsistent one fails the open), and its parthood reaches
    DUL's isPartOf, which KnowRob's queries use."""
    k = KnowledgeBase.open(None, seed=True, reasoner=reasoner)
    try:
        assert k.reasoner_used == reasoner
        assert inferred_ask(k, "data:table_left dul:isPartOf data:table")
        assert inferred_ask(k, "data:fridge_shelf dul:isPartOf data:fridge")
        assert inferred_ask(k, "data:M0 a cassia:Robot")  # the inferred graph is the full one
    finally:
        k.close()


def test_a_part_of_a_part_is_part_of_the_whole(kb):
    """partOf was not transitive: a grasp point on a shelf of a cupboard was part of the
    shelf only, and ``?x cassia:partOf data:cupboard`` over the inferred graph missed it."""
    insert(kb, "data:cupboard a cassia:Cupboard . data:shelf a cassia:Shelf ; "
               "cassia:partOf data:cupboard . data:point a cassia:Location ; "
               "cassia:partOf data:shelf")
    kb.reason("owlrl")
    assert inferred_ask(kb, "data:point cassia:partOf data:cupboard")
    assert inferred_ask(kb, "data:point dul:isPartOf data:cupboard")
    assert not inferred_ask(kb, "data:cupboard cassia:partOf data:point")
