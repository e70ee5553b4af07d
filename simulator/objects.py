"""The items the kitchen builds: the six groceries of the paper's Table 3, and boxes for
objects a user adds to the knowledge base (no pybullet here: the service reads these tables
without the physics).

The six paper runs are calibrated on :data:`OBJECTS` (sizes, masses, where each starts in
the box). The knowledge base's seed (``ontology/seed.py: GROCERIES``) has its own sizes and
masses for them, which the service's capacity checks and competence factors use; they are
not made one with these, as that changes the service's answers (see that module).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ObjectSpec:
    """An item: box (sx, sy, h) or cylinder (radius, h); mass in kg. ``grasp``: the span
    the gripper closes across when the object says so (a user's object: its ``width``,
    the box's x extent), else the smallest horizontal extent."""

    shape: str
    size: tuple[float, ...]
    mass: float
    rgba: tuple[float, float, float, float]
    grasp: float | None = None

    @property
    def height(self) -> float:
        return self.size[-1]

    @property
    def width(self) -> float:
        """What the two-finger gripper must span."""
        if self.grasp is not None:
            return self.grasp
        return 2 * self.size[0] if self.shape == "cylinder" else min(self.size[:2])

    @property
    def radius(self) -> float:
        """Horizontal bounding radius (about the vertical axis, any heading)."""
        return self.size[0] if self.shape == "cylinder" else math.hypot(*self.size[:2]) / 2


# Paper, section 5: sugar (green box), coffee (brown), tomato sauce can (red), pasta (blue),
# milk carton (pale yellow), juice bottle (orange). Sizes/masses of common retail packs.
OBJECTS: dict[str, ObjectSpec] = {
    "sugar": ObjectSpec("box", (0.07, 0.11, 0.16), 1.0, (0.2, 0.7, 0.2, 1)),
    "coffee": ObjectSpec("box", (0.09, 0.05, 0.13), 0.25, (0.45, 0.3, 0.15, 1)),
    "tomato": ObjectSpec("cylinder", (0.037, 0.11), 0.40, (0.85, 0.1, 0.1, 1)),
    "pasta": ObjectSpec("box", (0.05, 0.12, 0.19), 0.50, (0.2, 0.3, 0.85, 1)),
    "milk": ObjectSpec("box", (0.07, 0.07, 0.20), 1.03, (0.95, 0.92, 0.6, 1)),
    "juice": ObjectSpec("cylinder", (0.045, 0.22), 1.05, (1.0, 0.55, 0.05, 1)),
}

# Where each item starts in the grocery box (x, y): west part reachable by M0 only,
# east part by M0 and M1 (the reach test checks that via box_west / box_east).
BOX_FLOOR = 0.76
START_XY = {
    "sugar": (-0.94, 0.14), "pasta": (-0.86, 0.14), "milk": (-0.78, 0.12),
    "coffee": (-0.68, 0.10), "juice": (-0.58, 0.10), "tomato": (-0.62, 0.18),
}

# A user's object is built as a box of its recorded dimensions, in this colour.
ADDED_RGBA = (0.6, 0.6, 0.65, 1.0)
DIMENSIONS = ("mass", "width", "depth", "height")
# m: larger than any shelf or the table is no item of this kitchen
MAX_EXTENT = 1.0


def spec_from_record(record: Mapping[str, Any]) -> ObjectSpec:
    """The box the kitchen builds for a knowledge-base object (``ontology.crud`` record:
    ``mass`` kg, ``width`` m = the grasp span, along x; ``depth`` along y; ``height``).
    ValueError saying which fact is missing or out of range."""
    name = record.get("id", "?")
    missing = [k for k in DIMENSIONS if record.get(k) is None]
    if missing:
        raise ValueError(f"{name!r} has no {' or '.join(missing)} in the knowledge base")
    values = {k: float(record[k]) for k in DIMENSIONS}
    for k, v in values.items():
        if not math.isfinite(v) or v <= 0:
            raise ValueError(f"{name!r}: {k} must be > 0, the knowledge base says {v}")
        if k != "mass" and v > MAX_EXTENT:
            raise ValueError(f"{name!r}: {k} {v} m is more than the kitchen's items can be "
                             f"({MAX_EXTENT} m)")
    return ObjectSpec("box", (values["width"], values["depth"], values["height"]),
                      values["mass"], ADDED_RGBA, grasp=values["width"])

