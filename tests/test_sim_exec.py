"""Executing schedules in the kitchen: real pick-and-place, whole scenarios, handover hook."""
import math

import numpy as np
import pybullet as p
import pytest

import planner
from planner.scenario import scenario_dict
from simulator import manipulation, motion
from simulator.executor import ExecutionError, execute, run
from simulator.world import Kitchen

# Table 3: where each item must end.
FINAL = {"sugar": "left_cupboard_lower", "coffee": "left_cupboard_middle",
         "tomato": "right_cupboard_middle", "pasta": "right_cupboard_middle",
         "milk": "fridge", "juice": "fridge"}


@pytest.fixture(scope="module")
def kitchen():
    k = Kitchen("kitchen-sim1")
    yield k
    k.close()


@pytest.fixture(scope="module")
def sim1(kitchen):
    problem = planner.load_scenario("kitchen-sim1")
    schedule = planner.plan(problem, method="auction").to_dict()
    events = []
    result = execute(schedule, problem, kitchen=kitchen, on_event=events.append)
    return problem, schedule, result, events


def test_pick_and_place_ends_on_the_shelf_standing_and_carries_the_item_upright(kitchen):
    # Top-down off the table, horizontal into the cupboard: the hand turns 90 degrees on the
    # way. A rigid grasp carried the sugar upside down (180 degrees) and left it lying.
    kitchen.reset()
    start = motion.slot_xyz(kitchen, "sugar", "table_left")
    p.resetBasePositionAndOrientation(kitchen.objects["sugar"], start.tolist(), (0, 0, 0, 1),
                                      physicsClientId=kitchen.cid)
    place = motion.slot_xyz(kitchen, "sugar", "left_cupboard_lower")
    held_tilts, hand_tilts = [], []
    for _ in manipulation.pick_and_place(kitchen, "M0", "sugar", place, 0.0, []):
        kitchen.step()
        if "sugar" in kitchen.held and kitchen.object_pose("sugar")[0][2] > start[2] + 0.05:
            held_tilts.append(kitchen.tilt_of("sugar"))
            hand_z = kitchen.tool_pose("M0")[:3, 2]
            hand_tilts.append(math.degrees(math.acos(np.clip(-hand_z[2], -1, 1))))
    for _ in range(30):
        kitchen.step()
    shelf = kitchen.surface_body["left_cupboard_lower"]
    contacts = p.getContactPoints(kitchen.objects["sugar"], shelf, physicsClientId=kitchen.cid)
    assert contacts, "the sugar does not touch the lower shelf"
    assert kitchen.surface_of("sugar") == "left_cupboard_lower"
    assert held_tilts, "the sugar was never lifted"
    assert max(hand_tilts) > 80  # the hand did turn from pointing down to horizontal
    assert max(held_tilts) < 15
    assert kitchen.tilt_of("sugar") < 3
    pos, _ = kitchen.object_pose("sugar")
    assert np.linalg.norm(pos[:2] - place[:2]) < 0.012  # put down where it was aimed
    kitchen.reset()


def test_kitchen_sim1_every_item_ends_where_table3_says(sim1):
    problem, schedule, result, _ = sim1
    assert result.ok, [r.to_dict() for r in result.records.values() if not r.ok]
    assert result.objects == FINAL


def test_kitchen_sim1_timing_respects_schedule_and_precedence(sim1):
    problem, schedule, result, _ = sim1
    planned = {a["task"]: a for a in schedule["assignments"]}
    for t in problem.tasks:
        rec = result.records[t.id]
        assert rec.start >= planned[t.id]["start"] - 1e-9
        assert rec.finish > rec.start
        for pid in t.predecessors:
            assert rec.start >= result.records[pid].finish - 1e-9
    # one agent never runs two tasks at once
    by_agent = {}
    for rec in result.records.values():
        by_agent.setdefault(rec.agents[0], []).append((rec.start, rec.finish))
    for spans in by_agent.values():
        spans.sort()
        assert all(a[1] <= b[0] + 1e-9 for a, b in zip(spans, spans[1:]))
    assert result.makespan == max(r.finish for r in result.records.values())
    # robots worked in parallel: the measured makespan is well below the sum of durations
    assert result.makespan < 0.6 * sum(r.finish - r.start for r in result.records.values())


