"""The auction's incremental bookkeeping equals a from-scratch recomputation."""
import pytest

from planner import Problem, plan
from planner.auction import _Auction, bottom_levels
from planner.generate import random_problem
from planner.timing import TravelTable, earliest_times


def finished(problem: Problem, **options) -> _Auction:
    a = _Auction(problem, options.get("bid_rule", "makespan"), options.get("priority", True),
                 options.get("lookahead", True), TravelTable(problem))
    a.run()
    return a


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("size", [(15, 3), (60, 6)])
def test_incremental_times_and_tails_match_recomputation(seed, size):
    p = Problem.from_dict(random_problem(*size, seed=seed))
    a = finished(p)
    start, finish = earliest_times(p, a.seq)
    assert a.start == pytest.approx(start) and a.finish == pytest.approx(finish)
    # Tails from scratch: longest path from each start to a sink over precedence and
    # robot-order arcs (all tasks are scheduled, so no lookahead term remains beyond
    # the fastest-duration bottom levels, which real tails dominate).
    tr = TravelTable(p)
    robot_of = {t: k for k, s in enumerate(a.seq) for t in s}
    nxt = {s[i]: s[i + 1] for s in a.seq for i in range(len(s) - 1)}
    tail = {}
    for t in sorted(range(len(p.tasks)), key=lambda t: -start[t]):
        d = p.durations[t][robot_of[t]]
        options = [tail[j] for j in p.succs[t]]
        if t in nxt:
            options.append(tr.between(robot_of[t], t, nxt[t]) + tail[nxt[t]])
        tail[t] = d + max([0.0] + options)
    assert a.tail == pytest.approx([tail[t] for t in range(len(p.tasks))])
    assert a.makespan == pytest.approx(max(finish))


def test_no_task_scheduled_before_its_predecessors_even_with_insertions():
    for seed in range(10):
        p = Problem.from_dict(random_problem(40, 4, seed=seed))
        a = finished(p, priority=False)
        assert earliest_times(p, a.seq) is not None  # consistent: no cycle


def test_bottom_levels_by_hand():
    d = {"locations": {"x": [0, 0]},
         "robots": [{"id": "r", "capabilities": ["C"], "location": "x"}],
         "tasks": [{"id": "a", "capability": "C", "duration": 3, "location": "x"},
                   {"id": "b", "capability": "C", "duration": 4, "location": "x", "predecessors": ["a"]},
                   {"id": "c", "capability": "C", "duration": 1, "location": "x", "predecessors": ["a"]}]}
    assert bottom_levels(Problem.from_dict(d)) == [7, 4, 1]


def test_a_finish_at_its_deadline_up_to_float_rounding_is_on_time_when_bidding():
    # T on R1 ends at 0.1 + 0.2 = 0.30000000000000004, its deadline 0.3 in floats: on time,
    # as the schedule check counts it. Counted late, the bid went to R2, in front of U (10.25).
    problem = Problem.from_dict({
        "locations": {"a": [0, 0]},
        "robots": [{"id": "R1", "capabilities": ["C"], "location": "a"},
                   {"id": "R2", "capabilities": ["C", "D"], "location": "a"}],
        "tasks": [{"id": "U", "capability": "D", "duration": 10, "location": "a"},
                  {"id": "T", "capability": "C", "duration": 0.2, "location": "a",
                   "release": 0.1, "deadline": 0.3, "durations": {"R2": 0.15}}]})
    schedule = plan(problem, "auction").to_dict()
    assert {a["task"]: a["robot"] for a in schedule["assignments"]} == {"U": "R2", "T": "R1"}
    assert schedule["makespan"] == 10.0 and schedule["late"] == []
