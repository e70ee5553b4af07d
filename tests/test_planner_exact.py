"""Exact mode (CP-SAT) against hand-checked and brute-forced optima."""
import itertools
import math

import pytest

pytest.importorskip("ortools")

from planner import Problem, plan  # noqa: E402
from planner.generate import random_problem  # noqa: E402
from schedule_validator import violations  # noqa: E402


def identical(durations: list[float], robots: int = 2) -> dict:
    return {"locations": {"a": [0, 0]},
            "robots": [{"id": f"R{k}", "capabilities": ["C"], "location": "a"} for k in range(robots)],
            "tasks": [{"id": str(i), "capability": "C", "duration": d, "location": "a"}
                      for i, d in enumerate(durations)]}


def test_two_machine_partition_optimum():
    # 5 5 4 4 3 3 3: total 27, so >= 13.5; {5, 5, 4} / {4, 3, 3, 3} gives 14.
    d = identical([5, 5, 4, 4, 3, 3, 3])
    s = plan(Problem.from_dict(d), "exact", time_limit_s=10)
    assert s.makespan == pytest.approx(14)
    assert s.lower_bound == pytest.approx(14) and s.gap == pytest.approx(0)
    assert violations(d, s.to_dict()) == []


def test_precedence_and_capabilities_optimum():
    # Only A can do a1, a2 (10 each); only B can do b (10) which needs a1; c (10) either.
    # Best: A: a1, a2 / B: c then b (b waits for a1 at 10) -> 20.
    d = {"locations": {"x": [0, 0]},
         "robots": [{"id": "A", "capabilities": ["P", "Q"], "location": "x"},
                    {"id": "B", "capabilities": ["R", "Q"], "location": "x"}],
         "tasks": [{"id": "a1", "capability": "P", "duration": 10, "location": "x"},
                   {"id": "a2", "capability": "P", "duration": 10, "location": "x"},
                   {"id": "b", "capability": "R", "duration": 10, "location": "x", "predecessors": ["a1"]},
                   {"id": "c", "capability": "Q", "duration": 10, "location": "x"}]}
    s = plan(Problem.from_dict(d), "exact", time_limit_s=10)
    assert s.makespan == pytest.approx(20) and s.gap == pytest.approx(0)
    assert violations(d, s.to_dict()) == []


def test_mobile_robot_visits_in_the_shortest_order():
    # Robot at 0 on a line, speed 1, tasks of 1 s at 10 and 5: going to 5 first costs
    # 5 + 1 + 5 + 1 = 12; going to 10 first costs 10 + 1 + 5 + 1 = 17.
    d = {"locations": {"o": [0, 0], "p5": [5, 0], "p10": [10, 0]},
         "robots": [{"id": "v", "capabilities": ["C"], "location": "o", "speed": 1}],
         "tasks": [{"id": "far", "capability": "C", "duration": 1, "location": "p10"},
                   {"id": "near", "capability": "C", "duration": 1, "location": "p5"}]}
    s = plan(Problem.from_dict(d), "exact", time_limit_s=10)
    assert s.makespan == pytest.approx(12)
    assert s.sequences["v"] == ("near", "far")


def brute_force_optimum(d: dict) -> float:
    """Every assignment and every order per robot, timed by fixpoint iteration."""
    tasks, robots, locs = d["tasks"], d["robots"], d["locations"]
    able = [[r for r in robots if t["capability"] in r["capabilities"]
             and t["location"] in r.get("reach", locs)] for t in tasks]
    best = math.inf
    for choice in itertools.product(*able):
        groups = {r["id"]: [i for i, c in enumerate(choice) if c is r] for r in robots}
        for orders in itertools.product(*(itertools.permutations(g) for g in groups.values())):
            best = min(best, _time(d, choice, dict(zip(groups, orders))))
    return best


def _time(d, choice, orders) -> float:
    tasks, locs = d["tasks"], d["locations"]
    ids = {t["id"]: i for i, t in enumerate(tasks)}
    start = [0.0] * len(tasks)
    dur = [t.get("durations", {}).get(choice[i]["id"], t["duration"]) for i, t in enumerate(tasks)]
    for _ in range(len(tasks) + 2):
        changed = False
        for rid, order in orders.items():
            robot = next(r for r in d["robots"] if r["id"] == rid)
            sp = robot.get("speed", 0)
            here, free = robot["location"], 0.0
            for i in order:
                move = math.dist(locs[here], locs[tasks[i]["location"]]) / sp if sp else 0.0
                need = max([free + move] + [start[ids[p]] + dur[ids[p]] for p in tasks[i].get("predecessors", [])])
                if need > start[i] + 1e-9:
                    start[i], changed = need, True
                here, free = tasks[i]["location"], start[i] + dur[i]
        if not changed:
            return max(s + x for s, x in zip(start, dur))
    return math.inf  # orders contradict precedence


