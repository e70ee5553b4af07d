"""The kitchen's furniture (paper Fig. 1 and Fig. 3), built into a :class:`simulator.world.Kitchen`
from its primitive boxes (``kitchen._panel``) and a generated URDF for the fridge's door."""
from __future__ import annotations

import math
from typing import Any

import pybullet as p

from simulator import layout, urdf
from simulator.objects import BOX_FLOOR

# Fridge: a flap door hinged along its top edge; positive angles lift it outwards.
FRIDGE_X = (-0.2, 0.4)
FRIDGE_FRONT = 0.72
DOOR_OPEN = math.radians(95.0)
DOOR_MAX_VELOCITY = 0.8     # rad/s
DOOR_MAX_FORCE = 40.0       # N·m (the 4 kg flap needs ~13 N·m against gravity)


def build_furniture(kitchen: Any) -> None:
    """The table (cooker zone, sink and tap), both cupboards, the cabinet and the box."""
    top = layout.TABLE_TOP
    kitchen._panel((-1.05, 0.95), (-0.2, 0.4), (top - 0.03, top), surface="table")
    for lx in (-1.0, 0.9):
        for ly in (-0.15, 0.35):
            kitchen._panel((lx - 0.02, lx + 0.02), (ly - 0.02, ly + 0.02), (0.0, top - 0.03),
                           name="table leg")
    # Induction cooker zone and sink with its automated tap (state: kitchen.tap_on).
    kitchen._panel((0.45, 0.75), (-0.15, 0.1), (top, top + 0.004), rgba=(0.1, 0.1, 0.1, 1),
                   name="cooker")
    kitchen._panel((-0.05, 0.2), (-0.18, 0.0), (top, top + 0.004), rgba=(0.6, 0.65, 0.7, 1),
                   name="sink")
    kitchen._panel((0.06, 0.09), (-0.03, 0.0), (top, top + 0.25), rgba=(0.8, 0.8, 0.85, 1),
                   name="tap")
    kitchen.tap_on = False
    # Left cupboard: lower and middle shelves; right cupboard: middle shelf. Wall cupboards
    # (back at y = 0.8) above the worktop level, with a ceiling 30 cm or more above the top
    # shelf (the pasta, 19 cm, stands upright under it with the hand's margin).
    # The right one hangs higher (its middle shelf at 1.40 m), above CAPDI's arm's reach.
    for name, (x0, x1), levels, ceiling in (
            ("left_cupboard", (-1.35, -0.95), {"lower": 0.88, "middle": 1.18}, 1.6),
            ("right_cupboard", (0.5, 0.9), {"middle": 1.40}, 1.72)):
        bottom = min(levels.values()) - 0.03
        for shelf, z in levels.items():
            kitchen._panel((x0, x1), (0.45, 0.8), (z - 0.02, z), surface=f"{name}_{shelf}")
        kitchen._panel((x0, x1), (0.8, 0.82), (bottom, ceiling), name=f"{name} back wall")
        kitchen._panel((x0 - 0.02, x0), (0.45, 0.82), (bottom, ceiling), name=f"{name} left wall")
        kitchen._panel((x1, x1 + 0.02), (0.45, 0.82), (bottom, ceiling),
                       name=f"{name} right wall")
        kitchen._panel((x0, x1), (0.45, 0.82), (ceiling - 0.02, ceiling), name=f"{name} ceiling")
    kitchen._panel((-1.5, -1.1), (0.45, 0.8), (0.0, 0.7), rgba=(0.55, 0.4, 0.3, 1),
                   name="cabinet")
    # Grocery box: floor and four low walls.
    bx, by, bh = (-1.0, -0.52), (0.04, 0.24), 0.10
    kitchen._panel(bx, by, (top, BOX_FLOOR), rgba=(0.7, 0.55, 0.35, 1), surface="box")
    for wall in (((bx[0], bx[1]), (by[0] - 0.01, by[0])), ((bx[0], bx[1]), (by[1], by[1] + 0.01)),
                 ((bx[0] - 0.01, bx[0]), by), ((bx[1], bx[1] + 0.01), by)):
        kitchen._panel(wall[0], wall[1], (top, top + bh), rgba=(0.7, 0.55, 0.35, 1),
                       name="box wall")

def build_fridge(kitchen: Any) -> None:
    """The fridge: shell, shelf and its motorized flap door (``kitchen.door``)."""
    (x0, x1), y0, y1 = FRIDGE_X, FRIDGE_FRONT, 1.3
    kitchen._panel((x0, x1), (y0, y1), (0.0, 0.8), rgba=(0.9, 0.9, 0.92, 1),
                   name="freezer")
    kitchen._panel((x0, x1), (y0, y1), (0.91, 0.93), surface="fridge", name="fridge shelf")
    white = (0.9, 0.9, 0.92, 1)
    kitchen._panel((x0, x1), (y1 - 0.02, y1), (0.8, 1.5), rgba=white, name="fridge back wall")
    kitchen._panel((x0, x0 + 0.02), (y0, y1), (0.8, 1.5), rgba=white, name="fridge left wall")
    kitchen._panel((x1 - 0.02, x1), (y0, y1), (0.8, 1.5), rgba=white, name="fridge right wall")
    kitchen._panel((x0, x1), (y0, y1), (1.48, 1.5), rgba=white, name="fridge ceiling")
    # The door is an up-and-over flap hinged along its top edge (axis along x), so that
    # opened it sits horizontal at 1.5 m, above every arm's working space.
    w = x1 - x0
    text = "\n".join([
        '<?xml version="1.0"?>', '<robot name="fridge_door">',
        urdf.box_link("hinge", (0.02, 0.02, 0.02), 0.1),
        # a 1 cm gap to the shell so the closed door touches nothing
        urdf.box_link("door", (w - 0.02, 0.03, 0.66), 4.0, xyz=(0.0, -0.025, -0.34),
                      rgba=(0.85, 0.85, 0.9, 1)),
        '<joint name="door_hinge" type="revolute"><parent link="hinge"/><child link="door"/>'
        '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="-1 0 0"/>'
        f'<limit lower="0" upper="{DOOR_OPEN + 0.1:.4f}" effort="{DOOR_MAX_FORCE}" '
        f'velocity="{DOOR_MAX_VELOCITY}"/></joint>', '</robot>'])
    kitchen.door = p.loadURDF(urdf.write("fridge_door", text), ((x0 + x1) / 2, y0, 1.5),
                           useFixedBase=True, physicsClientId=kitchen.cid)
    kitchen.furniture.append(kitchen.door)
    kitchen.part_names[kitchen.door] = "fridge door"
    kitchen.set_door_target(0.0)
