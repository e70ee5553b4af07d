"""An execution starts where the groceries really are: placing them on their surfaces before
the first task (simulator.placement), executing from there (simulator.executor.run's
``start``), and the service reading that start from the knowledge base
(server.sim_executor)."""
from __future__ import annotations

import anyio
import numpy as np
import pybullet as p
import pytest

import planner
from planner.scenario import scenario_dict
from simulator import motion, placement
from simulator.executor import ExecutionError, run
from simulator.world import OBJECTS, Kitchen, Surface
from test_sim_exec import FINAL, kitchen  # noqa: F401  (the module's kitchen fixture)

# Where a first execution of the groceries recipe leaves them (Table 3), but for the pasta.
PUT_AWAY = {**FINAL, "pasta": "table"}
# Two items on one shelf share a slot there (the recipe never puts both on it).
SHARED = {"sugar": "left_cupboard_middle", "coffee": "left_cupboard_middle",
          "tomato": "right_cupboard_middle", "pasta": "right_cupboard_middle",
          "milk": "fridge", "juice": "fridge"}


def _footprint(kitchen: Kitchen, obj: str) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of the item's footprint at its pose."""
    spec = OBJECTS[obj]
    pos, orn = kitchen.object_pose(obj)
    if spec.shape == "cylinder":
        hx = hy = spec.size[0]
    else:
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        half = np.abs(rot[:2, :2]) @ np.array(spec.size[:2]) / 2
        hx, hy = half
    return pos[0] - hx, pos[0] + hx, pos[1] - hy, pos[1] + hy


def _overlap(a, b) -> bool:
    return a[0] < b[1] and b[0] < a[1] and a[2] < b[3] and b[2] < a[3]


@pytest.mark.parametrize("start", [PUT_AWAY, SHARED], ids=["put-away", "two-per-shelf"])
def test_placed_items_stand_on_their_surfaces_apart(kitchen, start):
    kitchen.reset()
    assert placement.place(kitchen, start) == start
    for obj, surface in start.items():
        assert kitchen.surface_of(obj) == surface, obj
        assert kitchen.tilt_of(obj) < 3.0, obj
        lin, ang = p.getBaseVelocity(kitchen.objects[obj], physicsClientId=kitchen.cid)
        assert np.linalg.norm(lin) < 0.01 and np.linalg.norm(ang) < 0.1, obj  # at rest
    for a in start:
        for b in start:
            if a < b and start[a] == start[b]:
                assert not _overlap(_footprint(kitchen, a), _footprint(kitchen, b)), (a, b)
    kitchen.reset()


def test_an_item_goes_to_its_own_slot_first_and_next_to_a_taken_one(kitchen):
    kitchen.reset()
    placement.place(kitchen, SHARED)
    slot = np.array(motion.SLOTS["left_cupboard_middle"]["sugar"])
    # sugar comes first in the kitchen's order: its slot; the coffee's (the same) is taken
    assert np.linalg.norm(kitchen.object_pose("sugar")[0][:2] - slot) < 0.005
    assert np.linalg.norm(kitchen.object_pose("coffee")[0][:2] - slot) > 0.05
    x0, x1, y0, y1 = kitchen.surfaces["left_cupboard_middle"].rect
    fx0, fx1, fy0, fy1 = _footprint(kitchen, "coffee")
    assert x0 < fx0 and fx1 < x1 and y0 < fy0 and fy1 < y1  # clear of the cupboard's walls
    kitchen.reset()


def test_a_start_naming_a_place_keeps_the_item_there(kitchen):
    # the pasta's own slot on the table's centre is a few mm from the sink, so not free:
    # it went to its slot on the table's left part, 57 cm away, out of M2's reach though
    # M2 is declared for table_center; now to a spot at the table's centre
    from simulator import manipulation

    kitchen.reset()
    placement.place(kitchen, {"pasta": "table_center"})
    at = kitchen.object_pose("pasta")[0]
    assert kitchen.surface_of("pasta") == "table"
    assert np.linalg.norm(at[:2] - np.array(motion.SLOTS["table_center"]["pasta"])) < 0.15
    assert manipulation.reaches(kitchen, "M2", at)
    kitchen.reset()


def test_items_left_out_or_in_the_box_stay_as_built(kitchen):
    kitchen.reset()
    built = {o: kitchen.object_pose(o)[0] for o in kitchen.objects}
    assert placement.place(kitchen, {"sugar": "box", "coffee": "box"}) == {}
    for o in kitchen.objects:  # not even a physics step
        assert np.array_equal(kitchen.object_pose(o)[0], built[o])
    placement.place(kitchen, {"milk": "table", "coffee": "box"})
    for o in ("sugar", "coffee", "tomato", "pasta", "juice"):
        assert kitchen.surface_of(o) == "box"
    assert kitchen.surface_of("milk") == "table"
    kitchen.reset()


def test_placement_does_not_depend_on_the_mapping_order(kitchen):
    poses = []
    for start in (SHARED, dict(reversed(list(SHARED.items())))):
        kitchen.reset()
        placement.place(kitchen, start)
        poses.append({o: kitchen.object_pose(o)[0].tolist() for o in kitchen.objects})
    assert poses[0] == poses[1]
    kitchen.reset()


