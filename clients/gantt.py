"""Gantt charts of schedules (agents x time, bars labelled by task), PNG or SVG.

Input is the planner's plain schedule dict (``{"assignments": [{"task", "robot", "start",
"finish"}, ...], "makespan": ...}``), so the simulator and the web page can draw theirs too.
A *handover* — one task split between two agents as consecutive segments (the paper's
suitability stage, e.g. task 9 by M1 then M2) — is drawn hatched, each segment labelled
``task (i/n)``, with a dashed connector from one agent's segment to the next.
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

FORMATS = (".png", ".svg")


def draw_gantt(schedule: dict, path: str | Path, *, title: str | None = None,
               handovers: list[dict] | None = None) -> Path:
    """Draw ``schedule`` to ``path`` (``.png`` or ``.svg``) and return the path.

    ``handovers``: extra segments ``{"task", "robot", "start", "finish"}``; a task whose
    segments (from the schedule and from here) number more than one is a handover, and its
    plain assignment row is replaced by its handover segments when those are given.
    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"gantt file must end in .png or .svg, got {path.name!r}")
    handovers = list(handovers or [])
    handed = {seg["task"] for seg in handovers}
    segments = [a for a in schedule.get("assignments", []) if a["task"] not in handed] + handovers
    by_task: dict[str, list[dict]] = defaultdict(list)
    for seg in segments:
        by_task[seg["task"]].append(seg)
    for segs in by_task.values():
        segs.sort(key=lambda s: (s["start"], s["finish"]))
    robots = sorted({seg["robot"] for seg in segments})
    row = {r: i for i, r in enumerate(robots)}
    colours = plt.get_cmap("tab20")

    fig, ax = plt.subplots(figsize=(10, 1.2 + 0.6 * max(1, len(robots))))
    for n, (task, segs) in enumerate(sorted(by_task.items(), key=lambda kv: kv[1][0]["start"])):
        split = len(segs) > 1
        for i, seg in enumerate(segs):
            y = row[seg["robot"]]
            ax.barh(y, seg["finish"] - seg["start"], left=seg["start"], height=0.6,
                    color=colours(n % 20), edgecolor="black", linewidth=0.6,
                    hatch="//" if split else None)
            label = f"{task} ({i + 1}/{len(segs)})" if split else task
            ax.text((seg["start"] + seg["finish"]) / 2, y, label, ha="center", va="center",
                    fontsize=8)
            if split and i + 1 < len(segs):
                nxt = segs[i + 1]
                ax.annotate("", xy=(nxt["start"], row[nxt["robot"]]), xytext=(seg["finish"], y),
                            arrowprops={"arrowstyle": "->", "linestyle": "--", "color": "black"})
    makespan = schedule.get("makespan")
    if makespan is None and segments:
        makespan = max(seg["finish"] for seg in segments)
    if makespan is not None:
        ax.axvline(makespan, color="red", linestyle=":", linewidth=1)
        ax.text(makespan, len(robots) - 0.4, f" makespan {makespan:.1f} s", color="red",
                fontsize=8, va="bottom")
    ax.set_yticks(range(len(robots)), robots)
    ax.set_ylim(-0.6, len(robots) - 0.1)
    ax.invert_yaxis()
    ax.set_xlabel("time (s)")
    if title:
        ax.set_title(title)
    ax.grid(axis="x", linestyle=":", linewidth=0.5)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    # SVG keeps labels as text (searchable, styleable by the web page), not glyph paths.
    with plt.rc_context({"svg.fonttype": "none"}):
        fig.savefig(path)
    plt.close(fig)
    return path
