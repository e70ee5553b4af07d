"""Every method's schedules satisfy every constraint (checked by the independent validator)."""
import pytest

from planner import METHODS, Problem, plan
from planner.generate import random_problem
from schedule_validator import violations

FAST = ("greedy", "auction", "auction+improve")


@pytest.mark.parametrize("method", FAST)
@pytest.mark.parametrize("bid_rule", ["makespan", "increase"])
@pytest.mark.parametrize("size", [(1, 1), (8, 2), (25, 4), (60, 6)])
def test_random_schedules_are_valid(method, bid_rule, size):
    for seed in range(3):
        d = random_problem(*size, seed=seed)
        s = plan(Problem.from_dict(d), method, bid_rule=bid_rule, time_limit_s=0.2, seed=seed)
        assert violations(d, s.to_dict()) == []
        assert s.method == method


def test_validator_catches_a_broken_schedule():
    d = random_problem(8, 2, seed=1)
    out = plan(Problem.from_dict(d), "auction").to_dict()
    out["assignments"][0]["start"] -= 1.0
    assert violations(d, out)


def test_improve_is_never_worse_than_the_auction():
    for seed in range(6):
        p = Problem.from_dict(random_problem(20, 3, seed=seed))
        a = plan(p, "auction", seed=seed)
        b = plan(p, "auction+improve", time_limit_s=0.3, seed=seed)
        assert b.makespan <= a.makespan + 1e-9


def test_auction_beats_greedy_on_average():
    ratios = []
    for seed in range(10):
        p = Problem.from_dict(random_problem(40, 5, seed=seed))
        ratios.append(plan(p, "auction").makespan / plan(p, "greedy").makespan)
    assert sum(ratios) / len(ratios) < 1.0


def two_robots(**task_extra) -> dict:
    task = {"id": "t", "capability": "C", "duration": 10, "location": "a"}
    task.update(task_extra)
    return {"locations": {"a": [0, 0], "far": [30, 40]},
            "robots": [{"id": "slow", "capabilities": ["C"], "location": "a"},
                       {"id": "fast", "capabilities": ["C"], "location": "a"}],
            "tasks": [task]}


@pytest.mark.parametrize("method", METHODS)
def test_duration_override_is_used(method):
    d = two_robots(durations={"fast": 2})
    s = plan(Problem.from_dict(d), method, time_limit_s=2)
    assert violations(d, s.to_dict()) == []
    assert s.assignments[0].robot == "fast" and s.makespan == pytest.approx(2)


@pytest.mark.parametrize("method", METHODS)
def test_release_time_is_honoured(method):
    d = two_robots(release=7)
    s = plan(Problem.from_dict(d), method, time_limit_s=2)
    assert s.assignments[0].start == pytest.approx(7) and violations(d, s.to_dict()) == []


@pytest.mark.parametrize("method", METHODS)
def test_travel_of_a_mobile_robot(method):
    # One mobile robot at "a" (speed 5): 50 m to "far" takes 10 s before the 10 s task.
    d = {"locations": {"a": [0, 0], "far": [30, 40]},
         "robots": [{"id": "v", "capabilities": ["C"], "location": "a", "speed": 5}],
         "tasks": [{"id": "x", "capability": "C", "duration": 10, "location": "far"},
                   {"id": "y", "capability": "C", "duration": 10, "location": "a",
                    "predecessors": ["x"]}]}
    s = plan(Problem.from_dict(d), method, time_limit_s=2)
    assert violations(d, s.to_dict()) == []
    assert [(a.task, a.start) for a in s.assignments] == [("x", 10.0), ("y", 30.0)]


@pytest.mark.parametrize("method", METHODS)
def test_fixed_robot_never_travels(method):
    d = {"locations": {"a": [0, 0], "far": [30, 40]},
         "robots": [{"id": "arm", "capabilities": ["C"], "location": "a"}],
         "tasks": [{"id": "x", "capability": "C", "duration": 10, "location": "far"}]}
    s = plan(Problem.from_dict(d), method, time_limit_s=2)
    assert s.assignments[0].start == 0.0


