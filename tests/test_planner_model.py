import copy

import jsonschema
import pytest

from planner import Problem, ProblemError, load_scenario, problem_json_schema
from planner.scenario import scenario_dict


def base() -> dict:
    return {
        "locations": {"a": [0, 0, 0], "b": [3, 4, 0]},
        "robots": [{"id": "R", "capabilities": ["Pick"], "location": "a", "reach": ["a"]},
                   {"id": "V", "capabilities": ["Carry", "Pick"], "location": "a", "speed": 1.0}],
        "tasks": [{"id": "0", "capability": "Pick", "duration": 5, "location": "a"},
                  {"id": "1", "capability": "Carry", "duration": 2, "location": "b",
                   "predecessors": ["0"]}],
    }


def error_of(data) -> ProblemError:
    with pytest.raises(ProblemError) as info:
        Problem.from_dict(data)
    return info.value


def test_valid_problem_round_trips():
    p = Problem.from_dict(base())
    assert Problem.from_dict(p.to_dict()) == p
    assert p.capable == [[0, 1], [1]]


def test_travel_is_euclidean_over_speed_and_zero_when_fixed():
    p = Problem.from_dict(base())
    assert p.travel(1, "a", "b") == pytest.approx(5.0)
    assert p.travel(0, "a", "b") == 0.0


def test_cycle_is_named():
    d = base()
    d["tasks"][0]["predecessors"] = ["1"]
    e = error_of(d)
    assert "precedence cycle" in str(e)
    assert "0 -> 1 -> 0" in str(e) or "1 -> 0 -> 1" in str(e)
    assert e.errors[0]["loc"][:1] == ["tasks"]


def test_longer_cycle_lists_every_task_in_order():
    d = base()
    d["tasks"].append({"id": "2", "capability": "Pick", "duration": 1, "location": "a",
                       "predecessors": ["1"]})
    d["tasks"][0]["predecessors"] = ["2"]
    msg = str(error_of(d))
    cycle = msg.split("precedence cycle: ")[1].split(" -> ")
    assert cycle[0] == cycle[-1] and sorted(cycle[:-1]) == ["0", "1", "2"]
    # each named step is a real precedence arc (x before y means x in y's predecessors)
    preds = {"0": ["2"], "1": ["0"], "2": ["1"]}
    for x, y in zip(cycle, cycle[1:]):
        assert x in preds[y]


@pytest.mark.parametrize("mutate, loc, words", [
    (lambda d: d["tasks"][1].update(predecessors=["9"]), ["tasks", 1, "predecessors", 0], "unknown predecessor '9'"),
    (lambda d: d["tasks"][0].update(location="nowhere"), ["tasks", 0, "location"], "unknown location 'nowhere'"),
    (lambda d: d["robots"][0].update(location="nowhere"), ["robots", 0, "location"], "unknown location"),
    (lambda d: d["robots"][0].update(reach=["a", "zz"]), ["robots", 0, "reach", 1], "unknown location 'zz'"),
    (lambda d: d["tasks"][0].update(durations={"X": 3}), ["tasks", 0, "durations", "X"], "unknown robot 'X'"),
    (lambda d: d["tasks"][0].update(duration=-1), ["tasks", 0, "duration"], "negative duration"),
    (lambda d: d["tasks"][0].update(durations={"R": -2}), ["tasks", 0, "durations", "R"], "negative duration"),
    (lambda d: d["tasks"][0].update(duration="5"), ["tasks", 0, "duration"], "number"),
    (lambda d: d["tasks"][0].update(duration=True), ["tasks", 0, "duration"], "number"),
    (lambda d: d["tasks"][1].update(id="0"), ["tasks", 1, "id"], "duplicate id '0'"),
    (lambda d: d["robots"][1].update(id="R"), ["robots", 1, "id"], "duplicate id 'R'"),
    (lambda d: d["robots"][1].update(speed=-1), ["robots", 1, "speed"], ">= 0"),
    (lambda d: d["tasks"][0].update(dration=5), ["tasks", 0, "dration"], "unknown field"),
    (lambda d: d.update(robot=[]), ["robot"], "unknown field"),
    (lambda d: d["tasks"].clear(), ["tasks"], "empty problem"),
    (lambda d: d["robots"].clear(), ["robots"], "empty problem"),
    (lambda d: d["tasks"][0].update(capability="Fly"), ["tasks", 0, "capability"], "no robot has capability 'Fly'"),
    (lambda d: d["tasks"][1].update(capability="Pick", location="b") or d["robots"].pop(1),
     ["tasks", 1, "location"], "no robot with capability 'Pick' reaches location 'b'"),
    (lambda d: d["tasks"][0].update(release=10, deadline=12), ["tasks", 0, "deadline"], "cannot meet its deadline"),
    (lambda d: d["locations"].update(c=[1]), ["locations", "c"], "[x, y]"),
])
def test_bad_input_names_the_field(mutate, loc, words):
    d = base()
    mutate(d)
    e = error_of(d)
    assert any(err["loc"] == loc and words in err["msg"] for err in e.errors), e.errors
    assert words in str(e) or e.errors[0]["loc"] != loc


