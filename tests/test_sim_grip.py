"""The grip: a released item falls, a task whose item ends lying is not done (the level carry
itself: tests/test_sim_exec.py)."""
import math

import numpy as np
import pybullet as p
import pytest

import planner
from planner.scenario import scenario_dict
from simulator import grip, motion
from simulator.executor import UPRIGHT_TOLERANCE, run
from simulator.world import Kitchen


@pytest.fixture(scope="module")
def kitchen():
    k = Kitchen("kitchen-sim1")
    yield k
    k.close()


def test_a_released_item_falls_even_if_it_fell_asleep_in_the_hand(kitchen):
    # Items may sleep (cheap resting piles); one asleep when let go hung in the air.
    kitchen.reset()
    body = kitchen.objects["coffee"]
    xyz = motion.slot_xyz(kitchen, "coffee", "table_left") + np.array([0.0, 0.0, 0.04])
    p.resetBasePositionAndOrientation(body, xyz.tolist(), (0, 0, 0, 1), physicsClientId=kitchen.cid)
    cid = grip.grasp(kitchen, "M1", "coffee")
    p.changeDynamics(body, -1, activationState=p.ACTIVATION_STATE_SLEEP, physicsClientId=kitchen.cid)
    grip.release(kitchen, cid)
    for _ in range(60):
        kitchen.step()
    assert kitchen.object_pose("coffee")[0][2] < xyz[2] - 0.03
    assert kitchen.surface_of("coffee") == "table"
    kitchen.reset()


def test_hold_level_needs_a_held_item(kitchen):
    with pytest.raises(ValueError, match="not held"):
        grip.hold_level(kitchen, "milk")


def test_an_item_put_down_lying_does_not_count_as_done(kitchen):
    # sim1 task 0: M0 takes the sugar out of the box onto table_left. Once it is let go we
    # knock it over where it lies: on the right surface, but not standing.
    kitchen.reset()
    data = scenario_dict("kitchen-sim1")
    data["tasks"] = [t for t in data["tasks"] if t["id"] == "0"]
    problem = planner.Problem.from_dict(data)
    schedule = {"assignments": [{"task": "0", "robot": "M0", "start": 0.0, "finish": 30.0}]}
    tipped = False
    for ev in run(schedule, problem, kitchen=kitchen):
        if ev["event"] == "object_moved" and not tipped:
            pos, _ = kitchen.object_pose("sugar")
            lying = p.getQuaternionFromEuler((math.pi / 2, 0, 0))
            # on its side on the table: its 0.11 m depth is now its height
            p.resetBasePositionAndOrientation(kitchen.objects["sugar"], [pos[0], pos[1], 0.75 + 0.056],
                                              lying, physicsClientId=kitchen.cid)
            tipped = True
    record = ev["result"].records["0"]
    assert tipped
    assert record.final_surface == "table" and record.target_surface == "table"
    assert record.final_tilt > UPRIGHT_TOLERANCE
    assert not record.ok
    assert any("not standing" in n for n in record.notes)
    assert record.to_dict()["final_tilt"] == pytest.approx(record.final_tilt, abs=1e-3)
    kitchen.reset()