def deadline_problem(deadline_b: float) -> dict:
    # One robot, two independent tasks: a (10 s) and b (10 s, deadline).
    return {"locations": {"a": [0, 0]},
            "robots": [{"id": "r", "capabilities": ["C"], "location": "a"}],
            "tasks": [{"id": "a", "capability": "C", "duration": 10, "location": "a"},
                      {"id": "b", "capability": "C", "duration": 10, "location": "a",
                       "deadline": deadline_b}]}


@pytest.mark.parametrize("method", METHODS)
def test_deadline_orders_tasks(method):
    # b must go first to meet deadline 10 (b then a is the only feasible order).
    d = deadline_problem(10)
    s = plan(Problem.from_dict(d), method, time_limit_s=2)
    assert s.feasible and s.late == ()
    assert violations(d, s.to_dict()) == []
    assert s.sequences["r"] == ("b", "a")


def test_missed_deadline_is_flagged_not_hidden():
    # Two 10 s tasks on one robot, both due at 10: one must be late.
    d = deadline_problem(10)
    d["tasks"][0]["deadline"] = 10
    s = plan(Problem.from_dict(d), "auction+improve")
    out = s.to_dict()
    assert out["feasible"] is False and len(out["late"]) == 1
    assert violations(d, out) == []
    assert not s.stn.consistent()


def test_unknown_method_and_bid_rule():
    p = Problem.from_dict(two_robots())
    with pytest.raises(ValueError, match="unknown method"):
        plan(p, "magic")
    with pytest.raises(ValueError, match="unknown bid_rule"):
        plan(p, "auction", bid_rule="cheapest")


@pytest.mark.parametrize("options, message", [
    ({"time_limit_s": 0}, "time_limit_s"), ({"time_limit_s": -1.0}, "time_limit_s"),
    ({"time_limit_s": float("nan")}, "time_limit_s"), ({"time_limit_s": float("inf")}, "time_limit_s"),
    ({"time_limit_s": "5"}, "time_limit_s"), ({"time_limit_s": True}, "time_limit_s"),
    ({"seed": 1.5}, "seed"), ({"seed": "1"}, "seed"), ({"seed": None}, "seed"),
])
def test_bad_time_limit_or_seed_is_refused_before_any_work(options, message):
    with pytest.raises(ValueError, match=message):
        plan(Problem.from_dict(two_robots()), "auction+improve", **options)


def test_schedule_dict_shape():
    out = plan(Problem.from_dict(random_problem(6, 2, seed=2)), "auction").to_dict()
    assert set(out) >= {"makespan", "lower_bound", "gap", "method", "assignments", "stn"}
    assert set(out["assignments"][0]) == {"task", "robot", "start", "finish"}
    assert out["stn"]["earliest"]["end"] == out["makespan"]


def test_plans_are_reproducible():
    p = Problem.from_dict(random_problem(30, 4, seed=5))
    a = plan(p, "auction+improve", seed=3, time_limit_s=5).to_dict()
    b = plan(p, "auction+improve", seed=3, time_limit_s=5).to_dict()
    assert a == b


@pytest.mark.parametrize("method", METHODS)
def test_deadline_met_at_the_cost_of_makespan(method):
    # b is due at 10: only the fast robot r (10 s; s takes 25 s) meets it, by doing b first,
    # although a first (it heads the chain a -> c) would be the natural choice.
    d = {"locations": {"x": [0, 0]},
         "robots": [{"id": "r", "capabilities": ["C"], "location": "x"},
                    {"id": "s", "capabilities": ["C"], "location": "x"}],
         "tasks": [{"id": "a", "capability": "C", "duration": 10, "location": "x",
                    "durations": {"s": 25}},
                   {"id": "b", "capability": "C", "duration": 10, "location": "x",
                    "durations": {"s": 25}, "deadline": 10},
                   {"id": "c", "capability": "C", "duration": 10, "location": "x",
                    "durations": {"s": 25}, "predecessors": ["a"]}]}
    s = plan(Problem.from_dict(d), method, time_limit_s=3)
    assert violations(d, s.to_dict()) == [] and s.feasible
    b = next(a for a in s.assignments if a.task == "b")
    assert b.finish <= 10