def test_not_an_object():
    assert error_of([1, 2]).errors[0]["loc"] == []


def test_all_errors_reported_at_once():
    d = base()
    d["tasks"][0]["duration"] = -1
    d["tasks"][1]["duration"] = "x"
    assert len(error_of(d).errors) == 2


def test_problem_error_is_a_value_error():
    assert issubclass(ProblemError, ValueError)


def test_input_is_not_modified():
    d = base()
    before = copy.deepcopy(d)
    Problem.from_dict(d)
    assert d == before


def test_schema_accepts_valid_and_rejects_typos():
    schema = problem_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(base(), schema)
    for name in ("kitchen-sim1", "kitchen-sim2"):
        jsonschema.validate(scenario_dict(name), schema)
    d = base()
    d["tasks"][0]["dration"] = 1
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(d, schema)


def test_schema_is_a_copy():
    problem_json_schema()["title"] = "changed"
    assert problem_json_schema()["title"] != "changed"


def test_kitchen_metadata_passes_through():
    p = load_scenario("kitchen-sim1")
    d = p.to_dict()
    task5 = next(t for t in d["tasks"] if t["id"] == "5")
    assert (task5["object"], task5["surface"], task5["action"]) == ("tomato", "table", "carry")
    capdi = next(r for r in d["robots"] if r["id"] == "CAPDI")
    assert capdi["kind"] == "MobileManipulator" and len(capdi["base"]) == 3
    assert Problem.from_dict(d) == p


@pytest.mark.parametrize("path", [("tasks", 0, "duration"), ("tasks", 0, "release"),
                                  ("tasks", 0, "deadline"), ("robots", 1, "speed")])
def test_integer_too_large_for_a_float_is_a_problem_error(path):
    # JSON allows any number of digits; math.isfinite(10**400) raises OverflowError.
    d = base()
    d[path[0]][path[1]][path[2]] = 10 ** 400
    e = error_of(d)
    assert e.errors[0]["loc"] == list(path) and len(str(e)) < 200
    d = base()
    d["tasks"][0]["durations"] = {"R": -10 ** 5000}  # beyond Python's int str() limit too
    assert error_of(d).errors[0]["loc"] == ["tasks", 0, "durations", "R"]
    d = base()
    d["locations"]["b"] = [10 ** 400, 0, 0]
    assert error_of(d).errors[0]["loc"] == ["locations", "b"]


def test_times_that_overflow_a_float_are_a_problem_error():
    # Each number is finite, but the schedule's times would be inf (1e308 + 1e308).
    d = base()
    d["tasks"][0]["duration"] = d["tasks"][1]["duration"] = 1e308
    e = error_of(d)
    assert e.errors[0]["loc"] == ["tasks"] and "float range" in str(e)
    d = base()
    d["robots"][1]["speed"] = 1e-320  # 5 m / 1e-320 m/s = inf s
    assert error_of(d).errors[0]["loc"] == ["robots", 1, "speed"]
    d = base()
    d["tasks"][0]["duration"] = 1e308  # one huge task alone still plans
    assert Problem.from_dict(d).tasks[0].duration == 1e308


def test_deadline_exactly_release_plus_duration_is_accepted_despite_rounding():
    # 0.1 + 0.2 == 0.30000000000000004 > 0.3: a feasible task was rejected.
    d = base()
    d["tasks"][0].update(release=0.1, duration=0.2, deadline=0.3)
    d["tasks"][1].update(duration=0.2)
    p = Problem.from_dict(d)
    from planner import plan
    s = plan(p, "auction")
    assert s.feasible and s.assignments[0].finish == pytest.approx(0.3)
    d["tasks"][0]["deadline"] = 0.29
    assert error_of(d).errors[0]["loc"] == ["tasks", 0, "deadline"]
