"""State with history, episodic actions and CRUD, incl. every bad input leaving no trace."""
from datetime import datetime, timedelta, timezone

import pytest

from ontology import KnowledgeBase, KnowledgeError, crud, state

T0 = datetime(2026, 1, 1, 12, 0, tzinfo=timezone.utc)


@pytest.fixture(scope="module")
def kb():
    k = KnowledgeBase.open(None, seed=False)
    from ontology.seed import seed_kitchen
    seed_kitchen(k, at=T0)  # no reasoning needed here
    yield k
    k.close()


def test_state_now_and_at_time(kb):
    t1, t2 = T0 + timedelta(minutes=1), T0 + timedelta(minutes=2)
    state.record_event(kb, "sugar", "location", "table", relation="on", at=t1)
    state.record_event(kb, "sugar", "location", "left_cupboard_lower", relation="on", at=t2)
    state.record_event(kb, "fridge", "door", "open", at=t1)
    assert state.state(kb, at=T0)["objects"]["sugar"] == {"relation": "inside", "surface": "box"}
    assert state.state(kb, at=t1 + timedelta(seconds=30))["objects"]["sugar"]["surface"] == "table"
    now = state.state(kb)
    assert now["objects"]["sugar"] == {"relation": "on", "surface": "left_cupboard_lower"}
    assert now["doors"]["fridge"] == "open"
    assert state.state(kb, at=T0)["doors"]["fridge"] == "closed"
    hist = [e["value"] for e in state.history(kb, "sugar", "location")]
    assert hist == ["box", "table", "left_cupboard_lower"]  # kept forever, in order


def test_a_location_without_relation_is_inside_a_container_and_on_anything_else(kb):
    t = T0 + timedelta(minutes=3)
    state.record_event(kb, "milk", "location", "fridge", at=t)
    state.record_event(kb, "juice", "location", "box", at=t)
    state.record_event(kb, "tomato", "location", "right_cupboard_middle", at=t)
    state.record_event(kb, "pasta", "location", "table", at=t)
    objects = state.state(kb)["objects"]
    assert objects["milk"] == {"relation": "inside", "surface": "fridge"}
    assert objects["juice"] == {"relation": "inside", "surface": "box"}
    assert objects["tomato"] == {"relation": "on", "surface": "right_cupboard_middle"}
    assert objects["pasta"] == {"relation": "on", "surface": "table"}
    # a relation given is kept, even against the default
    state.record_event(kb, "pasta", "location", "box", relation="on", at=t)
    assert state.state(kb)["objects"]["pasta"] == {"relation": "on", "surface": "box"}


def test_backdated_event_changes_history_not_present(kb):
    state.record_event(kb, "cooker", "device", "on", at=T0 + timedelta(hours=2))
    state.record_event(kb, "cooker", "device", "off", at=T0 + timedelta(hours=1))
    assert state.state(kb)["devices"]["cooker"] == "on"
    assert state.state(kb, at=T0 + timedelta(minutes=90))["devices"]["cooker"] == "off"


def test_an_event_from_the_future_is_refused_a_little_clock_drift_is_not(kb):
    now = datetime.now(timezone.utc)
    before = kb.count()
    with pytest.raises(KnowledgeError, match="in the future") as err:
        state.record_event(kb, "pasta", "location", "table", relation="on",
                           at=now + timedelta(hours=1))
    assert err.value.term == "at" and kb.count() == before
    assert state.state(kb)["objects"]["pasta"]["surface"] == "box"  # "now" is not the future
    state.record_event(kb, "pasta", "location", "table", relation="on",
                       at=now + timedelta(seconds=5))  # a device's clock a little ahead
    assert state.state(kb)["objects"]["pasta"]["surface"] == "table"


@pytest.mark.parametrize("args, term", [
    (("unicorn", "location", "table"), "unicorn"),
    (("sugar", "location", "moon"), "moon"),
    (("sugar", "teleport", "table"), "teleport"),
    (("tap", "door", "open"), "tap"),                 # the tap has no door
    (("fridge", "door", "ajar"), "value"),
    (("sugar", "availability", True), "sugar"),       # not an actor
    (("M0", "availability", "yes"), "value"),
    (("sugar", "location", "sugar"), "value"),        # on itself
    (("box", "location", "coffee"), "value"),         # the coffee is inside the box
])
def test_bad_state_changes_are_named_and_leave_nothing(kb, args, term):
    before = kb.count()
    with pytest.raises(KnowledgeError) as err:
        state.record_event(kb, *args)
    assert err.value.term == term
    assert kb.count() == before


