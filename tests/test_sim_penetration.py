"""A carried item or an arm that goes into the furniture is reported on the task's record
(simulator.penetration): the part, the depth, what went in; a clean carry reports nothing."""
import numpy as np
import pybullet as p
import pytest

import planner
from clients.cli.simulate import format_table
from simulator import executor, grip, motion
from simulator.executor import execute
from simulator.world import Kitchen

DOWN = (0.0, 0.0, -1.0)


@pytest.fixture(scope="module")
def kitchen():
    k = Kitchen("kitchen-sim1")
    yield k
    k.close()


def one_task(robot: str, obj: str, location: str):
    base = planner.load_scenario("kitchen-sim1").to_dict()
    problem = planner.Problem.from_dict({
        "name": "kitchen-sim1", "locations": base["locations"], "robots": base["robots"],
        "tasks": [{"id": "a", "capability": "PickAndPlace", "duration": 30.0,
                   "location": location, "action": "store", "object": obj}]})
    schedule = {"assignments": [{"task": "a", "robot": robot, "start": 0.0, "finish": 30.0}]}
    return schedule, problem


def through_the_tap(kitchen, agent, obj, place, speed, log):
    """A carry the executor's own would never make: the sugar, picked up on the table left
    of the sink, is carried at 15 cm over the table straight through the tap (x 0.06-0.09,
    y -0.03-0)."""
    z = kitchen.surfaces["table"].z + kitchen.specs[obj].height / 2 + 0.001
    p.resetBasePositionAndOrientation(kitchen.objects[obj], (-0.1, 0.06, z), (0, 0, 0, 1),
                                      physicsClientId=kitchen.cid)
    pick = np.array([-0.1, 0.06, z])
    above = pick + [0.0, 0.0, 0.07]
    q = motion.first_grasp(kitchen, agent, above, DOWN)
    yield from motion.move_joints(kitchen, agent, [q])
    down = motion.line(above, pick)
    yield from motion.move_joints(kitchen, agent, motion.ik_chain(
        kitchen, agent, down, np.tile(DOWN, (len(down), 1)), q), down)
    cid = grip.grasp(kitchen, agent, obj)
    log.append(("grasp", agent, obj))
    way = [pick, above, np.array([-0.1, -0.015, above[2]]), np.array([0.12, -0.015, above[2]])]
    pts = np.concatenate([motion.line(a, b)[1:] for a, b in zip(way, way[1:])])
    yield from motion.move_joints(kitchen, agent, motion.ik_chain(
        kitchen, agent, pts, np.tile(DOWN, (len(pts), 1)), kitchen.arm_q(agent)), pts)
    grip.release(kitchen, cid)
    log.append(("release", agent, obj))
    yield from motion.wait(0.5)


def test_a_carry_through_the_tap_is_reported_with_the_part_and_the_depth(kitchen,
                                                                        monkeypatch):
    monkeypatch.setattr(executor, "pick_and_place", through_the_tap)
    events = []
    result = execute(*one_task("M1", "sugar", "table_center"), kitchen=kitchen,
                     on_event=events.append)
    pen = result.records["a"].penetration
    assert pen is not None
    went = {(c["by"], c["part"]): c["depth"] for c in pen["contacts"]}
    # the sugar is 7 cm wide: the tap (3 cm thick) stops it, the force-bounded grip gives
    assert went[("sugar", "tap")] > 0.01
    # and the hand's last link sweeps through the tap after it
    arm = [d for (by, part), d in went.items() if by.startswith("M1 link") and part == "tap"]
    assert arm and max(arm) > 0.03
    assert pen["depth"] == max(went.values())
    assert (pen["by"], pen["part"]) in went and went[(pen["by"], pen["part"])] == pen["depth"]
    assert 0.0 < pen["time"] <= result.records["a"].finish
    # nothing else in the kitchen was touched: every contact is with the tap
    assert {part for _, part in went} == {"tap"}
    # the run's outputs carry it: the finished event and the result's dict
    finished = [e for e in events if e["event"] == "task_finished"]
    assert finished[0]["penetration"] == pen
    assert result.to_dict()["tasks"][0]["penetration"] == pen


def test_a_clean_carry_reports_none(kitchen):
    # M1 takes the sugar from the table into the fridge: it stands on the table as it is
    # grasped and is set down on the shelf (resting contacts), touching nothing on the way
    events = []
    result = execute(*one_task("M1", "sugar", "fridge_shelf"), kitchen=kitchen,
                     start={"sugar": "table_center"}, on_event=events.append)
    rec = result.records["a"]
    assert rec.ok, rec.error
    assert rec.penetration is None
    assert [e["penetration"] for e in events if e["event"] == "task_finished"] == [None]
    assert result.to_dict()["tasks"][0]["penetration"] is None


def test_simulate_prints_the_penetrations_after_the_table():
    pen = {"depth": 0.0512, "part": "right_cupboard left wall", "by": "M2 link6",
           "time": 87.4, "contacts": [
               {"by": "M2 link6", "part": "right_cupboard left wall", "depth": 0.0512},
               {"by": "tomato", "part": "right_cupboard_middle", "depth": 0.0081}]}
    task = {"task": "6", "start": 75.0, "finish": 97.9, "agent": "M2", "agents": ["M2"],
            "planned_start": 75.0, "planned_finish": 100.0, "object": "tomato",
            "final_surface": "right_cupboard_middle", "ok": True, "error": "",
            "handover_points": [], "notes": []}
    data = {"tasks": [{**task, "penetration": pen}, {**task, "task": "7", "penetration": None}],
            "makespan": 97.9, "planned_makespan": 100.0, "disturbances": []}
    lines = format_table(data).splitlines()
    at = lines.index("tasks whose item or arm went into the furniture: 1")
    assert lines[at + 1].split() == [
        "6", "M2", "M2", "link6", "went", "5.1", "cm", "into", "the", "right_cupboard", "left",
        "wall", "at", "87.4", "s;", "also", "tomato", "0.8", "cm", "into", "the",
        "right_cupboard_middle"]
    assert len(lines) == at + 2  # task 7 went into nothing
    clean = format_table({**data, "tasks": [data["tasks"][1]]})
    assert "furniture" not in clean