def test_progress_events_stream_the_run(sim1):
    _, _, result, events = sim1
    kinds = [e["event"] for e in events]
    assert kinds.count("task_started") == kinds.count("task_finished") == 14
    assert kinds[-1] == "done" and events[-1]["result"] is result
    assert kinds.count("object_moved") >= 14
    times = [e["time"] for e in events]
    assert times == sorted(times)


def test_execution_is_deterministic(sim1, kitchen):
    problem, schedule, result, _ = sim1
    again = execute(schedule, problem, kitchen=kitchen)
    assert again.to_dict() == result.to_dict()


def _pasta_problem():
    d = scenario_dict("kitchen-sim1")
    d["tasks"] = [t for t in d["tasks"] if t["id"] in ("7", "8", "9")]
    return planner.Problem.from_dict(d)


def test_handover_policy_segments_are_executed(kitchen):
    problem = _pasta_problem()
    schedule = planner.plan(problem, method="auction").to_dict()
    seen = {}

    def policy(task, waypoints, current, free, kitchen):
        seen[task["id"]] = (current, list(free), len(waypoints))
        if task["id"] != "9":
            return [(current, 0, len(waypoints) - 1)]
        # M1 carries the pasta 3+ cm along the path and puts it down on the table where both
        # reach; M2 takes over
        k = next(i for i, w in enumerate(waypoints) if w[0] >= waypoints[0, 0] + 0.03
                 and all(manipulation.reaches(kitchen, a, manipulation.handover_point(
                     kitchen, "pasta", w)) for a in ("M1", "M2")))
        return [("M1", 0, k), (current, k, len(waypoints) - 1)]

    events = list(run(schedule, problem, handover_policy=policy, kitchen=kitchen))
    result = events[-1]["result"]
    rec = result.records["9"]
    assert seen["9"][0] == "M2" and "M2" not in seen["9"][1] and "M1" in seen["9"][1]
    assert rec.agents == ["M1", "M2"] and len(rec.handover_points) == 1
    assert rec.ok and result.objects["pasta"] == "right_cupboard_middle"
    assert any(e["event"] == "handover" and e["task"] == "9" for e in events)


def test_bad_schedules_are_rejected_with_the_field_named(kitchen):
    problem = _pasta_problem()
    schedule = planner.plan(problem, method="auction").to_dict()
    bad = {"assignments": [dict(a, robot="R9") for a in schedule["assignments"]]}
    with pytest.raises(ExecutionError, match=r"assignments\[0\]\.robot"):
        execute(bad, problem, kitchen=kitchen)
    with pytest.raises(ExecutionError, match="not scheduled"):
        execute({"assignments": schedule["assignments"][:1]}, problem, kitchen=kitchen)

    def broken(task, waypoints, current, free, kitchen):
        return [(current, 0, 1)]

    with pytest.raises(ExecutionError, match="handover_policy"):
        execute(schedule, problem, handover_policy=broken, kitchen=kitchen)


def test_unreachable_handover_split_falls_back_to_the_assigned_agent(kitchen):
    # the problem declares that M2 reaches table_left, so that what refuses the split is
    # the physics: its arm cannot pick the pasta up by the box
    d = scenario_dict("kitchen-sim1")
    d["tasks"] = [t for t in d["tasks"] if t["id"] in ("7", "8", "9")]
    for r in d["robots"]:
        if r["id"] == "M2":
            r["reach"] = [*r["reach"], "table_left"]
    problem = planner.Problem.from_dict(d)
    schedule = planner.plan(problem, method="auction").to_dict()

    def policy(task, waypoints, current, free, kitchen):
        if task["id"] != "7":
            return [(current, 0, len(waypoints) - 1)]
        k = len(waypoints) - 4  # on the table near the place, clear of the grocery box
        return [(current, 0, k), ("M2", k, len(waypoints) - 1)]  # M2 cannot reach the box side

    result = execute(schedule, problem, handover_policy=policy, kitchen=kitchen)
    rec = result.records["7"]
    assert rec.agents == ["M0"] and rec.ok
    assert rec.notes and "M2" in rec.notes[0] and "cannot reach" in rec.notes[0]