def test_actions_are_episodic_memory_queryable_by_sparql(kb):
    a = state.record_action(kb, "unpack_groceries.task_4", "M1", T0, T0 + timedelta(seconds=30))
    state.record_action(kb, "unpack_groceries.task_5", "CAPDI", T0 + timedelta(seconds=30),
                        T0 + timedelta(seconds=75), outcome="failed")
    got = state.actions(kb, performer="M1")
    assert [(x["action"], x["task"], x["outcome"]) for x in got] == \
        [(a, "unpack_groceries.task_4", "succeeded")]
    rows = kb.query("PREFIX : <http://cassia.dev/ont#> SELECT ?who WHERE { "
                    "?x :executesTask ?t ; :performedBy ?who ; :outcome 'failed' }")
    assert [str(r[0]).split("#")[1] for r in rows] == ["CAPDI"]
    with pytest.raises(KnowledgeError) as err:
        state.record_action(kb, "unpack_groceries.task_99", "M1", T0, T0)
    assert err.value.term == "unpack_groceries.task_99"
    with pytest.raises(KnowledgeError) as err:
        state.record_action(kb, "unpack_groceries.task_4", "M1", T0, T0, outcome="meh")
    assert err.value.term == "outcome"


def test_a_shared_action_is_performed_by_each_agent_that_held_the_object(kb):
    # A handover (M1 puts the tomato down, CAPDI carries it on): both performed it.
    shared = state.record_action(kb, "unpack_groceries.task_4", ["M1", "CAPDI", "M1"], T0,
                                 T0 + timedelta(seconds=30))
    for who in ("M1", "CAPDI"):
        got = [a for a in state.actions(kb, performer=who) if a["action"] == shared]
        assert [(a["performers"], a["performer"]) for a in got] == \
            [(["CAPDI", "M1"], "CAPDI+M1")]
    assert not [a for a in state.actions(kb, performer="M2") if a["action"] == shared]
    rows = kb.query(f"PREFIX : <http://cassia.dev/ont#> SELECT ?who WHERE {{ <{shared}> "
                    f":performedBy ?who }}")
    assert sorted(str(r[0]).split("#")[1] for r in rows) == ["CAPDI", "M1"]
    before = kb.count()
    for bad in ([], ["M1", "nobody"]):
        with pytest.raises(KnowledgeError):
            state.record_action(kb, "unpack_groceries.task_4", bad, T0, T0)
    assert kb.count() == before


def test_crud_round_trip(kb):
    rec = crud.create(kb, "actor", {"id": "M3", "type": "RobotArm", "capabilities": ["Grasping"],
                                    "reaches": ["table_left"], "payload": 1.0,
                                    "gripper_opening": 0.1, "base": [0, 0, 0.75]})
    assert rec["type"] == "RobotArm" and rec["capabilities"] == ["Grasping"]
    assert "M3" in [a["id"] for a in crud.list_(kb, "actor")]
    assert "M3" not in [a["id"] for a in crud.list_(kb, "device")]
    up = crud.update(kb, "actor", "M3", {"payload": 2.0, "capabilities": ["PickAndPlace"]})
    assert up["payload"] == 2.0 and up["capabilities"] == ["PickAndPlace"]
    assert up["reaches"] == ["table_left"]
    crud.delete(kb, "actor", "M3")
    with pytest.raises(KnowledgeError):
        crud.get(kb, "actor", "M3")


