"""``plan``: one entry point over every method."""
from __future__ import annotations

import math

from planner.auction import BID_RULES, auction
from planner.bounds import lower_bound
from planner.greedy import greedy
from planner.model import Problem
from planner.schedule import Schedule, make_schedule
from planner.timing import TravelTable

METHODS = ("auction", "auction+improve", "exact", "greedy")
DEFAULT_METHOD = "auction+improve"
DEFAULT_BID_RULE = "makespan"


def plan(problem: Problem, method: str = DEFAULT_METHOD, *, bid_rule: str = DEFAULT_BID_RULE,
         time_limit_s: float | None = None, seed: int = 0) -> Schedule:
    """Schedule every task of ``problem``.

    ``method``: ``"auction"`` (the paper's capability-filtered pIA), ``"auction+improve"``
    (then local search, never worse; deterministic), ``"exact"`` (OR-Tools CP-SAT, seeded with the
    auction+improve schedule; optimum or best found with its proven bound), ``"greedy"``
    (list-scheduling baseline). The default, auction+improve, is the best that stays fast.
    ``bid_rule``: see ``planner.auction``.

    Same problem + method + seed -> the same schedule, whatever the machine's load: the
    improvement search is bounded by a deterministic work budget
    (``planner.improve.DEFAULT_WORK``, about 1 s of CPU at most). ``time_limit_s`` (default
    None) is an optional wall-time safety cap on it; if the cap cuts the search, the
    schedule has ``truncated`` True (and may then differ between runs). In exact mode
    ``time_limit_s`` also limits CP-SAT (default 10 s); CP-SAT uses 2 workers and is not
    guaranteed deterministic, and an unproven optimum shows as ``gap`` > 0.

    Deadlines are never dropped silently: a schedule that misses one comes back with
    ``feasible`` False and ``late`` naming the tasks. Raises ``ValueError`` for an unknown
    method or bid rule, a time limit that is not a positive number, or a seed that is not an integer, ``RuntimeError`` when exact mode lacks OR-Tools or the model would
    be too large.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    if bid_rule not in BID_RULES:
        raise ValueError(f"unknown bid_rule {bid_rule!r}; choose from {', '.join(BID_RULES)}")
    if time_limit_s is not None and (isinstance(time_limit_s, bool)
                                     or not isinstance(time_limit_s, (int, float))
                                     or not 0 < time_limit_s < math.inf):
        raise ValueError(f"time_limit_s must be a positive finite number of seconds or None, "
                         f"not {time_limit_s!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"seed must be an integer, not {seed!r}")
    if method == "exact":
        from planner.exact import check_size
        check_size(problem)  # fail before any work
    travel = TravelTable(problem)
    bound = lower_bound(problem, travel)
    if method == "greedy":
        return make_schedule(problem, greedy(problem, travel), method, bound, travel)
    sequences = auction(problem, bid_rule, travel=travel)
    if method == "auction":
        return make_schedule(problem, sequences, method, bound, travel)
    from planner.improve import improve
    sequences, truncated = improve(problem, sequences, travel, time_limit_s=time_limit_s,
                                   seed=seed, bound=bound)
    if method == "auction+improve":
        return make_schedule(problem, sequences, method, bound, travel, truncated=truncated)
    from planner.exact import solve_exact  # OR-Tools is an optional extra
    sequences, proven = solve_exact(problem, sequences, travel, time_limit_s=time_limit_s,
                                    seed=seed)
    return make_schedule(problem, sequences, method, max(bound, proven), travel,
                         truncated=truncated)
