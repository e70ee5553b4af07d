"""The capability-filtered iterated auction (paper section 4.2, extending pIA of McIntire,
Nunes and Gini, AAMAS 2016).

The auctioneer releases *batches*: the tasks whose predecessors are all scheduled (so the
batch is pairwise independent). Every robot that can do a batch task (capability and reach,
checked first) bids, for that task, its best insertion position in its current schedule;
the auctioneer awards the best bid (with ``priority``, the best bid for the batch task with
the longest remaining path), the winner inserts, and the batch is re-auctioned until empty;
then the next batch.

Bid evaluation without rebuilding an STN per bid. The schedule's network has only lower
bound arcs besides durations and deadlines, so its earliest times are longest paths in a
DAG. We keep, per scheduled task ``x``: ``start``/``finish`` (earliest times), ``tail`` (the
longest path from ``x``'s start to the end of the schedule) and ``latest`` (the latest start
that keeps every deadline downstream). Inserting task ``t`` between ``prev`` and ``next`` on
robot ``k`` then gives, exactly and in O(1):

* ``s = max(ready(t), finish(prev) + travel(prev, t))``, ``f = s + d(t, k)``;
* makespan after insertion ``max(M, f + travel(t, next) + tail(next))`` — every path not
  through ``t`` is unchanged, and the replaced arc prev->next is dominated by prev->t->next
  (triangle inequality, durations >= 0);
* deadlines kept iff ``f <= deadline(t)`` and ``f + travel(t, next) <= latest(next)``;
* STN consistency: the new arcs close a cycle iff ``next`` reaches a predecessor of ``t``;
  a task whose earliest start is later than every predecessor's cannot reach them, so the
  depth-first check runs only on the few positions that could.

Lookahead (beyond pIA, on by default) makes the bid a *projected* makespan: tails count the
not-yet-scheduled successors at their fastest durations, and a robot's bid counts the work
still waiting that only it can do (its finish + that load), so a bottleneck robot does not
take tasks others could do. The load term can shrink when a task fills a gap, so with it the
lazy evaluation below is a (very close) heuristic rather than exact.

After an award, starts propagate forward and tails/latest backward from the inserted task,
touching only the events whose values change. Bids can only get worse as tasks are added
(paths only lengthen), so the auctioneer evaluates lazily: a heap of bids, each stamped with
the award count at which it was computed; a stale top is recomputed and pushed back, a fresh
top is the true best (exact for ``bid_rule="makespan"`` without the load term; for
``"increase"``, whose values can fall as a robot's own horizon grows, a heuristic).

Complexity per award: O(affected events) propagation plus O(positions) per recomputed bid.
"""
from __future__ import annotations

import heapq
from collections import deque

from planner.model import DEADLINE_TOLERANCE, Problem
from planner.timing import TravelTable

INF = float("inf")
BID_RULES = ("makespan", "increase")
MAX_TIES = 32


def auction(problem: Problem, bid_rule: str = "makespan", priority: bool = True,
            lookahead: bool = True, travel: TravelTable | None = None) -> list[list[int]]:
    """Plan by iterated auction; returns ``sequences[k]``, the task indices of robot ``k``.

    ``bid_rule``: ``"makespan"`` — a bid is the schedule's makespan after the insertion (as
    in pIA); ``"increase"`` — the increase of the bidder's own finishing time; ties go to
    the earliest finish. ``priority``: the batch is auctioned in order of longest remaining
    path (critical tasks first, each to its best bid); without it, as in pIA, the best bid
    over the whole batch wins, which favours short branches and delays critical ones.
    ``lookahead`` (beyond pIA): a task's tail also counts its not-yet-scheduled successors
    at their fastest durations, and a robot's finish the work only it can do, so the bid is
    the *projected* makespan; plain pIA (False) sees a batch task as a sink and happily
    delays it.
    """
    if bid_rule not in BID_RULES:
        raise ValueError(f"unknown bid_rule {bid_rule!r}; choose from {', '.join(BID_RULES)}")
    return _Auction(problem, bid_rule, priority, lookahead, travel or TravelTable(problem)).run()


def bottom_levels(problem: Problem) -> list[float]:
    """Longest path from each task's start to the end, at fastest durations. O(V + E)."""
    dmin = [min(d.values()) for d in problem.durations]
    level = [0.0] * len(problem.tasks)
    for t in reversed(problem.topological_order):
        level[t] = dmin[t] + max([0.0] + [level[j] for j in problem.succs[t]])
    return level


