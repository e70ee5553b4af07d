"""From the knowledge base to the planner's problem (paper §3 → §4.2): a recipe's tasks with
their precedence graph, and the actors available now with their capabilities expanded through
the hierarchy (an actor with ``PickAndPlace`` can do a ``Manipulation`` task... and every
ancestor of what it has), reach from the ``canReach`` facts, travel speed from the facts for
actors that can navigate (the others are fixed: speed 0), and payload and gripper opening
against each task's object: the planner knows capability and reach only, so a task whose
object some capable robots cannot hold gets a task-specific capability
(``PickAndPlace@sugar``) that only the robots able to hold it have; its ``meta`` keeps the
recipe's capability and who was left out, and why.

Cost: O(A·C) capability-ancestor lookups for A actors with C capabilities each, plus one read
per record (reads wait for a pending reasoning run: :mod:`ontology.autoreason`).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ontology import crud, queries
from ontology import state as kb_state
from server.competence import cannot_hold

NAVIGATION = "Navigation"
_TASK_KEYS = ("id", "capability", "duration", "location", "predecessors", "type", "action",
              "object", "surface")


def problem_for_recipe(kb: Any, recipe_id: str, *, environment: str | None = None,
                       busy: Mapping[str, str] | None = None) -> tuple[dict, dict[str, str]]:
    """``(problem, excluded)``: the planner problem JSON for recipe ``recipe_id`` under the
    current state, and why each actor able to help was left out (unavailable, not in the
    environment, no known location, or ``busy``: robot -> the execution that still needs
    it). Raises ``KnowledgeError`` for an unknown recipe or environment."""
    busy = busy or {}
    recipe = crud.get(kb, "recipe", recipe_id)
    tasks = [{k: t[k] for k in _TASK_KEYS if t.get(k) is not None} for t in recipe["tasks"]]
    needed = {t["capability"] for t in tasks}
    places = {p["id"]: p["position"] for p in crud.list_(kb, "surface") if "position" in p}
    available = kb_state.state(kb)["actors"]
    members = set(crud.get(kb, "environment", environment)["members"]) if environment else None
    robots, excluded = [], {}
    for actor in crud.list_(kb, "actor"):
        expanded = sorted({a for c in actor.get("capabilities", [])
                           for a in queries.capability_ancestors(kb, c)})
        if not needed & set(expanded):
            continue  # cannot help with this recipe at all
        if available.get(actor["id"], True) is False:
            excluded[actor["id"]] = "unavailable"
        elif actor["id"] in busy:
            excluded[actor["id"]] = f"busy in execution {busy[actor['id']]}"
        elif members is not None and actor["id"] not in members:
            excluded[actor["id"]] = f"not a member of {environment}"
        elif actor.get("location") not in places:
            excluded[actor["id"]] = "no known location"
        else:
            robot: dict[str, Any] = {
                "id": actor["id"], "capabilities": expanded, "location": actor["location"],
                "speed": float(actor.get("max_speed", 0.0)) if NAVIGATION in expanded else 0.0}
            if "reaches" in actor:
                robot["reach"] = [p for p in actor["reaches"] if p in places]
            for meta_key, field in (("kind", "type"), ("base", "base")):
                if actor.get(field) is not None:
                    robot[meta_key] = actor[field]
            robots.append(robot)
    _restrict_to_holders(tasks, robots, {a["id"]: a for a in crud.list_(kb, "actor")},
                         {o["id"]: o for o in crud.list_(kb, "object")})
    problem = {"name": recipe_id, "locations": places, "robots": robots, "tasks": tasks}
    return problem, excluded


def _restrict_to_holders(tasks: list[dict], robots: list[dict], actors: dict[str, dict],
                         objects: dict[str, dict]) -> None:
    """Payload and gripper feasibility through task-specific capabilities (in place)."""
    for task in tasks:
        obj = objects.get(task.get("object"))
        if obj is None:
            continue
        able = [r for r in robots if task["capability"] in r["capabilities"]]
        refused = {r["id"]: why for r in able if (why := cannot_hold(actors[r["id"]], obj))}
        if not refused:
            continue
        specific = f"{task['capability']}@{obj['id']}"
        task["meta"] = {"capability": task["capability"], "cannot_hold": refused}
        task["capability"] = specific
        for robot in able:
            if robot["id"] not in refused and specific not in robot["capabilities"]:
                robot["capabilities"].append(specific)


def unholdable(problem: dict) -> list[dict]:
    """Why no robot of ``problem`` can do a task whose object every robot able to do it
    cannot hold (:func:`_restrict_to_holders` gave it a capability nobody has): one error
    per such task, ``{"loc": ["problem", "tasks", i, "object"], "msg": ...}`` naming each
    robot's limit; empty when there is none."""
    errors = []
    for i, task in enumerate(problem["tasks"]):
        refused = (task.get("meta") or {}).get("cannot_hold")
        if refused and not any(task["capability"] in r["capabilities"]
                               for r in problem["robots"]):
            why = "; ".join(f"{robot}: {reason}" for robot, reason in sorted(refused.items()))
            errors.append({"loc": ["problem", "tasks", i, "object"],
                           "msg": f"no robot can hold {task['object']!r} for task "
                                  f"{task['id']!r} ({why})"})
    return errors
