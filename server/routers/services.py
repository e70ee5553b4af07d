"""``/services/offers``: the services offered now, from the capabilities of the actors
available now (paper §3), for the tasks the state has left to do
(:mod:`server.recipe_state`); taking an actor offline (a state event) changes it at once.
``/services/proposals``: proactive offers raised by context rules (:mod:`server.proactive`),
which the user accepts or declines. ``/services/{id}/composition``: the skills composing a
service, ranked by competence under the current context (:mod:`server.composition`)."""
from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Depends, Path, Query, Request, Response

from ontology import crud, queries
from ontology import state as kb_state
from server import proactive
from server.composition import compose
from server.auth import require_write_token
from server.deps import get_kb
from server.errors import ApiError
from server.knowledge import KnowledgeError, run_blocking
from server.recipe_state import already_done, offer_for_what_is_left
from server.routers.requests import start_request
from server.schemas.services import (Composition, Proposal, ServiceOffer, ServiceRequest,
                                     ServiceRequestCreate)

router = APIRouter(prefix="/services", tags=["services"])


@router.get("/offers", response_model=list[ServiceOffer], summary="Services offered now")
async def offers(request: Request,
                 environment: str | None = Query(None, description="Only its member actors."),
                 kb: Any = Depends(get_kb)) -> list[dict]:
    try:
        return await run_blocking(_offers_now, request, kb, environment)
    except KnowledgeError as exc:
        raise ApiError(422, str(exc), errors=[{"loc": ["query", "environment"],
                       "msg": str(exc)}], kind="validation") from None


def _offers_now(request: Request, kb: Any, environment: str | None = None) -> list[dict]:
    """Every recipe's offer (:func:`ontology.queries.possible_recipes`) with what running
    executions hold of it (:func:`_with_commitments`)."""
    robots, objects = request.app.state.executions.commitments()
    recipes = {r["id"]: r["tasks"] for r in crud.list_(kb, "recipe")}
    where = kb_state.state(kb)["objects"]
    out = []
    for offer in queries.possible_recipes(kb, environment=environment):
        tasks = recipes.get(offer["recipe"], [])
        offer = offer_for_what_is_left(offer, tasks, where)
        out.append(_with_commitments(offer, tasks, robots, objects, where))
    return out


def _with_commitments(offer: dict, tasks: list[dict], robots: dict[str, str],
                      objects: dict[str, str], where: dict[str, dict]) -> dict:
    """``offer`` with what running executions hold of it (``busy`` actors, objects
    ``in_use``), whether its work is ``done`` already, and whether a request now would be
    planned (``ready``): the checks of :func:`server.routers.requests.start_request` before
    planning."""
    busy = {a: f"busy in execution {robots[a]}"
            for actors in offer["actors"].values() for a in actors if a in robots}
    moved = sorted({t["object"] for t in tasks if t.get("object")})
    in_use = {o: objects[o] for o in moved if o in objects}
    free = all(set(actors) - set(busy) for actors in offer["actors"].values())
    done = bool(already_done(tasks, where))
    return {**offer, "busy": dict(sorted(busy.items())), "in_use": in_use, "done": done,
            "ready": offer["possible"] and free and not in_use and not done}


def _acceptance_lapsed(app: Any, rule: proactive.ContextRule,
                       service_of: dict[str, str]) -> bool:
    """Whether the execution of the request that accepting ``rule``'s proposal made was
    cancelled or failed: the context is still there (the box still on the table), so the
    work is proposed again. It used to stay "accepted", and the work was never proposed
    again. One cut by a restart keeps it (its request is kept; accepting again made a second
    one). Only the proposal's own request counts: another request for the same service that
    failed beside it used to make the proposal lapse while its own execution ran."""
    executions = app.state.executions.executions
    mine = [r for r in app.state.requests.values() if r.get("proposal") == rule.id]
    if mine:
        execution = executions.get(mine[-1].get("execution", ""))
    else:  # an acceptance kept before requests named their proposal: the service's latest
        ours = [ex for ex in list(executions.values())
                if service_of.get(ex.recipe) == rule.service]
        execution = ours[-1] if ours else None
    return execution is not None and execution.status in ("cancelled", "failed")


