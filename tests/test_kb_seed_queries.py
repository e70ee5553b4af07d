"""Seeded kitchen: hierarchy, both reasoners, named capability queries, paper agreement."""
import shutil

import pytest

from ontology import INFERRED_GRAPH, KnowledgeBase, KnowledgeError, state
from ontology import crud, queries
from ontology.seed import load_scenario

SCENARIO = load_scenario()
ROBOTS = {r["id"]: r for r in SCENARIO["robots"]}


@pytest.fixture(scope="module")
def kb():
    k = KnowledgeBase.open(None, seed=True, reasoner="owlrl")
    yield k
    k.close()


def _inferred(kb, text):
    return kb.query(text, default_graph_uris=[INFERRED_GRAPH]).askAnswer


PRECEDES = ("ASK { <http://cassia.dev/data#unpack_groceries.task_4> "
            "<http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#precedes> "
            "<http://cassia.dev/data#unpack_groceries.task_6> }")
FRIDGE_SOMA = ("ASK { <http://cassia.dev/data#fridge> a "
               "<http://www.ease-crc.org/ont/SOMA.owl#Refrigerator> }")


def test_owlrl_path_infers_alignment_and_transitive_precedence(kb):
    assert kb.reasoner_used == "owlrl"
    assert _inferred(kb, PRECEDES)       # hasNextStep < directlyPrecedes < precedes (transitive)
    assert _inferred(kb, FRIDGE_SOMA)    # cassia:Fridge == soma:Refrigerator


@pytest.mark.skipif(shutil.which("java") is None, reason="HermiT needs java")
def test_hermit_path_rebuilds_the_inferred_graph():
    k = KnowledgeBase.open(None, seed=True, reasoner="owlrl")
    try:
        assert k.reason("hermit") == "hermit" and k.reasoner_used == "hermit"
        first = k.count(INFERRED_GRAPH)
        assert _inferred(k, PRECEDES) and _inferred(k, FRIDGE_SOMA)
        k.reason("hermit")
        assert k.count(INFERRED_GRAPH) == first  # rebuilt, not accumulated
        assert k.reason("auto") in ("hermit", "owlrl")
    finally:
        k.close()


ROBOTS_BY_SUPERCLASS = "SELECT ?r WHERE { ?r a <http://cassia.dev/ont#Robot> }"
ACTORS_BY_DUL = ("SELECT ?a WHERE { ?a a "
                 "<http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#PhysicalAgent> }")


@pytest.mark.parametrize("reasoner", ["owlrl", pytest.param("hermit", marks=pytest.mark.skipif(
    shutil.which("java") is None, reason="HermiT needs java"))])
def test_every_entailed_type_is_materialized_by_either_reasoner(reasoner):
    # The arms are asserted RobotArm, CAPDI MobileManipulator: a query for a superclass must
    # find them (owlready2 stores only HermiT's most specific new types).
    k = KnowledgeBase.open(None, seed=True, reasoner=reasoner)
    try:
        assert k.reasoner_used == reasoner
        robots = {str(r[0]).rsplit("#", 1)[-1] for r in k.query(ROBOTS_BY_SUPERCLASS)}
        assert robots == set(ROBOTS)
        agents = {str(r[0]).rsplit("#", 1)[-1] for r in k.query(ACTORS_BY_DUL)}
        assert agents >= set(ROBOTS)
        assert len(list(k.query("SELECT ?r WHERE { ?r a <http://cassia.dev/ont#RobotArm> }"))) \
            == sum(r["kind"] == "RobotArm" for r in ROBOTS.values())  # no duplicate rows
    finally:
        k.close()


def test_pick_and_place_answers_manipulation_and_operation(kb):
    for cap in ("PickAndPlace", "Manipulation", "Operation"):
        assert set(queries.actors_with_capability(kb, cap)) >= {"M0", "M1", "M2", "CAPDI"}
    assert queries.actors_with_capability(kb, "Transport") == ["CAPDI"]
    assert queries.actors_with_capability(kb, "Heating") == ["cooker"]
    assert "M0" not in queries.actors_with_capability(kb, "Information")
    assert set(queries.actors_with_capability(kb, "Perception")) == {"camera_1", "camera_2"}


def test_capability_hierarchy_has_two_roots(kb):
    assert queries.capability_ancestors(kb, "PickAndPlace") == \
        ["Manipulation", "Operation", "PickAndPlace"]
    assert queries.capability_ancestors(kb, "ObjectDetection") == \
        ["Information", "ObjectDetection", "Perception"]
    roots = {c["id"] for c in crud.list_(kb, "capability") if c["parents"] == ["Capability"]}
    assert roots == {"Information", "Operation"}


def test_owlready2_reads_the_ontology(kb):
    """The Turtle file lands in owlready2's own quadstore: its Python API sees the classes."""
    world = kb._world
    pick = world["http://cassia.dev/ont#PickAndPlace"]
    manipulation = world["http://cassia.dev/ont#Manipulation"]
    assert pick is not None and manipulation in pick.ancestors()
    assert world["http://cassia.dev/ont#Operation"] in manipulation.ancestors()
    capdi = world["http://cassia.dev/data#CAPDI"]
    assert world["http://cassia.dev/ont#MobileManipulator"] in capdi.is_a


def test_unknown_capability_is_named(kb):
    with pytest.raises(KnowledgeError) as err:
        queries.actors_with_capability(kb, "Juggling")
    assert err.value.term == "Juggling"


