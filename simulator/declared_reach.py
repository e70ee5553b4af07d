"""The problem's declared reach over a handover split: the physics decides where an arm can
go, but the problem (the knowledge base's ``reaches``) may say less, e.g. a user took a shelf
out of a robot's reach. The planner honours it; so does a split.

Only the two ends of a task are named locations: its ``location`` and where it puts the
object (:func:`simulator.manipulation.destination`). Handover points in between are on the
table, unnamed, and follow the physics alone.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence


def undeclared_segment(segments: Sequence[tuple[str, int, int]], assigned: str, location: str,
                       place: str, reach: Mapping[str, Sequence[str] | None]) -> str:
    """Why the split gives an end of the task to an agent the problem says does not reach it
    ('' if none): the last segment's agent puts the object at ``place``; a first segment's
    agent other than the ``assigned`` one starts at ``location`` when that is where the
    object is picked (it is not ``place``, as for an unpack from the box). ``reach[agent]``
    None: it reaches everywhere. O(1)."""
    def declares(agent: str, name: str) -> bool:
        names = reach.get(agent)
        return names is None or name in names

    last = segments[-1][0]
    if not declares(last, place):
        return f"{last} does not reach {place!r} (the problem's reach), where the task ends"
    first = segments[0][0]
    if first != assigned and location != place and not declares(first, location):
        return f"{first} does not reach {location!r} (the problem's reach), where the task begins"
    return ""