def test_unknown_surface_or_no_free_spot_is_a_clear_error(kitchen):
    kitchen.reset()
    with pytest.raises(placement.PlacementError, match="sugar.*'cabinet'"):
        placement.place(kitchen, {"sugar": "cabinet"})
    with pytest.raises(placement.PlacementError, match="melon"):
        placement.place(kitchen, {"melon": "table"})
    # a shelf just big enough for the sugar: the coffee finds no spot on it
    x, y = motion.SLOTS["left_cupboard_lower"]["sugar"]
    small = kitchen.surfaces["left_cupboard_lower"]
    kitchen.surfaces["left_cupboard_lower"] = Surface(small.name, small.z,
                                                      (x - 0.08, x + 0.08, y - 0.08, y + 0.08))
    with pytest.raises(placement.PlacementError,
                       match="coffee: no free spot on 'left_cupboard_lower'"):
        placement.place(kitchen, {"sugar": "left_cupboard_lower",
                                  "coffee": "left_cupboard_lower"})
    kitchen.reset()  # builds the surfaces again


def _store_sugar() -> tuple[planner.Problem, dict]:
    """The groceries recipe's task 1 alone: store the sugar in the left cupboard's lower
    shelf (its unpacking, task 0, was done before)."""
    d = scenario_dict("kitchen-sim1")
    d["tasks"] = [dict(t, predecessors=[]) for t in d["tasks"] if t["id"] == "1"]
    problem = planner.Problem.from_dict(d)
    return problem, planner.plan(problem, method="auction").to_dict()


FROM_TABLE = {"sugar": "table", "coffee": "left_cupboard_middle"}


@pytest.fixture(scope="module")
def stored(kitchen):
    problem, schedule = _store_sugar()
    return problem, schedule, list(run(schedule, problem, kitchen=kitchen, start=FROM_TABLE))


def test_the_item_is_picked_where_it_really_is(stored):
    _, _, events = stored
    result = events[-1]["result"]
    rec = result.records["1"]
    assert rec.ok and rec.final_surface == "left_cupboard_lower"
    assert result.objects["sugar"] == "left_cupboard_lower"
    assert result.objects["coffee"] == "left_cupboard_middle"
    grasp = next(e for e in events if e["event"] == "object_grasped")
    table = np.array(motion.SLOTS["table_left"]["sugar"])  # its first spot on the table
    assert np.linalg.norm(np.array(grasp["position"][:2]) - table) < 0.02
    # on the table (its centre half its height above), not on the box's floor 1 cm higher
    table_z = 0.75 + OBJECTS["sugar"].height / 2
    assert abs(grasp["position"][2] - table_z) < 0.005
    # placing is no disturbance: the coffee placed on its shelf stays there unreported
    assert not [d for d in result.disturbances if d["object"] in FROM_TABLE]


def test_a_run_from_a_placed_start_is_deterministic(stored, kitchen):
    problem, schedule, events = stored
    again = list(run(schedule, problem, kitchen=kitchen, start=dict(FROM_TABLE)))
    strip = [{k: v for k, v in e.items() if k != "result"} for e in events]
    assert strip == [{k: v for k, v in e.items() if k != "result"} for e in again]
    assert again[-1]["result"].to_dict() == events[-1]["result"].to_dict()


def test_an_all_in_the_box_start_is_the_kitchen_as_built(kitchen):
    problem, schedule = _store_sugar()
    results = [list(run(schedule, problem, kitchen=kitchen, start=s))[-1]["result"].to_dict()
               for s in (None, {}, {"sugar": "box"})]
    assert results[0] == results[1] == results[2]
    assert results[0]["tasks"][0]["ok"]


def test_a_start_the_kitchen_cannot_place_refuses_the_run(kitchen):
    problem, schedule = _store_sugar()
    with pytest.raises(ExecutionError, match="start: sugar.*'cabinet'"):
        list(run(schedule, problem, kitchen=kitchen, start={"sugar": "cabinet"}))


def test_items_no_task_moves_stand_where_they_are_or_aside(kitchen):
    """Storing the sugar with the others put away: they stand on their shelves, the one on
    a surface the kitchen lacks is set aside out of reach, and the sugar is still stored."""
    problem, schedule = _store_sugar()
    start = {**PUT_AWAY, "sugar": "box", "pasta": "cabinet"}
    kitchen.reset()
    placed = placement.place(kitchen, start, optional=set(start) - {"sugar"})
    assert placed == {**{o: s for o, s in PUT_AWAY.items() if o not in ("sugar", "pasta")},
                      "pasta": "aside"}
    for obj in ("coffee", "tomato", "milk", "juice"):
        assert kitchen.surface_of(obj) == PUT_AWAY[obj], obj
    aside = kitchen.object_pose("pasta")[0]
    assert min(np.hypot(*(aside[:2] - kitchen.base_transform(a)[:2, 3]))
               for a in kitchen.mounts) > 3.0  # far from every robot
    events = list(run(schedule, problem, kitchen=kitchen, start=start))
    result = events[-1]["result"]
    assert result.records["1"].ok and result.objects["sugar"] == "left_cupboard_lower"
    for obj in ("coffee", "tomato", "milk", "juice"):
        assert result.objects[obj] == PUT_AWAY[obj], obj  # still there after the run
    assert not result.disturbances
    # the same start refuses the run when the item on the unknown surface is the one moved
    with pytest.raises(ExecutionError, match="start: sugar.*'cabinet'"):
        list(run(schedule, problem, kitchen=kitchen, start={**start, "sugar": "cabinet"}))