async def _proposals(request: Request, kb: Any) -> list[dict]:
    answers = request.app.state.proposal_answers
    answered = set(answers)

    def work() -> list[dict]:
        service_of = {r["id"]: r["realizes"] for r in crud.list_(kb, "recipe")
                      if r.get("realizes")}
        offers = [o for o in _offers_now(request, kb) if o["recipe"] in service_of]
        offered = {service_of[o["recipe"]] for o in offers if o["possible"]}
        ready = {service_of[o["recipe"]] for o in offers if o["ready"]}
        for rule in proactive.RULES:
            if answers.get(rule.id) == "accepted" and _acceptance_lapsed(request.app, rule,
                                                                          service_of):
                answers.pop(rule.id)
        found = proactive.proposals(kb_state.state(kb), offered, answers)
        # Nothing is newly proposed that a request could not start now: while a running
        # execution holds its robots or objects (the user asked for it directly, say), the
        # box still on the table would have proposed unpacking it again. Answered ones stay.
        return [p for p in found if p["status"] != "proposed" or p["service"] in ready]
    found = await run_blocking(work)
    for rule in answered - set(answers):  # pruned: its context went away
        request.app.state.records.delete("proposal_answer", rule)
    return found


@router.get("/proposals", response_model=list[Proposal], summary="Proactive offers now")
async def list_proposals(request: Request, kb: Any = Depends(get_kb)) -> list[dict]:
    return await _proposals(request, kb)


async def _answerable(request: Request, kb: Any, rule: str) -> dict:
    for proposal in await _proposals(request, kb):
        if proposal["id"] == rule:
            if proposal["status"] != "proposed":
                raise ApiError(409, f"Proposal {rule!r} was already {proposal['status']}.",
                               errors=[{"loc": ["path", "id"], "msg": proposal["status"]}],
                               kind="conflict")
            return proposal
    raise ApiError(404, f"No proposal {rule!r} now.",
                   errors=[{"loc": ["path", "id"], "msg": "not proposed now"}], kind="not-found")


def _answer_record(rule: str, answer: str) -> tuple[str, str, dict]:
    """The saved form of the user's answer, so it outlives a restart (a declined offer stays
    declined)."""
    return "proposal_answer", rule, {"id": rule, "answer": answer}


@router.post("/proposals/{id}/accept", response_model=ServiceRequest, status_code=201,
             dependencies=[Depends(require_write_token)],
             summary="Accept a proactive offer: request its service")
async def accept_proposal(request: Request, response: Response, id: str = Path(),
                          kb: Any = Depends(get_kb)) -> dict:
    async with request.app.state.answering:  # two answers at once: the second sees the first
        proposal = await _answerable(request, kb, id)
        # The answer is saved with the request: a kill -9 between the two used to keep the
        # request but lose the answer, and the proposal, offered again, made a second request.
        record = await start_request(request.app, kb, proposal["service"],
                                     ServiceRequestCreate(),
                                     kept_with=[_answer_record(id, "accepted")],
                                     proposal=id)
        request.app.state.proposal_answers[id] = "accepted"
    response.headers["Location"] = f"/requests/{record['id']}"
    return record


@router.post("/proposals/{id}/decline", response_model=Proposal,
             dependencies=[Depends(require_write_token)], summary="Decline a proactive offer")
async def decline_proposal(request: Request, id: str = Path(),
                           kb: Any = Depends(get_kb)) -> dict:
    async with request.app.state.answering:
        proposal = await _answerable(request, kb, id)
        request.app.state.proposal_answers[id] = "declined"
        request.app.state.records.put(*_answer_record(id, "declined"))
    return {**proposal, "status": "declined"}


@router.get("/{id}/composition", response_model=Composition,
            summary="Skills composing a service, ranked by competence now")
async def composition(id: str = Path(), kb: Any = Depends(get_kb)) -> dict:
    return await run_blocking(compose, kb, id)