@pytest.mark.parametrize("seed", range(5))
def test_exact_matches_brute_force_on_tiny_problems(seed):
    d = random_problem(5, 2, seed=seed, n_capabilities=1)
    s = plan(Problem.from_dict(d), "exact", time_limit_s=10, seed=seed)
    assert violations(d, s.to_dict()) == []
    assert s.makespan == pytest.approx(brute_force_optimum(d), abs=1e-3)
    assert s.lower_bound <= s.makespan + 1e-9


def test_exact_is_never_worse_than_auction_improve():
    for seed in range(3):
        p = Problem.from_dict(random_problem(15, 3, seed=seed))
        heuristic = plan(p, "auction+improve", seed=seed)
        exact = plan(p, "exact", time_limit_s=5, seed=seed)
        assert exact.makespan <= heuristic.makespan + 1e-9
        assert exact.lower_bound >= heuristic.lower_bound - 1e-9


def test_exact_refuses_a_model_too_big_to_build():
    # One mobile robot able to do 700 tasks: 244,650 ordering pairs > 200,000.
    d = {"locations": {"a": [0, 0], "b": [1, 0]},
         "robots": [{"id": "v", "capabilities": ["C"], "location": "a", "speed": 1}],
         "tasks": [{"id": str(i), "capability": "C", "duration": 1, "location": "ab"[i % 2]}
                   for i in range(700)]}
    with pytest.raises(RuntimeError, match="auction\\+improve"):
        plan(Problem.from_dict(d), "exact", time_limit_s=1)


def test_exact_refuses_times_beyond_cp_sat_integers():
    # 2 x 1e16 s = 2e19 ms overflows CP-SAT's int64 variables (was a TypeError).
    d = identical([1e16, 1e16], robots=1)
    with pytest.raises(RuntimeError, match="auction\\+improve"):
        plan(Problem.from_dict(d), "exact", time_limit_s=1)
    s = plan(Problem.from_dict(identical([1e12, 1e12], robots=1)), "exact", time_limit_s=1)
    assert s.makespan == pytest.approx(2e12)


def test_exact_accepts_any_integer_seed():
    # CP-SAT's random_seed is 32-bit; a larger seed was a TypeError.
    d = identical([3, 2, 2])
    s = plan(Problem.from_dict(d), "exact", time_limit_s=2, seed=2 ** 40)
    assert s.makespan == pytest.approx(4) and violations(d, s.to_dict()) == []


def test_mixed_2d_3d_locations_keep_the_triangle_inequality():
    # Mixed pairs were measured in the plane but 3-D pairs in space, so r0's detour
    # loc3 (3-D) -> loc2 (2-D) -> loc0 (3-D) took 12.8 + 57.2 s against 74.1 s straight:
    # greedy found 69.96 s while exact mode's pairwise travel constraints "proved" 74.1 s
    # and returned 74.1 s (found by a brute-force audit).
    d = {"locations": {"loc0": [12.965, -16.67, 7.38], "loc1": [16.52, -8.874, -12.157],
                       "loc2": [-15.554, -14.701], "loc3": [-19.974, -19.32, -9.381],
                       "loc4": [-13.73, 17.355], "loc5": [-15.939, -5.957]},
         "robots": [{"id": "r0", "capabilities": ["carry", "grasp", "manipulate", "move"],
                     "location": "loc3", "speed": 0.5},
                    {"id": "r1", "capabilities": ["manipulate", "push"], "location": "loc5",
                     "speed": 1.0},
                    {"id": "r2", "capabilities": ["carry", "move", "sense"], "location": "loc3",
                     "speed": 1.0, "reach": ["loc1", "loc2", "loc3", "loc4"]}],
         "tasks": [{"id": "t3", "capability": "push", "duration": 0.001, "location": "loc1",
                    "release": 34},
                   {"id": "t1", "capability": "manipulate", "duration": 0.001, "location": "loc2"},
                   {"id": "t2", "capability": "move", "duration": 0.0001, "location": "loc3",
                    "durations": {"r2": 4.551280382907484e-05}},
                   {"id": "t4", "capability": "move", "duration": 0.0001, "location": "loc0"},
                   {"id": "t0", "capability": "sense", "duration": 0.001, "location": "loc2"}]}
    p = Problem.from_dict(d)
    names = list(d["locations"])
    for a, b, c in itertools.permutations(names, 3):  # one metric for every pair
        assert p.travel(0, a, c) <= p.travel(0, a, b) + p.travel(0, b, c) + 1e-9
    schedules = {m: plan(p, m, time_limit_s=5) for m in ("greedy", "auction+improve", "exact")}
    best = min(s.makespan for s in schedules.values())
    assert schedules["exact"].makespan <= best + 1e-6
    for s in schedules.values():
        assert s.lower_bound <= best + 1e-6
        assert violations(d, s.to_dict()) == []
