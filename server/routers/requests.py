"""``POST /services/{id}/requests``: decompose a service's recipe into its precedence graph,
build the planning problem from the knowledge base (:mod:`server.planning`) and run the
auction; ``GET /requests/{id}`` shows a request again. Requests are kept in
``app.state.requests`` and saved in the data directory (:mod:`server.records`), so they
outlive a restart. Several may overlap: a request is planned without the robots that running
executions still need (``excluded``: "busy in execution X"), and refused (409, ``busy``) when
its recipe moves an object that one of them has still to move, or when nothing is left to do
a task but busy robots; and (409, ``nothing-to-do``) when every object its recipe moves is
already where the recipe would leave it. Tasks whose object is already there are left out
(``skipped``, :mod:`server.recipe_state`): only the sugar new in the box is unpacked.

A request starts its execution at once (:mod:`server.executions`); the request names it.
"""
from __future__ import annotations

import uuid
from collections.abc import Sequence
from typing import Any

from fastapi import APIRouter, Body, Depends, Path, Request, Response

import planner
from ontology import crud, queries
from ontology import state as kb_state
from server.auth import require_write_token
from server.composition import service_exists
from server.deps import get_kb
from server.errors import ApiError
from server.execution_record import TERMINAL
from server.knowledge import KnowledgeError, run_blocking
from server.planning import problem_for_recipe, unholdable
from server.recipe_state import (already_done, done_objects, offer_for_what_is_left,
                                 skip_done)
from server.schemas.services import ServiceRequest, ServiceRequestCreate

router = APIRouter(tags=["services"])


def _choose_recipe(kb: Any, service: str, environment: str | None,
                   objects: dict[str, dict]) -> str:
    """The first recipe realising ``service`` that is possible now for what the state's
    ``objects`` leave it to do; ApiError otherwise."""
    if not service_exists(kb, service):
        raise ApiError(404, f"No service {service!r}.",
                       errors=[{"loc": ["path", "id"], "msg": "unknown service"}], kind="not-found")
    recipes = {r["id"]: r["tasks"] for r in crud.list_(kb, "recipe")
               if r.get("realizes") == service}
    offers = [offer_for_what_is_left(o, recipes[o["recipe"]], objects)
              for o in queries.possible_recipes(kb, environment=environment)
              if o["recipe"] in recipes]
    for offer in offers:
        if offer["possible"]:
            return offer["recipe"]
    missing = sorted({m for o in offers for m in o["missing"]})
    raise ApiError(409, f"Service {service!r} is not offered now: no available actor has "
                   f"{', '.join(missing) or 'a recipe for it'}.",
                   errors=[{"loc": ["path", "id"], "msg": f"missing capability {m}"}
                           for m in missing] or [{"loc": ["path", "id"], "msg": "no recipe"}],
                   kind="not-offered")


def _refuse_objects_in_use(recipe: str, tasks: list[dict], busy_objects: dict[str, str]
                           ) -> None:
    """ApiError 409 when the recipe's ``tasks`` move an object a running execution has still
    to move."""
    clash = sorted({t["object"] for t in tasks if t.get("object") in busy_objects})
    if clash:
        raise ApiError(409, f"Recipe {recipe!r} moves {', '.join(clash)}, which a running "
                       f"execution has still to move; wait for it or cancel it.", kind="busy",
                       errors=[{"loc": ["path", "id"],
                                "msg": f"{o} is still to be moved by execution {busy_objects[o]}"}
                               for o in clash])


def _refuse_nothing_to_do(recipe: str, tasks: list[dict], objects: dict[str, dict]) -> None:
    """ApiError 409 when every object the recipe moves is already where it would leave it
    (asking again to unpack groceries already put away)."""
    places = already_done(tasks, objects)
    if places:
        raise ApiError(409, f"Nothing to do: every object recipe {recipe!r} moves is already "
                       "where it would leave it.", kind="nothing-to-do",
                       errors=[{"loc": ["path", "id"], "msg": f"{o} is already on {s}"}
                               for o, s in sorted(places.items())])