def test_a_deleted_record_takes_its_current_state_along_and_keeps_its_history(kb):
    crud.create(kb, "object", {"id": "cup", "type": "GroceryItem", "mass": 0.2})
    state.record_event(kb, "cup", "location", "table", relation="on")
    assert state.state(kb)["objects"]["cup"]["surface"] == "table"
    crud.delete(kb, "object", "cup")
    assert "cup" not in state.state(kb)["objects"]
    assert [e["value"] for e in state.history(kb, "cup", "location")] == ["table"]
    crud.create(kb, "object", {"id": "cup", "type": "GroceryItem", "mass": 0.3})  # again
    assert crud.get(kb, "object", "cup")["mass"] == 0.3
    crud.delete(kb, "object", "cup")


def test_crud_skill(kb):
    s = crud.create(kb, "skill", {"id": "open_fridge", "capability": "DoorActuation",
                                  "performer": "fridge", "label": "open the fridge"})
    assert (s["type"], s["capability"], s["performer"]) == ("Skill", "DoorActuation", "fridge")
    assert [x["id"] for x in crud.list_(kb, "skill")] == ["open_fridge"]
    with pytest.raises(KnowledgeError) as err:
        crud.create(kb, "skill", {"id": "fly", "capability": "Flying"})
    assert err.value.term == "Flying"
    crud.delete(kb, "skill", "open_fridge")
    assert crud.list_(kb, "skill") == []


def test_a_capability_is_under_one_of_the_two_roots(kb):
    """Information or Operation (paper section 3), never both: mixed parents were taken."""
    with pytest.raises(KnowledgeError, match="ObjectDetection.*Information.*Grasping.*Operation"
                       ) as err:
        crud.create(kb, "capability", {"id": "GraspSensing",
                                       "parents": ["ObjectDetection", "Grasping"]})
    assert err.value.term == "parents"
    assert not crud.exists(kb, "capability", "GraspSensing")
    crud.create(kb, "capability", {"id": "TactileSensing", "parents": ["ObjectDetection"]})
    with pytest.raises(KnowledgeError, match="one of the two roots"):
        crud.update(kb, "capability", "TactileSensing",
                    {"parents": ["ObjectDetection", "Grasping"]})
    assert crud.get(kb, "capability", "TactileSensing")["parents"] == ["ObjectDetection"]
    crud.delete(kb, "capability", "TactileSensing")


def test_crud_capability_and_recipe(kb):
    crud.create(kb, "capability", {"id": "Pouring", "parents": ["Manipulation"]})
    from ontology import queries
    assert queries.capability_ancestors(kb, "Pouring") == ["Manipulation", "Operation", "Pouring"]
    r = crud.create(kb, "recipe", {"id": "make_tea", "tasks": [
        {"id": "a", "capability": "WaterDispensing", "duration": 20.0},
        {"id": "b", "capability": "Heating", "duration": 60.0, "predecessors": ["a"]}]})
    assert [(t["id"], t["predecessors"]) for t in r["tasks"]] == [("a", []), ("b", ["a"])]
    crud.delete(kb, "recipe", "make_tea")
    assert kb.query("ASK { <http://cassia.dev/data#make_tea.task_a> ?p ?o }").askAnswer is False
    crud.delete(kb, "capability", "Pouring")


@pytest.mark.parametrize("kind, data, term", [
    ("actor", {"id": "X", "type": "Dragon"}, "Dragon"),
    ("actor", {"id": "X", "type": "RobotArm", "capabilities": ["Juggling"]}, "Juggling"),
    ("actor", {"id": "X", "type": "RobotArm", "wingspan": 3}, "wingspan"),
    ("actor", {"id": "X", "type": "RobotArm", "payload": "heavy"}, "payload"),
    ("actor", {"id": "X", "type": "RobotArm", "reaches": ["moon"]}, "moon"),
    ("object", {"id": "X", "mass": True}, "mass"),
    ("object", {"id": "bad id!"}, "id"),
    ("gadget", {"id": "X"}, "gadget"),
    ("recipe", {"id": "X", "tasks": [{"id": "a", "capability": "Heating",
                                      "predecessors": ["zz"]}]}, "zz"),
    ("actor", {"id": "M0", "type": "RobotArm"}, "M0"),  # exists already
])
def test_crud_bad_input_named_and_nothing_changes(kb, kind, data, term):
    before = kb.count()
    with pytest.raises(KnowledgeError) as err:
        crud.create(kb, kind, data)
    assert err.value.term == term
    assert kb.count() == before
