"""``cassia plan``: schedule a problem file or one of the paper's kitchen scenarios.

``cassia plan PROBLEM.json`` prints the schedule as JSON. ``cassia plan --scenario
kitchen-sim1`` prints it in the layout of the paper's Table 4, beside the paper's own rows
(``--json`` for JSON instead). Exit codes: 0 ok, 1 planning failed, 2 bad input.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from clients.cli.paths import file_problem
from planner import (BID_RULES, DEFAULT_BID_RULE, DEFAULT_METHOD, METHODS, SCENARIOS, Problem,
                     ProblemError, Schedule, load_scenario, plan, scenario_info)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plan", help="schedule a problem (JSON file or --scenario) and print the schedule",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("problem", nargs="?", metavar="PROBLEM.json",
                        help="problem file (format: planner/problem.schema.json); - for stdin")
    parser.add_argument("--scenario", choices=SCENARIOS, help="plan one of the paper's problems")
    parser.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD,
                        help=f"algorithm (default {DEFAULT_METHOD})")
    parser.add_argument("--bid-rule", choices=BID_RULES, default=DEFAULT_BID_RULE,
                        help=f"auction bid (default {DEFAULT_BID_RULE})")
    parser.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                        help="wall-time safety cap on the improvement search (default none: "
                             "a deterministic budget bounds it; a schedule cut by the cap "
                             "says \"truncated\": true) and CP-SAT's limit for --method "
                             "exact (default 10)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gantt", metavar="FILE.png|svg", help="also draw a Gantt chart")
    parser.add_argument("--json", action="store_true", help="print JSON for --scenario too")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if (args.problem is None) == (args.scenario is None):
        print("cassia plan: give either PROBLEM.json or --scenario", file=sys.stderr)
        return 2
    if args.time_limit is not None and not 0 < args.time_limit < math.inf:
        print(f"cassia plan: --time-limit must be > 0 seconds and finite, got {args.time_limit}",
              file=sys.stderr)
        return 2
    if args.gantt and not args.gantt.lower().endswith((".png", ".svg")):
        print(f"cassia plan: --gantt file must end in .png or .svg: {args.gantt}", file=sys.stderr)
        return 2
    if args.gantt and (why := file_problem(Path(args.gantt))):
        print(f"cassia plan: --gantt {args.gantt}: {why}", file=sys.stderr)
        return 2
    try:
        problem = load_scenario(args.scenario) if args.scenario else _read(args.problem)
    except ProblemError as exc:
        for err in exc.errors:
            where = ".".join(str(part) for part in err["loc"]) or "(problem)"
            print(_one_line(f"cassia plan: {args.problem}: {where}: {err['msg']}"),
                  file=sys.stderr)
        return 2
    except _BadFile as exc:
        print(f"cassia plan: {exc}", file=sys.stderr)
        return 2
    try:
        schedule = plan(problem, args.method, bid_rule=args.bid_rule,
                        time_limit_s=args.time_limit, seed=args.seed)
    except RuntimeError as exc:  # e.g. exact mode without OR-Tools
        print(f"cassia plan: {exc}", file=sys.stderr)
        return 1
    if args.gantt:
        from clients.gantt import draw_gantt
        try:
            draw_gantt(schedule.to_dict(), args.gantt,
                       title=f"{args.scenario or args.problem} ({schedule.method})")
        except OSError as exc:
            print(f"cassia plan: cannot write --gantt {args.gantt}: {exc.strerror}",
                  file=sys.stderr)
            return 2
    if args.scenario and not args.json:
        print(table4(schedule, args.scenario))
    else:
        print(json.dumps(schedule.to_dict(), indent=2))
    return 0


class _BadFile(Exception):
    pass


def _one_line(text: str) -> str:
    """Escape control characters (ids and keys may contain newlines): one error, one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _read(path: str) -> Problem:
    try:
        text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
    except OSError as exc:
        raise _BadFile(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise _BadFile(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise _BadFile(f"{path}: not JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise _BadFile(f"{path}: not a usable JSON problem: nested too deeply") from None
    except ValueError:  # an integer beyond Python's 4,300-digit conversion limit
        raise _BadFile(f"{path}: not a usable JSON problem: a number has too many digits") from None
    return Problem.from_dict(data)


def table4(schedule: Schedule, scenario: str) -> str:
    """Our schedule and the paper's Table 4, side by side, rows by start time."""
    info = scenario_info(scenario)
    ours = [(a.task, f"{a.start:.1f}", f"{a.finish:.1f}", a.robot) for a in schedule.assignments]
    paper = [(t, f"{s:.1f}", f"{f:.1f}", agent) for t, s, f, agent in info["paper_schedule"]]
    head = ("Task", "Start time(s)", "Finish time(s)", "Agent")
    widths = (5, 14, 15, 7)

    def fmt(row) -> str:
        return "  ".join(str(c).rjust(w) if i in (1, 2) else str(c).ljust(w)
                         for i, (c, w) in enumerate(zip(row, widths)))

    gap = "   |   "
    title_l = f"Cassia ({schedule.method})".ljust(len(fmt(head)))
    lines = [f"{scenario}: makespan {schedule.makespan:.1f} s (paper {info['paper_makespan']:.1f} s), "
             f"lower bound {schedule.lower_bound:.1f} s, gap {100 * schedule.gap:.1f}%"
             + (" (search cut by --time-limit)" if schedule.truncated else ""), "",
             title_l + gap + "Paper, Table 4", fmt(head) + gap + fmt(head)]
    for i in range(max(len(ours), len(paper))):
        left = fmt(ours[i]) if i < len(ours) else " " * len(fmt(head))
        right = fmt(paper[i]) if i < len(paper) else ""
        lines.append(left + gap + right)
    lines.append(fmt(("", "", f"{schedule.makespan:.1f}", "")) + gap +
                 fmt(("", "", f"{info['paper_makespan']:.1f}", "")))
    return "\n".join(lines)
