"""The knowledge-base resources as REST collections: list, get, create, update (PATCH: only
the fields sent), delete. One generic router per kind over ``ontology.crud``; writes need the
bearer token; every knowledge-base call runs off the event loop.

Status codes: 201 created, 204 deleted, 404 unknown id, 409 id taken, 422 invalid field
(pydantic, or the knowledge base's :class:`KnowledgeError` naming the term).

A write's checks (exists? name taken? in use?), the write and the record it answers run in
one transaction: no other write can slip between check and write, and reads inside a write
transaction do not wait for the reasoner (:meth:`ontology.KnowledgeBase.wait_fresh`), so a
burst of writes is not one reasoning run per write. Reads wait for it: read-your-writes.

No ``from __future__ import annotations`` here: FastAPI must see the body classes the
factory closes over, not their names.
"""

import re
from contextlib import nullcontext
from typing import Any

from fastapi import APIRouter, Depends, Path, Query, Request, Response
from pydantic import BaseModel

from ontology import crud, queries
from server.auth import require_write_token
from server.deps import get_kb
from server.errors import ApiError
from server.knowledge import KnowledgeError, run_blocking
from server.schemas import resources as s


def _field_of(exc: KnowledgeError, fields: set[str]) -> str | None:
    """The body field a KnowledgeError is about. Its ``term`` is the field, or else the
    offending *value* (an unknown class 'Food'), and then the message starts with the field
    ("type: 'Food' is not a kind of Item", "task t1: unknown predecessor 'x'")."""
    term = getattr(exc, "term", None)
    if term in fields:
        return term
    word = re.match(r"\w*", str(exc)).group()
    if word in fields:
        return word
    if word == "task" and "tasks" in fields:
        return "tasks"
    return None


def knowledge_422(exc: KnowledgeError, fields: set[str]) -> ApiError:
    """A KnowledgeError as 422, located at the body field it names (when it names one)."""
    field = _field_of(exc, fields)
    loc = ["body", field] if field else ["body"]
    return ApiError(422, str(exc), errors=[{"loc": loc, "msg": str(exc)}], kind="validation")


def _exists_now(kb: Any, kind: str, ident: str) -> bool:
    try:
        return crud.exists(kb, kind, ident)
    except KnowledgeError:  # not even a well-formed id: nothing can have it
        return False


async def _exists(kb: Any, kind: str, ident: str) -> bool:
    return await run_blocking(_exists_now, kb, kind, ident)


def _not_found(kind: str, ident: str) -> ApiError:
    return ApiError(404, f"No {kind} {ident!r}.", errors=[{"loc": ["path", "id"],
                    "msg": f"unknown {kind}"}], kind="not-found")


