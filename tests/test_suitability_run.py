"""The paper's two handovers (section 5, Table 4) in real executions with the suitability
policy: kitchen-sim1 task 9 shared M1 → M2 on the table; in kitchen-sim2 M0 carries the pasta
towards the centre and CAPDI takes over. Items still end where Table 3 says; hysteresis;
determinism with the policy on."""
import numpy as np
import pybullet as p
import pytest

import planner
from planner.scenario import scenario_dict, scenario_info
from simulator.executor import execute, run
from simulator.manipulation import reaches
from simulator.motion import SLOTS
from simulator.suitability.kitchen_policy import DEFAULT_HYSTERESIS, kitchen_handover_policy
from simulator.world import Kitchen

FINAL = {"sugar": "left_cupboard_lower", "coffee": "left_cupboard_middle",
         "tomato": "right_cupboard_middle", "pasta": "right_cupboard_middle",
         "milk": "fridge", "juice": "fridge"}


def execute_with_policy(scenario, hysteresis=DEFAULT_HYSTERESIS, tasks=None, method="auction"):
    d = scenario_dict(scenario)
    if tasks is not None:
        d["tasks"] = [t for t in d["tasks"] if t["id"] in tasks]
    problem = planner.Problem.from_dict(d)
    schedule = planner.plan(problem, method=method)
    events = []
    result = execute(schedule, problem, on_event=events.append,
                     handover_policy=kitchen_handover_policy(scenario, hysteresis))
    return result, events


@pytest.fixture(scope="module")
def sim1():
    return execute_with_policy("kitchen-sim1")


@pytest.fixture(scope="module")
def sim2():
    return execute_with_policy("kitchen-sim2")


def handovers(result):
    return sum(len(r.agents) - 1 for r in result.records.values())


@pytest.mark.parametrize("run", ["sim1", "sim2"])
def test_every_item_still_ends_where_table3_says(run, request):
    result, _ = request.getfixturevalue(run)
    assert result.ok, {t: (r.agents, r.error, r.notes) for t, r in result.records.items() if not r.ok}
    assert result.objects == FINAL
    assert handovers(result) >= 1


def test_the_improved_sim2_schedule_executes_too():
    # auction+improve (the service's default) orders and times sim2's tasks differently
    # from the auction (in sim1 it keeps the auction's schedule): the milk was handed over
    # against the grocery box's front wall and tipped into the box, shoving the juice and
    # the coffee (3 tasks failed)
    result, _ = execute_with_policy("kitchen-sim2", method="auction+improve")
    assert result.objects == FINAL, {t: (r.agents, r.error) for t, r in result.records.items()
                                     if not r.ok}
    assert result.ok


def test_sim1_task9_is_shared_m1_then_m2_on_the_table(sim1):
    result, events = sim1
    rec = result.records["9"]
    assert rec.agents == ["M1", "M2"] and rec.ok
    (point,) = rec.handover_points
    pick = np.asarray(SLOTS["table_center"]["pasta"])  # where M1 picks it
    # M1 carried it towards M2 (right, +x) and set it down on the table, where both reach
    assert point[0] > pick[0] + 0.02 and abs(point[2] - 0.847) < 0.01
    kitchen = Kitchen("kitchen-sim1")
    try:
        assert reaches(kitchen, "M1", np.asarray(point)) and reaches(kitchen, "M2", np.asarray(point))
    finally:
        kitchen.close()
    ev = [e for e in events if e["event"] == "handover" and e["task"] == "9"]
    assert ev and ev[0]["agents"] == ["M1", "M2"] and ev[0]["points"] == [point]
    # M1 let go of it while the task ran; M2 then still had to pick and store it
    (let_go,) = rec.handover_times
    assert rec.start < let_go < rec.finish and ev[0]["times"] == [let_go]


def test_sim2_m0_hands_the_pasta_to_capdi_towards_the_centre(sim2):
    # In our schedule M0 is busy when task 8 starts, so the M0 → CAPDI share happens in task 7
    # (M0 unpacks the pasta; CAPDI brings it on to table_left).
    result, _ = sim2
    shared = {t: r.agents for t, r in result.records.items() if r.object == "pasta" and len(r.agents) > 1}
    assert ["M0", "CAPDI"] in shared.values()
    task = next(t for t, a in shared.items() if a[:2] == ["M0", "CAPDI"])
    point = result.records[task].handover_points[0]
    assert point[0] > -0.64  # out of the box (its east edge), towards the centre