async def start_request(app: Any, kb: Any, service: str, options: ServiceRequestCreate,
                        kept_with: Sequence[tuple[str, str, dict]] = (),
                        proposal: str | None = None) -> dict:
    """Plan ``service`` under the current state and start its execution; the request record.
    ``kept_with``: other ``(kind, id, doc)`` records saved in the request's transaction (the
    answer to the proposal that asked for it); ``proposal``: that proposal's id, kept in the
    record (its acceptance lapses by this request's execution alone). Raises :class:`ApiError` (404 unknown
    service, 409 not offered or busy, 422 bad option)."""
    method = options.method or planner.DEFAULT_METHOD
    bid_rule = options.bid_rule or planner.DEFAULT_BID_RULE
    for name, value, allowed in (("method", method, planner.METHODS),
                                 ("bid_rule", bid_rule, tuple(planner.BID_RULES))):
        if value not in allowed:
            raise ApiError(422, f"Unknown {name} {value!r}.", kind="validation",
                           errors=[{"loc": ["body", name],
                                    "msg": f"must be one of {', '.join(allowed)}"}])

    runner = app.state.executions

    def work(busy_robots: dict[str, str], busy_objects: dict[str, str]) -> dict:
        objects = kb_state.state(kb)["objects"]
        recipe = _choose_recipe(kb, service, options.environment, objects)
        problem, excluded = problem_for_recipe(kb, recipe, environment=options.environment,
                                               busy=busy_robots)
        _refuse_objects_in_use(recipe, problem["tasks"], busy_objects)
        _refuse_nothing_to_do(recipe, problem["tasks"], objects)
        problem["tasks"], skipped = skip_done(problem["tasks"],
                                              done_objects(problem["tasks"], objects))
        try:
            schedule = planner.plan(planner.Problem.from_dict(problem), method,
                                    bid_rule=bid_rule)
        except planner.ProblemError as exc:
            busy = {r: why for r, why in excluded.items() if r in busy_robots}
            unheld = unholdable(problem)
            if unheld and not busy:  # it said only "no robot has capability 'X@cup'"
                raise ApiError(409, f"Service {service!r} cannot be planned: "
                               f"{unheld[0]['msg']}.", kind="not-plannable",
                               errors=unheld) from None
            if not busy:
                raise
            raise ApiError(409, f"Service {service!r} cannot be planned while robots it needs "
                           f"are busy ({exc}).", kind="busy",
                           errors=[{"loc": ["path", "id"], "msg": f"{r} is {why}"}
                                   for r, why in sorted(busy.items())]) from None
        return {"id": uuid.uuid4().hex, "service": service, "recipe": recipe,
                "status": "planned", "excluded": excluded, "skipped": skipped,
                "problem": problem,
                "schedule": schedule.to_dict()}

    # Overlapping requests (paper §3) share the kitchen: a request plans without the robots
    # and objects that running executions still need, and it begins before the next one looks.
    async with runner.admission:
        try:
            record = await run_blocking(work, *runner.commitments())
        except KnowledgeError as exc:
            raise ApiError(422, str(exc), kind="validation",
                           errors=[{"loc": ["body", "environment"], "msg": str(exc)}]) from None
        except planner.ProblemError as exc:  # the knowledge base holds facts the planner refuses
            raise ApiError(409, f"The knowledge base does not make a plannable problem: {exc}",
                           errors=[{"loc": ["problem", *e["loc"]], "msg": e["msg"]}
                                   for e in exc.errors], kind="not-plannable") from None
        # The request is kept (across restarts) before its execution begins: a crash in
        # between leaves a request whose execution never began (shown "interrupted"), not
        # an execution without its request.
        record.update(status="executing", execution=uuid.uuid4().hex)
        if proposal is not None:
            record["proposal"] = proposal
        app.state.requests[record["id"]] = record
        app.state.records.put_many([("request", record["id"], record), *kept_with])
        runner.begin(record, execution_id=record["execution"])
    return record


@router.post("/services/{id}/requests", response_model=ServiceRequest, status_code=201,
             dependencies=[Depends(require_write_token)], summary="Request a service")
async def request_service(request: Request, response: Response, id: str = Path(),
                          body: ServiceRequestCreate = Body(default_factory=ServiceRequestCreate),
                          kb: Any = Depends(get_kb)) -> dict:
    record = await start_request(request.app, kb, id, body)
    response.headers["Location"] = f"/requests/{record['id']}"
    return record


@router.get("/requests/{id}", response_model=ServiceRequest, summary="A service request")
async def get_request(request: Request, id: str = Path()) -> dict:
    record = request.app.state.requests.get(id)
    if record is None:
        raise ApiError(404, f"No request {id!r}.",
                       errors=[{"loc": ["path", "id"], "msg": "unknown request"}], kind="not-found")
    # A request's status follows its execution's once that has ended (derived, never stale).
    execution = request.app.state.executions.executions.get(record.get("execution", ""))
    if execution is None and record.get("execution"):
        return {**record, "status": "interrupted"}  # the service stopped before it began
    if execution is not None and execution.status in TERMINAL:
        return {**record, "status": execution.status}
    return record