def test_moved_items_get_their_spots_before_the_others(kitchen):
    """An item no task moves never takes the spot a moved one needs: sugar and coffee share
    one slot on the middle shelf, and the moved one gets it, whatever the kitchen's order."""
    both = {"sugar": "left_cupboard_middle", "coffee": "left_cupboard_middle"}
    slot = motion.SLOTS["left_cupboard_middle"]
    assert slot["sugar"] == slot["coffee"]
    for moved in both:
        kitchen.reset()
        assert placement.place(kitchen, both, optional=set(both) - {moved}) == both
        assert kitchen.object_pose(moved)[0][:2] == pytest.approx(slot[moved], abs=0.01), moved


# -- the service: the start comes from the knowledge base ----------------------------------
@pytest.fixture
def kb():
    from ontology import KnowledgeBase
    from ontology.seed import seed_kitchen

    k = KnowledgeBase.open(None, seed=False)
    seed_kitchen(k)  # no reasoning needed: only the state is read
    yield k
    k.close()


def _problem() -> dict:
    return planner.load_scenario("kitchen-sim1").to_dict()


def test_simulable_only_where_the_kitchen_can_place_the_known_state(kb):
    from ontology import crud, state
    from server.sim_executor import simulable, start_state

    problem = _problem()
    seeded = start_state(kb)
    assert seeded == {o: "box" for o in OBJECTS}  # the box itself is no object of the kitchen
    assert simulable(problem, "kitchen-sim1", seeded)
    assert simulable(problem, "kitchen-sim1")  # the old call: as built
    for obj, surface in PUT_AWAY.items():  # as a first execution leaves them
        state.record_event(kb, obj, "location", surface, relation="on")
    assert start_state(kb) == PUT_AWAY
    assert simulable(problem, "kitchen-sim1", start_state(kb))
    state.record_event(kb, "sugar", "location", "cabinet", relation="inside")
    assert start_state(kb)["sugar"] == "cabinet"
    assert not simulable(problem, "kitchen-sim1", start_state(kb))
    # only the problem's objects must be placed: a recipe without the sugar is simulable,
    # the sugar is set aside
    no_sugar = {**problem, "tasks": [t for t in problem["tasks"] if t["object"] != "sugar"]}
    assert simulable(no_sugar, "kitchen-sim1", start_state(kb))
    # an object the kitchen does not have is no part of its start
    crud.create(kb, "object", {"id": "mug", "type": "Item", "mass": 0.3})
    state.record_event(kb, "mug", "location", "table", relation="on")
    assert "mug" not in start_state(kb)


def _execution(problem: dict):
    from server.executions import Execution

    schedule = planner.plan(planner.Problem.from_dict(problem), method="auction").to_dict()
    return Execution(id="ex1", request="r1", recipe="unpack_groceries", schedule=schedule,
                     problem=problem)


@pytest.mark.parametrize("where, executor", [("table", "pybullet"), ("cabinet", "replay")])
def test_auto_simulates_from_the_known_state_or_replays(kb, monkeypatch, where, executor):
    from ontology import state
    from server import executions, sim_executor

    called = []

    async def simulate(runner, ex, start, added):
        called.append(("pybullet", dict(start)))

    async def replay(runner, ex):
        called.append(("replay", None))

    monkeypatch.setattr(sim_executor, "_simulate", simulate)
    monkeypatch.setattr(sim_executor, "replay", replay)
    state.record_event(kb, "sugar", "location", where, relation="on")
    runner = executions.ExecutionRunner(kb, 1000.0, scenario="kitchen-sim1")
    anyio.run(sim_executor.auto, runner, _execution(_problem()))
    assert [c[0] for c in called] == [executor]
    if executor == "pybullet":
        assert called[0][1] == {**{o: "box" for o in OBJECTS}, "sugar": "table"}


def test_the_pybullet_executor_starts_the_run_from_the_known_state(kb, monkeypatch):
    import simulator.executor
    from ontology import state
    from server import executions, sim_executor

    seen = {}

    def fake_run(schedule, problem, **kw):
        seen.update(kw)
        yield from ()

    monkeypatch.setattr(simulator.executor, "run", fake_run)
    state.record_event(kb, "milk", "location", "fridge", relation="on")
    runner = executions.ExecutionRunner(kb, 1000.0, scenario="kitchen-sim1")
    anyio.run(sim_executor.pybullet, runner, _execution(_problem()))
    assert seen["start"] == {**{o: "box" for o in OBJECTS}, "milk": "fridge"}