def test_without_hysteresis_handovers_do_not_decrease_and_a_large_margin_removes_them(sim1, sim2):
    default = handovers(sim1[0]) + handovers(sim2[0])
    zero = sum(handovers(execute_with_policy(s, 0.0)[0]) for s in ("kitchen-sim1", "kitchen-sim2"))
    large = sum(handovers(execute_with_policy(s, 1.0)[0]) for s in ("kitchen-sim1", "kitchen-sim2"))
    assert zero >= default > large
    # with a margin no Φ can exceed, only forced handovers remain (a holder that cannot go on)


def test_without_hysteresis_handovers_multiply_in_a_real_run():
    # The tomato's branch alone (tasks 4 → 5 → 6, kitchen-sim1): every other agent is free
    # for each task, so Φ curves that cross by a little along a carry are acted upon.
    counts = {}
    for margin in (0.0, DEFAULT_HYSTERESIS):
        result, _ = execute_with_policy("kitchen-sim1", margin, tasks={"4", "5", "6"})
        assert result.ok, {t: (r.agents, r.error) for t, r in result.records.items()}
        assert result.objects["tomato"] == "right_cupboard_middle"
        counts[margin] = handovers(result)
    assert counts[0.0] > counts[DEFAULT_HYSTERESIS] >= 1


@pytest.mark.parametrize("run", ["sim1", "sim2"])
def test_every_split_the_policy_proposes_is_carried_out(run, request):
    # a proposed split that an agent could not carry out is replaced by the allocated agent
    # alone and noted; the policy checks reach (with a placing tolerance) and that every
    # taker can finish, so none of its splits is rejected
    result, _ = request.getfixturevalue(run)
    assert not [(t, r.notes) for t, r in result.records.items()
                if any("rejected" in n for n in r.notes)]


def paper_schedule(scenario):
    """The paper's Table 4 schedule as allocated before the suitability stage (its text:
    task 9 was M2's in simulation 1, task 8 CAPDI's in simulation 2)."""
    first = {"M1+M2": "M2", "M0+Ca": "CAPDI", "Capdi": "CAPDI"}
    rows = scenario_info(scenario)["paper_schedule"]
    return {"assignments": [{"task": t, "robot": first.get(a, a), "start": s, "finish": f}
                            for t, s, f, a in rows]}


@pytest.fixture(scope="module")
def paper_runs():
    """Executions of the paper's own schedules (result, events), run on first use."""
    runs = {}

    def run(scenario):
        if scenario not in runs:
            problem = planner.Problem.from_dict(scenario_dict(scenario))
            events = []
            result = execute(paper_schedule(scenario), problem, on_event=events.append,
                             handover_policy=kitchen_handover_policy(scenario))
            runs[scenario] = result, events
        return runs[scenario]
    return run


@pytest.mark.parametrize("scenario", ["kitchen-sim1", "kitchen-sim2"])
def test_the_papers_own_schedules_execute(scenario, paper_runs):
    # sim1's used to fail: M0 carried the milk over the juice in the box and tipped it, and
    # the pasta's descent knocked the juice on table_left (carries planned before a
    # neighbour arrived); now carries keep clear of standing items and reserved places
    result, _ = paper_runs(scenario)
    assert result.objects == FINAL, {t: (r.agents, r.error) for t, r in result.records.items()
                                     if not r.ok}
    assert result.ok


def test_a_knocked_item_is_reported_with_the_tasks_running_then():
    # the sugar is thrown out of the grocery box while M0 carries the pasta (task 7)
    d = scenario_dict("kitchen-sim1")
    d["tasks"] = [{**t, "predecessors": []} for t in d["tasks"] if t["id"] == "7"]
    problem = planner.Problem.from_dict(d)
    kitchen = Kitchen("kitchen-sim1")
    events = []
    try:
        for ev in run(planner.plan(problem, method="auction"), problem, kitchen=kitchen):
            events.append(ev)
            if ev["event"] == "object_grasped":
                p.resetBaseVelocity(kitchen.objects["sugar"], [0.0, -1.5, 1.0],
                                    physicsClientId=kitchen.cid)
    finally:
        kitchen.close()
    result = events[-1]["result"]
    (first, *_) = [d for d in result.disturbances if d["object"] == "sugar"]
    assert first["tasks"] == ["7"]
    assert np.linalg.norm(np.subtract(first["position"], first["from"])) > 0.05
    assert first["from"] == pytest.approx([-0.94, 0.14, 0.84], abs=0.01)  # where it stood
    assert [e for e in events if e["event"] == "object_disturbed"] == [
        {"event": "object_disturbed", **d} for d in result.disturbances]
    assert all(d["object"] == "sugar" for d in result.disturbances)
    assert result.records["7"].ok  # the pasta still arrives


def test_deterministic_with_the_policy_on(sim1):
    again, _ = execute_with_policy("kitchen-sim1")
    assert again.to_dict() == sim1[0].to_dict()