def resource_router(kind: str, plural: str, create: type[BaseModel], update: type[BaseModel],
                    out: type[BaseModel], extra: Any = None) -> APIRouter:
    """Routes ``/{plural}`` and ``/{plural}/{id}`` for ``ontology.crud`` kind ``kind``.
    ``extra(kb, record) -> record`` adds derived fields to what GET answers."""
    router = APIRouter(prefix=f"/{plural}", tags=[plural])
    fields = set(create.model_fields)
    write = [Depends(require_write_token)]

    def shaped_now(kb: Any, record: dict) -> dict:
        return extra(kb, record) if extra else record

    async def shaped(kb: Any, record: dict) -> dict:
        return await run_blocking(shaped_now, kb, record)

    @router.get("", response_model=list[out], summary=f"List {plural}")
    async def list_all(kb: Any = Depends(get_kb)) -> list[dict]:
        return [await shaped(kb, r) for r in await run_blocking(crud.list_, kb, kind)]

    @router.get("/{id}", response_model=out, summary=f"Get one {kind}")
    async def get_one(id: str = Path(), kb: Any = Depends(get_kb)) -> dict:
        if not await _exists(kb, kind, id):
            raise _not_found(kind, id)
        return await shaped(kb, await run_blocking(crud.get, kb, kind, id))

    @router.post("", response_model=out, status_code=201, dependencies=write,
                 summary=f"Create a {kind}")
    async def create_one(body: create, response: Response,  # type: ignore[valid-type]
                         kb: Any = Depends(get_kb)) -> dict:
        data = body.model_dump(exclude_none=True)

        def write() -> dict:
            with kb.transaction():
                if _exists_now(kb, kind, data["id"]):
                    raise ApiError(409, f"A {kind} {data['id']!r} already exists.",
                                   errors=[{"loc": ["body", "id"], "msg": "already exists"}],
                                   kind="conflict")
                if crud.name_taken(kb, kind, data["id"]):
                    raise ApiError(409, f"{data['id']!r} is already the name of something else "
                                   f"in the knowledge base (not a {kind}).", kind="conflict",
                                   errors=[{"loc": ["body", "id"], "msg": "name already used"}])
                return shaped_now(kb, crud.create(kb, kind, data))
        try:
            record = await run_blocking(write)
        except KnowledgeError as exc:
            raise knowledge_422(exc, fields) from None
        response.headers["Location"] = f"/{plural}/{data['id']}"
        return record

    @router.patch("/{id}", response_model=out, dependencies=write,
                  summary=f"Change fields of a {kind}")
    async def update_one(body: update, id: str = Path(),  # type: ignore[valid-type]
                         kb: Any = Depends(get_kb)) -> dict:
        changes = body.model_dump(exclude_unset=True)

        def write() -> dict:
            with kb.transaction():
                if not _exists_now(kb, kind, id):
                    raise _not_found(kind, id)
                return shaped_now(kb, crud.update(kb, kind, id, changes))
        try:
            return await run_blocking(write)
        except KnowledgeError as exc:
            raise knowledge_422(exc, fields) from None

    @router.delete("/{id}", status_code=204, dependencies=write, summary=f"Delete a {kind}")
    async def delete_one(request: Request, id: str = Path(),
                         kb: Any = Depends(get_kb)) -> Response:
        runner = getattr(request.app.state, "executions", None)

        def write() -> None:
            with kb.transaction():
                if not _exists_now(kb, kind, id):
                    raise _not_found(kind, id)
                if kind == "surface" and crud.exists(kb, "device", id):
                    # The fridge and the cabinet are places things are put in, and devices:
                    # deleting the place deleted the device with its capabilities.
                    raise ApiError(409, f"The surface {id!r} is a device too; delete it as a "
                                   f"device (DELETE /devices/{id}).", kind="conflict",
                                   errors=[{"loc": ["path", "id"],
                                            "msg": f"a device: delete it at /devices/{id}"}])
                if users := crud.users(kb, kind, id):
                    raise ApiError(409, f"The {kind} {id!r} is in use (by {', '.join(users)}); "
                                   "delete or change those first.", kind="conflict",
                                   errors=[{"loc": ["path", "id"], "msg": "in use"}])
                crud.delete(kb, kind, id)
        # Under the admission lock: a request admitted between the check and the delete
        # would begin an execution that loses the record half-way.
        async with runner.admission if runner is not None else nullcontext():
            if runner is not None and (execution := runner.needing(kind, id)):
                # Deleting it under a running execution failed that execution half-way.
                raise ApiError(409, f"The {kind} {id!r} is needed by running execution "
                               f"{execution}; cancel it or wait for its end.", kind="conflict",
                               errors=[{"loc": ["path", "id"],
                                        "msg": f"in use by execution {execution}"}])
            await run_blocking(write)
        return Response(status_code=204)

    return router


def _with_ancestors(kb: Any, record: dict) -> dict:
    return {**record, "ancestors": queries.capability_ancestors(kb, record["id"])}


capability_actors = APIRouter(tags=["capabilities"])


@capability_actors.get("/capabilities/{id}/actors", response_model=list[str],
                       summary="Actors able to perform a capability (or a sub-capability)")
async def actors_with_capability(
    id: str = Path(),
    available_only: bool = Query(True, description="Only actors available now."),
    environment: str | None = Query(None, description="Only members of this environment."),
    kb: Any = Depends(get_kb),
) -> list[str]:
    if not await _exists(kb, "capability", id):
        raise _not_found("capability", id)
    try:
        return await run_blocking(queries.actors_with_capability, kb, id,
                                  available_only=available_only, environment=environment)
    except KnowledgeError as exc:
        raise ApiError(422, str(exc), errors=[{"loc": ["query", "environment"],
                       "msg": str(exc)}], kind="validation") from None


ROUTERS = (
    resource_router("actor", "actors", s.ActorCreate, s.ActorUpdate, s.Actor),
    resource_router("capability", "capabilities", s.CapabilityCreate, s.CapabilityUpdate,
                    s.Capability, extra=_with_ancestors),
    capability_actors,
    resource_router("object", "objects", s.ObjectCreate, s.ObjectUpdate, s.Object),
    resource_router("surface", "surfaces", s.SurfaceCreate, s.SurfaceUpdate, s.Surface),
    resource_router("device", "devices", s.DeviceCreate, s.DeviceUpdate, s.Device),
    resource_router("skill", "skills", s.SkillCreate, s.SkillUpdate, s.Skill),
    resource_router("recipe", "recipes", s.RecipeCreate, s.RecipeUpdate, s.Recipe),
)
