"""The evaluation kitchen of the paper (Fig. 3, Table 3) as seed data.

Robots, locations, reach and the 14 unpacking tasks come from the planner's scenario file
``planner/scenarios/kitchen.json`` so the ontology and the planner agree. Quantities the
paper's Tables 1-2 need are added here: Kinova MICO arms (payload about 1.3 kg at full reach,
0.7 m reach, 0.2 m/s end-effector speed, KG-2 gripper of about 0.175 m, small wrist actuators
of a few N m), and CAPDI (the UPC mobile manipulator, values taken as a comparable arm on a
mobile base). Grocery masses and sizes are those of ordinary retail packs.
"""
from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path

from . import crud, state
from .vocab import HISTORY_GRAPH, INSTANCES_GRAPH, STATE_GRAPH

SCENARIO = Path(__file__).resolve().parents[1] / "planner" / "scenarios" / "kitchen.json"

# These differ from the simulator's models (simulator/objects.py: OBJECTS, on which the six
# paper runs are calibrated; simulator/robot_models.py): e.g. CAPDI's opening 0.085 m here,
# 0.175 m there, and the sugar 0.095 m wide here, 0.07 m there. They are kept: the service's
# capacity checks (server/planning.py) and competence factors (server/competence.py) use
# these, and taking the simulator's changes its answers (CAPDI could no longer hold the juice,
# 0.09 m, with this opening; with the simulator's, CAPDI becomes the composition's choice for
# the juice into the fridge, task 13).
ROBOT_QUANTITIES = {  # payload kg, gripper opening m, reach m, max speed m/s, wrist torque N m
    "MobileManipulator": dict(payload=1.5, gripper_opening=0.085, reach=0.9,
                              max_wrist_torque=6.8),
    "RobotArm": dict(payload=1.3, gripper_opening=0.175, reach=0.7, max_speed=0.2,
                     max_wrist_torque=3.6),
}
GROCERIES = [  # id, label, mass kg, width (grasp) m, depth m, height m
    ("sugar", "sugar (green box)", 1.0, 0.095, 0.165, 0.06),
    ("coffee", "coffee (brown box)", 0.25, 0.06, 0.155, 0.09),
    ("tomato", "tomato sauce can (red)", 0.43, 0.074, 0.074, 0.11),
    ("pasta", "pasta (blue box)", 0.5, 0.05, 0.2, 0.11),
    ("milk", "milk carton (pale yellow)", 1.05, 0.065, 0.095, 0.195),
    ("juice", "juice bottle (orange)", 1.1, 0.085, 0.085, 0.26),
]
# Places: id -> (type, part_of, extent). Cupboard shelves and the fridge shelf double as the
# grasp/place locations of the scenario file.
PLACES = {
    "table": ("TableSurface", None, [2.6, 0.9, 0.04]),
    "box": ("Box", None, [0.4, 0.3, 0.15]),
    "left_cupboard": ("Cupboard", None, [0.4, 0.35, 0.8]),
    "right_cupboard": ("Cupboard", None, [0.4, 0.35, 0.8]),
    "left_cupboard_lower": ("Shelf", "left_cupboard", [0.38, 0.33, 0.02]),
    "left_cupboard_middle": ("Shelf", "left_cupboard", [0.38, 0.33, 0.02]),
    "right_cupboard_middle": ("Shelf", "right_cupboard", [0.38, 0.33, 0.02]),
    "fridge_shelf": ("Shelf", "fridge", [0.5, 0.45, 0.02]),
    "box_west": ("Location", "box", None), "box_east": ("Location", "box", None),
    "table_left": ("Location", "table", None), "table_center": ("Location", "table", None),
    "capdi_home": ("Location", None, None),
}
DEVICES = [  # id, type, label, capabilities, has door, initial state
    ("fridge", "Fridge", "fridge with motorized door", ["DoorActuation"], True, "closed"),
    ("cabinet", "Cabinet", "cabinet", [], True, "closed"),
    ("cooker", "InductionCooker", "induction cooker", ["Heating"], False, "off"),
    ("tap", "WaterTap", "automated water tap", ["WaterDispensing"], False, "off"),
    ("camera_1", "Camera3D", "3D camera 1",
     ["ObjectDetection", "ObjectLocalization", "ActivityRecognition"], False, "on"),
    ("camera_2", "Camera3D", "3D camera 2",
     ["ObjectDetection", "ObjectLocalization", "ActivityRecognition"], False, "on"),
    ("ui_app", "UserInterfaceApp", "user interface", ["PersonRobotInteraction"], False, "on"),
]
PEOPLE = [("user", "User", "user"), ("caregiver", "Caregiver", "caregiver")]


