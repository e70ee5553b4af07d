"""Exact mode on OR-Tools CP-SAT (optional extra: ``pip install cassia[exact]``).

Model (times in integer milliseconds, every datum rounded *down*, so the model is a
relaxation and its proven bound is a valid lower bound for the real problem):

* per task, ``start``/``end`` variables; per capable robot, an optional interval sharing them
  (``NewOptionalIntervalVar``), exactly one present — the alternative-resource pattern;
* precedence ``start[j] >= end[i]``, release ``start >= r``, deadline ``end <= D`` (rounded up,
  still a relaxation; the re-timed schedule is checked and flagged if late);
* fixed robots: ``AddNoOverlap`` over their optional intervals;
* mobile robots: ``AddNoOverlap`` plus, for every pair of tasks both on the robot, an
  ordering literal enforcing ``end + travel <= start`` one way or the other, and travel from
  the start location before the first; pairwise disjunctions are exact here because
  Euclidean travel obeys the triangle inequality;
* makespan by ``AddMaxEquality`` over the ends, minimised, with the incumbent as a hint.

The solution's assignment and robot orders are re-timed with the real data through the
STN, and the better of it and the incumbent is returned with the solver's bound.
"""
from __future__ import annotations

import math
import threading

from planner.horizon import longest_distance, time_horizon
from planner.model import DEADLINE_TOLERANCE, Problem
from planner.timing import TravelTable, earliest_times

SCALE = 1000  # ms
DEFAULT_TIME_LIMIT_S = 10.0
# Travel needs one ordering literal per pair of tasks a mobile robot could do; past this
# the model alone takes longer to build than any time limit a caller would give.
MAX_ORDER_PAIRS = 200_000
# CP-SAT's variables are 64-bit integers; keep every time (in ms) well inside that range.
MAX_HORIZON_MS = 2 ** 61