class _Auction:
    def __init__(self, problem: Problem, bid_rule: str, priority: bool, lookahead: bool,
                 travel: TravelTable):
        self.p = problem
        self.rule = bid_rule
        self.travel = travel
        n, m = len(problem.tasks), len(problem.robots)
        levels = bottom_levels(problem)
        self.priority = priority
        self.order: list[tuple[int, int]] = [(0, 0)] * n  # tie-break within a priority
        self.prio = levels if priority else [0.0] * n
        # rest[t]: the shortest time the unscheduled successors of t need after it.
        self.rest = [max([0.0] + [levels[j] for j in problem.succs[t]]) if lookahead else 0.0
                     for t in range(n)]
        self.release = [t.release for t in problem.tasks]
        self.deadline = [INF if t.deadline is None else t.deadline for t in problem.tasks]
        self.has_deadlines = any(d < INF for d in self.deadline)
        self.seq: list[list[int]] = [[] for _ in range(m)]
        self.robot = [-1] * n
        self.prev = [-1] * n
        self.next = [-1] * n
        self.scheduled = [False] * n
        self.start = [0.0] * n
        self.finish = [0.0] * n
        self.dur = [0.0] * n
        self.tail = [0.0] * n
        self.latest = [INF] * n
        self.chain = [0.0] * n  # compact length of the robot's sequence from this task on
        # Work still waiting that only robot k can do: k cannot finish before its current
        # end plus this (the single-robot load bound, applied while bidding).
        self.exclusive = [0.0] * m
        self.only = [ks[0] if len(ks) == 1 else -1 for ks in problem.capable]
        if lookahead:
            for t, k in enumerate(self.only):
                if k >= 0:
                    self.exclusive[k] += problem.durations[t][k]
        self.makespan = 0.0  # projected: max over events of start + tail
        self.version = 0
        self._memo: list = [-1, {}]  # [version, task -> (dead, alive) events]

    # -- the auctioneer ----------------------------------------------------------------
    def run(self) -> list[list[int]]:
        p = self.p
        waiting = [len(ps) for ps in p.preds]
        batch = [t for t in range(len(p.tasks)) if waiting[t] == 0]
        while batch:
            self._set_order(batch)
            heap = []
            for t in batch:
                for k in p.capable[t]:
                    self._push_bid(heap, t, k)
            remaining = len(batch)
            while remaining:
                key, version, t, k, i = heapq.heappop(heap)
                if self.scheduled[t]:
                    continue
                if version != self.version:
                    self._push_bid(heap, t, k)
                    continue
                self._insert(t, k, i)
                remaining -= 1
            released = []
            for t in batch:
                for j in p.succs[t]:
                    waiting[j] -= 1
                    if waiting[j] == 0:
                        released.append(j)
            batch = released
        return self.seq

    def _set_order(self, batch: list[int]) -> None:
        """Among batch tasks of equal priority the best bid decides, as in pIA, unless more
        than ``MAX_TIES`` tie: each award then re-bids every tied task (cubic time on many
        identical tasks), so a large tie group goes most constrained first (fewest capable
        robots), then by input order."""
        if not self.priority:
            return
        groups: dict[float, int] = {}
        for t in batch:
            groups[self.prio[t]] = groups.get(self.prio[t], 0) + 1
        for t in batch:
            big = groups[self.prio[t]] > MAX_TIES
            self.order[t] = (len(self.p.capable[t]), t) if big else (0, 0)

    # -- bidding -----------------------------------------------------------------------
    def _push_bid(self, heap: list, t: int, k: int) -> None:
        bid = self._best_bid(t, k)
        if bid is not None:
            key, i = bid
            heapq.heappush(heap, (key, self.version, t, k, i))

    def _best_bid(self, t: int, k: int) -> tuple[tuple, int] | None:
        """Robot ``k``'s best (key, position) for task ``t``."""
        p, tr = self.p, self.travel
        d = p.durations[t][k]
        preds = p.preds[t]
        ready = self.release[t]
        pred_start = -INF
        for q in preds:
            if self.finish[q] > ready:
                ready = self.finish[q]
            if self.start[q] > pred_start:
                pred_start = self.start[q]
        seq = self.seq[k]
        L = len(seq)
        # Positions before index ``first_ok`` would close a cycle through a predecessor.
        first_ok = 0
        if preds:
            dead, alive = self._memo_for(t)
            start = self.start
            for i in range(L - 1, -1, -1):
                x = seq[i]
                if start[x] <= pred_start and x not in dead and (
                        x in alive or self._reaches(x, preds, pred_start, dead, alive)):
                    first_ok = i + 1
                    break
        end_k = self.finish[seq[-1]] if L else 0.0
        M = self.makespan
        dl = self.deadline[t] + DEADLINE_TOLERANCE
        prio = -self.prio[t]
        order = self.order[t]
        rest = self.rest[t]
        load = self.exclusive[k] - (d if self.only[t] == k else 0.0)
        best = None
        table = tr.table[k]
        loc = tr.task_loc
        lt = loc[t]
        for i in range(first_ok, L + 1):
            if i == 0:
                s = max(ready, tr.from_home(k, t))
            else:
                q = seq[i - 1]
                s = self.finish[q] + (table[loc[q]][lt] if table else 0.0)
                if s < ready:
                    s = ready
            f = s + d
            if i < L:
                x = seq[i]
                a = f + (table[lt][loc[x]] if table else 0.0)
                new_m = max(M, a + self.tail[x], f + rest)
                late = f > dl or a > self.latest[x] + DEADLINE_TOLERANCE
                new_end = max(end_k, a + self.chain[x])
            else:
                new_m = max(M, f + rest)
                late = f > dl
                new_end = f if f > end_k else end_k
            if load and new_end + load > new_m:
                new_m = new_end + load
            if self.rule == "makespan":
                key = (prio, order, late, new_m, f, k, i)
            else:
                key = (prio, order, late, new_end - end_k, new_m, f, k, i)
            if best is None or key < best:
                best = key
        return None if best is None else (best, best[-1])

    def _memo_for(self, t: int) -> tuple[set, set]:
        """Events known not to reach / to reach a predecessor of ``t`` at this version."""
        memo = self._memo
        if memo[0] != self.version:
            memo[0], memo[1] = self.version, {}
        return memo[1].setdefault(t, (set(), set()))

    def _reaches(self, x: int, targets: list[int], horizon: float, dead: set,
                 alive: set) -> bool:
        """Does a path of schedule arcs lead from ``x`` to a predecessor of ``t``?

        Only events starting no later than ``horizon`` can lie on such a path (starts grow
        along arcs). Events found not to reach are remembered for ``t`` until the schedule
        changes, so one bid round explores each event at most once per task.
        """
        goal = set(targets)
        seen = {x}
        stack = [x]
        succs, scheduled, nxt, start = self.p.succs, self.scheduled, self.next, self.start
        while stack:
            y = stack.pop()
            if y in goal or y in alive:
                alive.add(x)
                return True
            z = nxt[y]
            if z >= 0 and z not in seen and z not in dead and start[z] <= horizon:
                seen.add(z)
                stack.append(z)
            for z in succs[y]:
                if scheduled[z] and z not in seen and z not in dead and start[z] <= horizon:
                    seen.add(z)
                    stack.append(z)
        dead |= seen
        return False

    def _out(self, y: int) -> list[int]:
        out = [j for j in self.p.succs[y] if self.scheduled[j]]
        if self.next[y] >= 0:
            out.append(self.next[y])
        return out

    def _in(self, y: int) -> list[int]:
        out = list(self.p.preds[y])
        if self.prev[y] >= 0:
            out.append(self.prev[y])
        return out

    def _gap(self, a: int, b: int) -> float:
        """Minimum separation finish(a) -> start(b): travel if consecutive on a robot."""
        if self.next[a] == b:
            return self.travel.between(self.robot[a], a, b)
        return 0.0

    # -- the winner inserts ------------------------------------------------------------
    def _insert(self, t: int, k: int, i: int) -> None:
        self.version += 1
        seq = self.seq[k]
        before = seq[i - 1] if i > 0 else -1
        after = seq[i] if i < len(seq) else -1
        seq.insert(i, t)
        self.robot[t] = k
        self.scheduled[t] = True
        self.prev[t], self.next[t] = before, after
        if before >= 0:
            self.next[before] = t
        if after >= 0:
            self.prev[after] = t
        self.dur[t] = self.p.durations[t][k]
        if self.only[t] == k and self.exclusive[k]:
            self.exclusive[k] -= self.dur[t]

        # Forward: earliest start of t, then push later events.
        tr = self.travel
        s = self.release[t]
        for q in self.p.preds[t]:
            s = max(s, self.finish[q])
        s = max(s, tr.from_home(k, t) if before < 0 else self.finish[before] + tr.between(k, before, t))
        self.start[t] = s
        self.finish[t] = s + self.dur[t]
        # Tail of t first: the forward pass below keeps ``makespan`` = max(start + tail).
        self.tail[t] = self.dur[t] + max(self.rest[t],
                                         self._gap(t, after) + self.tail[after] if after >= 0 else 0.0)
        queue = deque([t])
        while queue:
            y = queue.popleft()
            fy = self.finish[y]
            if self.start[y] + self.tail[y] > self.makespan:
                self.makespan = self.start[y] + self.tail[y]
            for z in self._out(y):
                a = fy + self._gap(y, z)
                if a > self.start[z] + 1e-12:
                    self.start[z] = a
                    self.finish[z] = a + self.dur[z]
                    queue.append(z)

        # Backward: tails (and latest starts) of t, then of earlier events.
        self.latest[t] = self.deadline[t] - self.dur[t]
        if after >= 0:
            self.latest[t] = min(self.latest[t], self.latest[after] - self._gap(t, after) - self.dur[t])
        queue = deque([t])
        while queue:
            y = queue.popleft()
            for x in self._in(y):
                g = self._gap(x, y)
                changed = False
                cand = self.dur[x] + g + self.tail[y]
                if cand > self.tail[x] + 1e-12:
                    self.tail[x] = cand
                    changed = True
                    if self.start[x] + cand > self.makespan:
                        self.makespan = self.start[x] + cand
                if self.has_deadlines:
                    cand = self.latest[y] - g - self.dur[x]
                    if cand < self.latest[x] - 1e-12:
                        self.latest[x] = cand
                        changed = True
                if changed:
                    queue.append(x)

        # The robot's compact chain lengths (for the "increase" rule).
        chain = 0.0
        for j in range(len(seq) - 1, -1, -1):
            x = seq[j]
            chain = self.dur[x] + (self._gap(x, seq[j + 1]) + chain if j + 1 < len(seq) else 0.0)
            self.chain[x] = chain
