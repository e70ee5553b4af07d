"""``cassia simulate``: plan a kitchen scenario and execute it in the headless simulator.

Plans with ``planner.load_scenario`` + ``planner.plan``, executes with
``simulator.executor.execute`` (simulated time, pybullet DIRECT) and prints a Table-4-style
schedule (paper section 5) with the measured start/finish, the agent(s) — ``M1+M2`` for a
handover — and where each object ended. By default running tasks are handed over by spatial
suitability (:mod:`simulator.suitability.kitchen_policy`, hysteresis 0.05); ``--handover
none`` keeps the planner's agent for every task. ``--export-reach`` prints the reach and capabilities
computed from the kitchen's geometry instead. Exit codes: 0 every task succeeded, 1 some task
failed, 2 bad input.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clients.cli.paths import directory_problem, file_problem


_DEFAULT_HYSTERESIS = 0.05  # = simulator.suitability.kitchen_policy.DEFAULT_HYSTERESIS (tested)


def register(subparsers: argparse._SubParsersAction) -> None:
    import planner

    parser = subparsers.add_parser(
        "simulate", help="plan and execute a kitchen scenario in the simulator",
        description="Plan a kitchen scenario, execute it in the headless pybullet kitchen and "
                    "print the measured schedule (paper Table 4 layout).")
    parser.add_argument("--scenario", default="kitchen-sim1", metavar="NAME",
                        help=f"one of {', '.join(planner.SCENARIOS)} (default kitchen-sim1)")
    parser.add_argument("--method", default="auction", metavar="METHOD",
                        help=f"planner method: {', '.join(planner.METHODS)} (default auction)")
    parser.add_argument("--handover", default="suitability", choices=("none", "suitability"),
                        help="allocate-then-decompose policy: suitability (default) hands a "
                             "running task to a free agent whose Φ is higher by more than the "
                             "hysteresis; none keeps one agent a task")
    parser.add_argument("--hysteresis", type=float, default=None, metavar="H",
                        help="Φ margin a free agent must gain to take over (default "
                             f"{_DEFAULT_HYSTERESIS}; 0 lets near-equal agents trade the item)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--gantt", type=Path, metavar="FILE", help="write a Gantt chart PNG")
    parser.add_argument("--suitability", type=Path, metavar="DIR",
                        help="also write the suitability maps (.npz) and PNG slices there")
    parser.add_argument("--export-reach", action="store_true",
                        help="print the reach/capabilities computed from the geometry and exit")
    parser.set_defaults(func=run)


def _fail(msg: str) -> int:
    print(f"cassia simulate: {msg}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    import planner

    if args.scenario not in planner.SCENARIOS:
        return _fail(f"--scenario: unknown scenario {args.scenario!r}; "
                     f"choose from {', '.join(planner.SCENARIOS)}")
    if args.method not in planner.METHODS:
        return _fail(f"--method: unknown method {args.method!r}; "
                     f"choose from {', '.join(planner.METHODS)}")
    hysteresis = _DEFAULT_HYSTERESIS if args.hysteresis is None else args.hysteresis
    if not hysteresis >= 0:
        return _fail(f"--hysteresis: must be >= 0, got {args.hysteresis}")
    if args.hysteresis is not None and args.handover == "none":
        return _fail("--hysteresis: only with --handover suitability")
    if args.gantt is not None and args.gantt.suffix.lower() != ".png":
        return _fail(f"--gantt: {str(args.gantt)!r} must end in .png")
    # Outputs that cannot be written are said now, not after minutes of simulation.
    if args.gantt is not None and (why := file_problem(args.gantt)):
        return _fail(f"--gantt: {str(args.gantt)!r}: {why}")
    if args.suitability is not None and (why := directory_problem(args.suitability)):
        return _fail(f"--suitability: {str(args.suitability)!r}: {why}")

    from simulator.reach import export_reach

    if args.export_reach:
        print(json.dumps(export_reach(args.scenario), indent=2))
        return 0

    from tqdm import tqdm

    from simulator.executor import execute

    problem = planner.load_scenario(args.scenario)
    schedule = planner.plan(problem, method=args.method)
    policy = None
    if args.handover == "suitability":
        from simulator.suitability.kitchen_policy import kitchen_handover_policy
        policy = kitchen_handover_policy(args.scenario, hysteresis)
    horizon = max(1.0, schedule.makespan)
    bar = tqdm(total=round(horizon), unit="sim s", file=sys.stderr, desc=args.scenario,
               disable=args.json)
    shown = [0]

    def progress(ev: dict) -> None:
        t = min(round(ev["time"]), bar.total)
        if t > shown[0]:
            bar.update(t - shown[0])
            shown[0] = t

    result = execute(schedule, problem, handover_policy=policy, on_event=progress)
    bar.close()
    data = result.to_dict()
    data["planned_makespan"] = round(schedule.makespan, 4)
    if args.suitability is not None:
        from simulator.suitability.service import write_suitability
        write_suitability(args.suitability, args.scenario)
    if args.gantt is not None:
        write_gantt(data, args.gantt)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(format_table(data))
    return 0 if result.ok else 1


def format_table(data: dict) -> str:
    """Table 4's layout (tasks by measured start) plus the plan and the outcome."""
    rows = [f"{'Task':>4}  {'Start(s)':>8}  {'Finish(s)':>9}  {'Agent':<9}  "
            f"{'planned':>15}  {'object':<7} {'ends on':<22} ok"]
    for t in data["tasks"]:
        planned = f"{t['planned_start']:.1f}-{t['planned_finish']:.1f}"
        rows.append(f"{t['task']:>4}  {t['start']:>8.1f}  {t['finish']:>9.1f}  "
                    f"{t['agent']:<9}  {planned:>15}  {t['object']:<7} "
                    f"{str(t['final_surface']):<22} {'yes' if t['ok'] else 'NO ' + t['error']}")
        for pt in t["handover_points"]:
            rows.append(f"{'':>4}  handover at ({pt[0]:.2f}, {pt[1]:.2f}, {pt[2]:.2f})")
        for note in t.get("notes", []):
            rows.append(f"{'':>4}  {note}")
    rows.append(f"measured makespan {data['makespan']:.1f} s "
                f"(planned {data['planned_makespan']:.1f} s)")
    knocked = data.get("disturbances", [])
    if knocked:
        rows.append(f"items knocked while nobody held them (moved > 5 cm): {len(knocked)}")
    for d in knocked:
        moved = sum((a - b) ** 2 for a, b in zip(d["position"], d["from"])) ** 0.5
        rows.append(f"  {d['time']:7.1f} s  {d['object']:<7} {moved:.2f} m from "
                    f"({', '.join(f'{c:.2f}' for c in d['from'])}); tasks running: "
                    f"{', '.join(d['tasks']) or 'none but its own'}")
    rows += _penetrations(data["tasks"])
    return "\n".join(rows)


def _penetrations(tasks: list[dict]) -> list[str]:
    """Lines for the tasks whose item or arm went into the furniture on the way."""
    from simulator.results import describe_penetration

    went = [t for t in tasks if t.get("penetration")]
    rows = [f"tasks whose item or arm went into the furniture: {len(went)}"] if went else []
    for t in went:
        rows.append(f"  {t['task']:>4}  {t['agent']:<9} {describe_penetration(t['penetration'])}")
    return rows


def write_gantt(data: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    agents = sorted({a for t in data["tasks"] for a in t["agents"]})
    fig, ax = plt.subplots(figsize=(9, 0.6 * len(agents) + 1.2))
    for t in data["tasks"]:
        for a in t["agents"]:
            y = agents.index(a)
            ax.barh(y, t["finish"] - t["start"], left=t["start"], height=0.6,
                    color="tab:green" if t["ok"] else "tab:red", edgecolor="black")
            ax.text(t["start"] + 1, y, t["task"], va="center", fontsize=8)
    ax.set_yticks(range(len(agents)), agents)
    ax.set_xlabel("simulated time (s)")
    ax.set_title(f"{data['scenario']}: measured makespan {data['makespan']:.1f} s")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