def check_size(problem: Problem) -> None:
    """Raise ``RuntimeError`` when the CP-SAT model would be too big to build."""
    able = [0] * len(problem.robots)
    for ks in problem.capable:
        for k in ks:
            able[k] += 1
    pairs = sum(c * (c - 1) // 2 for k, c in enumerate(able) if problem.robots[k].mobile)
    if pairs > MAX_ORDER_PAIRS:
        raise RuntimeError(f"method 'exact': the model would need {pairs} travel ordering pairs "
                           f"(limit {MAX_ORDER_PAIRS}); use 'auction+improve' for this size")
    longest = longest_distance(problem.locations)
    hop = max([0.0] + [longest / r.speed for r in problem.robots if r.mobile])
    horizon = time_horizon(max([0.0] + [t.release for t in problem.tasks]), hop,
                           [max(d.values()) for d in problem.durations])
    if horizon * SCALE > MAX_HORIZON_MS:
        raise RuntimeError(f"method 'exact': times up to {horizon:.3g} s do not fit CP-SAT's "
                           f"integer milliseconds (limit {MAX_HORIZON_MS / SCALE:.3g} s); use "
                           f"'auction+improve' for this problem")


def solve_exact(problem: Problem, incumbent: list[list[int]], travel: TravelTable | None = None,
                *, time_limit_s: float | None = None, seed: int = 0,
                workers: int = 2) -> tuple[list[list[int]], float]:
    """Return ``(sequences, proven lower bound in seconds)``; never worse than ``incumbent``."""
    try:
        from ortools.sat.python import cp_model
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise RuntimeError("method 'exact' needs OR-Tools: pip install 'cassia[exact]'") from exc
    check_size(problem)
    travel = travel or TravelTable(problem)
    n, m = len(problem.tasks), len(problem.robots)
    inc_times = earliest_times(problem, incumbent, travel)
    assert inc_times is not None
    inc_start, inc_finish = inc_times
    horizon = math.ceil(max(inc_finish) * SCALE) + 1

    def down(x: float) -> int:
        return math.floor(x * SCALE + 1e-6)

    model = cp_model.CpModel()
    start = [model.NewIntVar(down(t.release), horizon, f"s{i}") for i, t in enumerate(problem.tasks)]
    end = [model.NewIntVar(0, horizon, f"e{i}") for i in range(n)]
    present: dict[tuple[int, int], object] = {}
    per_robot: list[list[tuple[int, object]]] = [[] for _ in range(m)]
    for i, task in enumerate(problem.tasks):
        lits = []
        for k in problem.capable[i]:
            lit = model.NewBoolVar(f"x{i}_{k}")
            d = down(problem.durations[i][k])
            iv = model.NewOptionalIntervalVar(start[i], d, end[i], lit, f"iv{i}_{k}")
            per_robot[k].append((i, iv))
            present[i, k] = lit
            lits.append(lit)
        model.AddExactlyOne(lits)
        if task.deadline is not None:
            model.Add(end[i] <= math.ceil(task.deadline * SCALE))
        for p in problem.preds[i]:
            model.Add(start[i] >= end[p])
    for k, items in enumerate(per_robot):
        model.AddNoOverlap([iv for _, iv in items])
        if not problem.robots[k].mobile:
            continue
        for a in range(len(items)):
            i = items[a][0]
            model.Add(start[i] >= down(travel.from_home(k, i))).OnlyEnforceIf(present[i, k])
            for b in range(a + 1, len(items)):
                j = items[b][0]
                order = model.NewBoolVar(f"o{i}_{j}_{k}")
                both = [present[i, k], present[j, k]]
                model.Add(start[j] >= end[i] + down(travel.between(k, i, j))).OnlyEnforceIf(
                    [order, *both])
                model.Add(start[i] >= end[j] + down(travel.between(k, j, i))).OnlyEnforceIf(
                    [order.Not(), *both])
    makespan = model.NewIntVar(0, horizon, "makespan")
    model.AddMaxEquality(makespan, end)
    model.Minimize(makespan)
    robot_of = {t: k for k, seq in enumerate(incumbent) for t in seq}
    for i in range(n):
        model.AddHint(start[i], down(inc_start[i]))
        for k in problem.capable[i]:
            model.AddHint(present[i, k], robot_of[i] == k)

    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = (DEFAULT_TIME_LIMIT_S if time_limit_s is None
                                             else time_limit_s)
    solver.parameters.num_workers = workers
    solver.parameters.random_seed = seed % 2 ** 31  # CP-SAT takes a 32-bit seed
    status = _solve(solver, model)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        # Unknown within the time limit, or infeasible (deadlines): keep the incumbent.
        return incumbent, 0.0
    bound = solver.BestObjectiveBound() / SCALE
    seqs: list[list[int]] = [[] for _ in range(m)]
    for i in range(n):
        for k in problem.capable[i]:
            if solver.Value(present[i, k]):
                seqs[k].append(i)
    for seq in seqs:
        seq.sort(key=lambda i: (solver.Value(start[i]), solver.Value(end[i])))
    times = earliest_times(problem, seqs, travel)
    if times is None or _value(problem, times[1]) > _value(problem, inc_finish):
        return incumbent, bound
    return seqs, bound


def _value(problem: Problem, finish: list[float]) -> tuple[int, float]:
    """(late tasks, makespan): meeting deadlines comes first, as in the other methods."""
    late = sum(1 for t, task in enumerate(problem.tasks)
               if task.deadline is not None and finish[t] > task.deadline + DEADLINE_TOLERANCE)
    return late, max(finish)


def _solve(solver, model) -> int:
    """``solver.Solve(model)``, with a Ctrl-C the caller's: CP-SAT's own SIGINT handler would
    end the search quietly and answer its best so far as if the time limit had ended it (a
    ``cassia plan`` interrupted printed that schedule and exited 0). The search runs in a
    thread; the calling thread waits where Python can raise KeyboardInterrupt, stops the
    search and re-raises it."""
    solver.parameters.catch_sigint_signal = False
    answer: list = []
    done = threading.Event()

    def solve() -> None:
        try:
            answer.append(solver.Solve(model))
        except BaseException as exc:  # handed to the caller's thread below
            answer.append(exc)
        finally:
            done.set()

    search = threading.Thread(target=solve, name="cp-sat", daemon=True)
    search.start()
    try:
        # An Event, not Thread.join: on Python 3.11 a join interrupted by Ctrl-C can mark the
        # thread stopped while it still runs, and the search would outlive the interpreter.
        while not done.wait(0.1):
            pass
    except KeyboardInterrupt:
        # Again until it has ended: a stop asked before the thread has entered Solve is lost.
        solver.StopSearch()
        while not done.wait(0.05):
            solver.StopSearch()
        search.join()  # the search has ended: only the thread's own exit is left
        raise
    if isinstance(answer[0], BaseException):
        raise answer[0]
    return answer[0]
