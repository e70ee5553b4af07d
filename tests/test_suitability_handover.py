"""split_by_suitability: hand-over rule, hysteresis, reach limits (paper section 4.3)."""
import numpy as np
import pytest

from simulator.suitability.grid import SuitabilityError
from simulator.suitability.handover import count_handovers, split_by_suitability

WAY = np.stack([np.linspace(0, 1, 11), np.zeros(11), np.zeros(11)], -1)


def table(values):
    return lambda agent, pts: np.asarray(values[agent], dtype=float)


def test_switch_when_free_agent_better_by_more_than_margin():
    phis = {"A": np.linspace(0.8, 0.2, 11), "B": np.linspace(0.2, 0.8, 11)}
    segs = split_by_suitability(WAY, "A", ["B"], table(phis), hysteresis=0.1)
    # B exceeds A by > 0.1 first at index 6 (0.56 vs 0.44): shared handover waypoint.
    assert segs == [("A", 0, 6), ("B", 6, 10)]


def test_better_free_agent_takes_over_at_origin():
    phis = {"M2": np.full(11, 0.5), "M1": np.full(11, 0.7)}
    assert split_by_suitability(WAY, "M2", ["M1"], table(phis), 0.1) == [("M1", 0, 10)]


def test_margin_blocks_small_gains():
    phis = {"A": np.full(11, 0.5), "B": np.full(11, 0.55)}
    assert split_by_suitability(WAY, "A", ["B"], table(phis), 0.1) == [("A", 0, 10)]


def test_holder_hands_over_at_its_last_reachable_waypoint():
    a = np.array([0.6] * 5 + [0.0] * 6)
    b = np.full(11, 0.55)
    segs = split_by_suitability(WAY, "A", ["B"], table({"A": a, "B": b}), hysteresis=0.3)
    assert segs == [("A", 0, 4), ("B", 4, 10)]


def test_without_hysteresis_noise_multiplies_handovers():
    rng = np.random.default_rng(0)
    n = 200
    way = np.stack([np.linspace(0, 1, n), np.zeros(n), np.zeros(n)], -1)
    base = np.linspace(0.7, 0.5, n)
    phis = {"A": base + rng.normal(0, 0.03, n), "B": base[::-1] + rng.normal(0, 0.03, n)}
    none = count_handovers(split_by_suitability(way, "A", ["B"], table(phis), 0.0))
    some = count_handovers(split_by_suitability(way, "A", ["B"], table(phis), 0.1))
    assert some == 1
    assert none > 5 * some


def test_bad_input():
    with pytest.raises(SuitabilityError, match="waypoints"):
        split_by_suitability(np.zeros((3, 2)), "A", [], table({"A": [1, 1, 1]}), 0.1)
    with pytest.raises(SuitabilityError, match="hysteresis"):
        split_by_suitability(WAY, "A", [], table({"A": np.ones(11)}), -1)


def test_no_zero_length_segment_at_the_goal():
    phis = {"A": np.full(11, 0.5), "B": np.array([0.5] * 10 + [0.9])}
    assert split_by_suitability(WAY, "A", ["B"], table(phis), 0.1) == [("A", 0, 10)]


def test_segments_chain_as_the_executor_expects():
    rng = np.random.default_rng(5)
    for _ in range(20):
        phis = {a: rng.random(11) for a in "ABC"}
        segs = split_by_suitability(WAY, "A", ["B", "C"], table(phis), 0.05)
        assert segs[0][1] == 0 and segs[-1][2] == 10
        assert all(a[2] == b[1] and a[1] < a[2] for a, b in zip(segs, segs[1:]))
        assert all(a[0] != b[0] for a, b in zip(segs, segs[1:]))


def test_handovers_only_where_allowed():
    # B is better from index 6 on, but the item may change hands only at index 8 (e.g. the
    # first waypoint over the table that both reach); the origin needs no permission.
    phis = {"A": np.linspace(0.8, 0.2, 11), "B": np.linspace(0.2, 0.8, 11)}
    asked = []

    def allowed(i, giver, taker):
        asked.append((i, giver, taker))
        return i == 8

    segs = split_by_suitability(WAY, "A", ["B"], table(phis), 0.1, can_hand_over=allowed)
    assert segs == [("A", 0, 8), ("B", 8, 10)]
    assert asked[0] == (6, "A", "B")
    never = split_by_suitability(WAY, "A", ["B"], table(phis), 0.1, can_hand_over=lambda *_: False)
    assert never == [("A", 0, 10)]
    origin = {"A": np.full(11, 0.3), "B": np.full(11, 0.7)}
    assert split_by_suitability(WAY, "A", ["B"], table(origin), 0.1,
                                can_hand_over=lambda *_: False) == [("B", 0, 10)]


def test_a_taker_that_would_strand_the_object_is_not_chosen():
    # B is far better at the start but reaches neither the goal nor any point where A (who
    # reaches the goal) may take the object back: handing it to B would strand it.
    a = np.full(11, 0.4)
    b = np.array([0.9] * 4 + [0.0] * 7)
    assert split_by_suitability(WAY, "A", ["B"], table({"A": a, "B": b}), 0.1,
                                can_hand_over=lambda *_: False) == [("A", 0, 10)]
    # where A may take it back (B still reaches at waypoint 3), B carries the first part
    segs = split_by_suitability(WAY, "A", ["B"], table({"A": a, "B": b}), 0.1,
                                can_hand_over=lambda i, giver, taker: i == 3)
    assert segs == [("B", 0, 3), ("A", 3, 10)]
    # and not where the only way back is forbidden
    never = split_by_suitability(WAY, "A", ["B"], table({"A": a, "B": b}), 0.1,
                                 can_hand_over=lambda i, giver, taker: i == 7)
    assert never == [("A", 0, 10)]


def test_a_stranded_holder_hands_over_only_to_an_agent_that_can_finish():
    # A cannot go on after waypoint 4; C reaches only there, B there and on to the goal.
    a = np.array([0.6] * 5 + [0.0] * 6)
    b = np.array([0.0] * 3 + [0.3] * 8)
    c = np.array([0.0] * 4 + [0.9] + [0.0] * 6)
    segs = split_by_suitability(WAY, "A", ["C", "B"], table({"A": a, "B": b, "C": c}), 1.0)
    assert segs == [("A", 0, 4), ("B", 4, 10)]