def load_scenario(path: Path = SCENARIO) -> dict:
    return json.loads(Path(path).read_text())


def records(scenario: dict) -> list[tuple[str, dict]]:
    """(kind, record) pairs of the whole kitchen, in dependency order."""
    locs = scenario["locations"]
    out: list[tuple[str, dict]] = []
    for pid, (ptype, part_of, extent) in PLACES.items():
        rec = {"id": pid, "type": ptype, "label": pid.replace("_", " ")}
        if pid in locs:
            rec["position"] = locs[pid]
        if extent:
            rec["extent"] = extent
        if part_of:
            rec["part_of"] = part_of
        out.append(("surface", rec))
    for did, dtype, label, caps, door, _ in DEVICES:
        rec = {"id": did, "type": dtype, "label": label, "capabilities": caps}
        if door:
            rec["has_door"] = True
        out.append(("actor" if dtype == "UserInterfaceApp" else "device", rec))
    for gid, label, mass, width, depth, height in GROCERIES:
        out.append(("object", {"id": gid, "type": "GroceryItem", "label": label, "mass": mass,
                               "width": width, "depth": depth, "height": height}))
    for robot in scenario["robots"]:
        q = dict(ROBOT_QUANTITIES[robot["kind"]])
        q.setdefault("max_speed", robot["speed"])
        caps = sorted(set(robot["capabilities"]) | {"Grasping", "Handover"})
        out.append(("actor", {"id": robot["id"], "type": robot["kind"], "label": robot["id"],
                              "capabilities": caps, "reaches": robot["reach"],
                              "base": robot["base"], "location": robot["location"], **q}))
    for pid, ptype, label in PEOPLE:
        out.append(("actor", {"id": pid, "type": ptype, "label": label,
                              "capabilities": ["PersonRobotInteraction"] if ptype == "Caregiver"
                              else []}))
    out.append(("service", {"id": "unpack_groceries_service", "label": "unpack the groceries"}))
    tasks = [{"id": t["id"], "type": t["type"], "action": t["action"], "object": t["object"],
              "surface": t["surface"], "capability": t["capability"],
              "location": t["location"], "duration": float(t["duration"]),
              "predecessors": t["predecessors"]} for t in scenario["tasks"]]
    out.append(("recipe", {"id": "unpack_groceries", "label": "unpack the groceries",
                           "realizes": "unpack_groceries_service", "tasks": tasks}))
    devices = [d[0] for d in DEVICES] + [p[0] for p in PEOPLE]
    for name, scen in scenario["scenarios"].items():
        out.append(("environment", {"id": name, "label": f"evaluation kitchen ({name})",
                                    "members": scen["robots"] + devices}))
    out.append(("environment", {"id": "aurora", "label": "real AURORA setup",
                                "members": ["CAPDI", "M0"] + devices}))
    return out


def seed_kitchen(kb, scenario: dict | None = None, at: datetime | None = None) -> None:
    """Write the kitchen and its initial state (groceries inside the box on the table, doors
    closed, everyone available) in one transaction."""
    scenario = scenario or load_scenario()
    at = at or datetime.now(timezone.utc)
    recs = records(scenario)
    pending = {crud._subject(kind, r["id"]) for kind, r in recs}
    with kb._write():
        for kind, rec in recs:
            _, triples = crud.build(kb, kind, rec, pending)
            kb.add_triples(triples, graph=INSTANCES_GRAPH)
        changes = [(g[0], "location", "box", "inside") for g in GROCERIES]
        changes.append(("box", "location", "table", "on"))
        changes += [(d[0], "door" if d[4] else "device", d[5], None) for d in DEVICES
                    if d[1] != "UserInterfaceApp"]
        changes += [(r["id"], "availability", True, None) for kind, r in recs
                    if kind in ("actor", "device")]
        for seq, (entity, kind, value, rel) in enumerate(changes, start=1):
            _, hist, now, removals = state.change_triples(kb, entity, kind, value,
                                                          relation=rel, at=at, seq=seq)
            kb.add_triples(hist, graph=HISTORY_GRAPH)
            kb.add_triples(now, graph=STATE_GRAPH, remove=removals)