def test_environment_filters_members(kb):
    assert queries.actors_with_capability(kb, "PickAndPlace", environment="kitchen-sim2") == \
        ["CAPDI", "M0", "M2"]
    assert queries.actors_with_capability(kb, "PickAndPlace", environment="aurora") == \
        ["CAPDI", "M0"]
    with pytest.raises(KnowledgeError):
        queries.actors_with_capability(kb, "PickAndPlace", environment="mars")


def test_reach_agrees_with_the_scenario_file(kb):
    for loc in SCENARIO["locations"]:
        expected = sorted(r for r, spec in ROBOTS.items() if loc in spec["reach"])
        assert queries.actors_reaching(kb, loc) == expected, loc
    # a surface is reached when a place on it is: the fridge via its shelf
    assert queries.actors_reaching(kb, "fridge") == ["CAPDI", "M1"]
    assert queries.actors_reaching(kb, "right_cupboard") == ["M2"]


def test_paper_feasibility_from_capability_and_reach(kb):
    """Table 4's feasible robots = capable of the task's capability AND reaching its location."""
    for task in SCENARIO["tasks"]:
        capable = set(queries.actors_with_capability(kb, task["capability"]))
        reaching = set(queries.actors_reaching(kb, task["location"]))
        feasible = capable & reaching & set(ROBOTS)
        assert feasible == set(SCENARIO["paper_feasibility"][task["id"]]), task["id"]


def test_handling_compares_payload_and_gripper(kb):
    assert queries.actors_handling(kb, "coffee") == ["CAPDI", "M0", "M1", "M2"]
    crud.create(kb, "object", {"id": "melon", "type": "GroceryItem", "mass": 1.4, "width": 0.15})
    crud.create(kb, "object", {"id": "tray", "type": "Item", "mass": 0.3, "width": 0.12})
    try:
        assert queries.actors_handling(kb, "melon") == []              # too heavy for all
        assert queries.actors_handling(kb, "tray") == ["M0", "M1", "M2"]  # too wide for CAPDI
    finally:
        crud.delete(kb, "object", "melon")
        crud.delete(kb, "object", "tray")


def test_possible_recipes_and_missing_capability(kb):
    [r] = queries.possible_recipes(kb)
    assert r["recipe"] == "unpack_groceries" and r["possible"] and r["missing"] == []
    assert r["actors"]["5"] == ["CAPDI"]
    state.record_event(kb, "CAPDI", "availability", False)
    try:
        assert "CAPDI" not in queries.actors_with_capability(kb, "PickAndPlace")
        assert "CAPDI" in queries.actors_with_capability(kb, "PickAndPlace",
                                                         available_only=False)
        [r] = queries.possible_recipes(kb)
        assert not r["possible"] and r["missing"] == ["Transport"]
    finally:
        state.record_event(kb, "CAPDI", "availability", True)
    assert queries.possible_recipes(kb)[0]["possible"]


def test_recipe_has_the_fourteen_tasks_of_table_3(kb):
    recipe = crud.get(kb, "recipe", "unpack_groceries")
    tasks = {t["id"]: t for t in recipe["tasks"]}
    assert len(tasks) == 14
    for t in SCENARIO["tasks"]:
        got = tasks[t["id"]]
        assert (got["object"], got["capability"], got["duration"], got["predecessors"]) == \
            (t["object"], t["capability"], float(t["duration"]), t["predecessors"])


def test_robot_quantities_present(kb):
    for rid in ROBOTS:
        a = crud.get(kb, "actor", rid)
        for field in ("payload", "gripper_opening", "reach", "max_speed", "max_wrist_torque"):
            assert a[field] > 0, (rid, field)
        assert a["base"] == ROBOTS[rid]["base"]


@pytest.mark.parametrize("text, bindings", [
    (queries.CAPABLE_SPARQL, {"cap": "http://cassia.dev/ont#Manipulation"}),
    (queries._REACHING, {"surface": "http://cassia.dev/data#fridge"}),
    (queries._HANDLING, {"object": "http://cassia.dev/data#juice"}),
    (queries._RECIPE_TASKS, {"recipe": "http://cassia.dev/data#unpack_groceries"}),
])
def test_named_queries_same_on_native_and_rdflib_paths(kb, text, bindings):
    from rdflib import URIRef

    from ontology import sparql
    b = {k: URIRef(v) for k, v in bindings.items()}
    native = sparql.select(kb, text, **b)
    with kb._read():
        via_rdflib = [tuple(r) for r in sparql.run_query(kb._store(), sparql.parse_query(text),
                                                         init_bindings=b)]
    assert native and sorted(native) == sorted(via_rdflib)
    prepared = kb._world.prepare_sparql(sparql._native_text(text, list(b)))
    assert prepared is not None  # the fast path really is owlready2's


def test_offer_needs_an_available_actor_that_reaches_the_task(kb):
    """M2 alone reaches the right cupboard: with M2 offline other arms still have
    PickAndPlace, but the recipe is not possible and the offer names the place."""
    state.record_event(kb, "M2", "availability", False)
    try:
        [r] = queries.possible_recipes(kb)
        assert not r["possible"]
        assert r["missing"] == ["PickAndPlace at right_cupboard_middle"]
        assert r["actors"]["6"] == [] and r["actors"]["9"] == []
        assert "M0" in queries.actors_with_capability(kb, "PickAndPlace")
    finally:
        state.record_event(kb, "M2", "availability", True)
    [r] = queries.possible_recipes(kb)
    assert r["possible"] and r["actors"]["6"] == ["M2"]
