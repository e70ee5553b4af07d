"""Carries keep clear of the other items (simulator.clearance) and handover points keep clear
of the grocery box: hand-made cases in a real kitchen."""
import math

import numpy as np
import pybullet as p
import pytest

from simulator import clearance
from simulator.clearance import Footprint
from simulator.manipulation import handover_point
from simulator.motion import MotionError
from simulator.world import OBJECTS, Kitchen


@pytest.fixture()
def kitchen():
    k = Kitchen("kitchen-sim1")
    yield k
    k.close()


def stand(kitchen, name, x, y, yaw=0.0):
    """Put ``name`` upright on the table at (x, y) and let it settle."""
    z = kitchen.surfaces["table"].z + OBJECTS[name].height / 2 + 0.001
    p.resetBasePositionAndOrientation(kitchen.objects[name], (x, y, z),
                                      p.getQuaternionFromEuler((0, 0, yaw)),
                                      physicsClientId=kitchen.cid)
    for _ in range(30):
        kitchen.step()
    return np.asarray(kitchen.object_pose(name)[0])


def test_footprints_touch_by_their_real_shapes():
    box = Footprint((0.05, 0.02), 0.0)       # 10 cm along x, 4 cm along y
    turned = Footprint((0.05, 0.02), math.pi / 2)
    round_ = Footprint((0.03,), 0.0)
    centres = np.array([[0.0, 0.0], [0.0, 0.049], [0.0, 0.051], [0.079, 0.0], [0.081, 0.0]])
    # a circle of 3 cm beside a 10x4 cm box at the origin: it touches up to 2 + 3 cm in y
    # and 5 + 3 cm in x
    assert clearance._within(centres, round_, np.zeros(2), box, 0.0).tolist() == [
        True, True, False, True, False]
    # two boxes 6 cm apart along y: parallel (4 cm wide) they are clear, one turned they
    # overlap (its half length 5 cm + 2 cm > 6 cm)
    at = np.array([[0.0, 0.06]])
    assert not clearance._within(at, box, np.zeros(2), box, 0.0)[0]
    assert clearance._within(at, turned, np.zeros(2), box, 0.0)[0]
    # the gap grows the obstacle
    assert clearance._within(at, box, np.zeros(2), box, 0.025)[0]


def test_the_lowest_clear_path_passes_over_an_item_and_is_straight_without_one(kitchen):
    a = np.array([-0.70, -0.06, 1.00])
    b = np.array([-0.30, -0.06, 1.00])
    empty = clearance.envelope(kitchen, "pasta", a, b)
    assert np.allclose(empty[:, 2], 1.0) and np.allclose(empty[[0, -1]], [a, b])
    juice = stand(kitchen, "juice", -0.50, -0.06)
    way = clearance.envelope(kitchen, "pasta", a, b)
    top = juice[2] + OBJECTS["juice"].height / 2
    over = np.linalg.norm(way[:, :2] - juice[:2], axis=1) < 0.045 + 0.025
    need = top + clearance.GAP + OBJECTS["pasta"].height / 2
    assert over.any() and (way[over, 2] >= need - 1e-6).all()
    assert np.allclose(way[[0, -1]], [a, b])
    assert clearance.collisions(kitchen, "pasta", way, []) == []
    assert clearance.collisions(kitchen, "pasta", empty, []) == ["juice"]


def test_a_place_another_task_reserved_is_an_obstacle_before_the_item_arrives(kitchen):
    a = np.array([-0.70, -0.06, 1.00])
    b = np.array([-0.30, -0.06, 1.00])
    straight = clearance.envelope(kitchen, "pasta", a, b)
    assert clearance.collisions(kitchen, "pasta", straight, []) == []
    coming = np.array([-0.50, -0.06, kitchen.surfaces["table"].z + 0.11])
    kitchen.reserved["juice"] = coming  # the juice is still in the box
    try:
        assert clearance.collisions(kitchen, "pasta", straight, []) == ["juice"]
        way = clearance.envelope(kitchen, "pasta", a, b)
        assert way[:, 2].max() >= coming[2] + 0.11 + clearance.GAP + 0.095 - 1e-6
    finally:
        kitchen.reserved.clear()


def test_the_approach_legs_are_not_checked(kitchen):
    # an item put down 9 cm from a neighbour goes straight down beside it: no hit there
    stand(kitchen, "milk", -0.49, -0.06)
    place = np.array([-0.40, -0.05, kitchen.surfaces["table"].z + 0.095 + 0.002])
    down = place + np.linspace(0.3, 0.0, 16)[:, None] * np.array([0.0, 0.0, 1.0])
    legs = clearance.legs_of(place + [0.3, 0, 0], place + [0.3, 0, 0.12],
                             place + [0, 0, 0.12], place)
    assert clearance.collisions(kitchen, "pasta", down, legs) == []
    sideways = place + np.linspace(-0.15, 0.0, 16)[:, None] * np.array([1.0, 0.0, 0.0])
    assert clearance.collisions(kitchen, "pasta", sideways, legs) == ["milk"]


def test_no_handover_point_against_the_grocery_box(kitchen):
    box = kitchen.surfaces["box"]
    x0, x1, y0, _ = box.rect
    # the milk set down just in front of the box would stand on its front wall
    with pytest.raises(MotionError, match="against the box"):
        handover_point(kitchen, "milk", np.array([(x0 + x1) / 2, y0 - 0.03, 1.0]))
    clear = handover_point(kitchen, "milk", np.array([(x0 + x1) / 2, y0 - 0.08, 1.0]))
    assert clear[2] == pytest.approx(kitchen.surfaces["table"].z + 0.10 + 0.002)


def test_a_carry_with_no_clear_path_says_so_in_the_task_record(kitchen, monkeypatch):
    # sim1 task 0: M0 takes the sugar out of the box onto table_left. A place reserved by
    # another running task lies on its planned carry (the planned height counts only items
    # standing now), and no detour is offered: the planned carry is kept, and noted.
    import planner
    from planner.scenario import scenario_dict
    from simulator import manipulation
    from simulator.executor import execute

    data = scenario_dict("kitchen-sim1")
    data["tasks"] = [t for t in data["tasks"] if t["id"] == "0"]
    problem = planner.Problem.from_dict(data)
    schedule = {"assignments": [{"task": "0", "robot": "M0", "start": 0.0, "finish": 30.0}]}
    pick = np.asarray(kitchen.object_pose("sugar")[0])
    place = manipulation.motion.slot_xyz(kitchen, "sugar", "table_left")
    midway = (pick + place) / 2
    kitchen.reserved["coffee"] = np.array([midway[0], midway[1], 0.75 + OBJECTS["coffee"].height / 2])
    assert clearance.collisions(kitchen, "sugar", manipulation.planned_waypoints(kitchen, "sugar", place),
                                clearance.legs_of(pick, pick + [0, 0, 0.12], place + [0, 0, 0.12], place))
    monkeypatch.setattr(clearance, "detours", lambda *a, **k: [])
    record = execute(schedule, problem, kitchen=kitchen).records["0"]
    assert any("no carry clear of the other items" in n for n in record.notes), record.notes
    monkeypatch.undo()
    kitchen.reset()
    kitchen.reserved.clear()
    record = execute(schedule, problem, kitchen=kitchen).records["0"]
    assert not any("clear of the other items" in n for n in record.notes)
