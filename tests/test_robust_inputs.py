"""Bad input to each write endpoint, by hand: wrong types, unknown ids, unknown capabilities and
classes, huge bodies, wrong content types, invalid JSON and UTF-8, ``?at=`` garbage, negative
numbers. Each gets a 4xx problem+json whose ``errors[].loc`` names the field, and the knowledge
base is unchanged afterwards (same triple count, same state)."""
from __future__ import annotations

import pytest

from server.app import create_app
from test_server_support import (AUTH, _client, anyio_backend, make_settings,  # noqa: F401
                                 seeded_settings, seeded_template)

SERVICE = "unpack_groceries_service"
JSON = {**AUTH, "Content-Type": "application/json"}
LIMIT = 64 * 1024

# (method, path, request keyword arguments, status, a loc that one error's loc starts with;
# None: any non-empty loc)
CASES = [
    ("POST", "/actors", {"json": {"id": "a1", "payload": "heavy"}}, 422, ["body", "payload"]),
    ("POST", "/actors", {"json": {"id": "a1", "payload": -1}}, 422, ["body", "payload"]),
    ("POST", "/actors", {"json": {"id": "a1", "has_door": 0}}, 422, ["body", "has_door"]),
    ("POST", "/actors", {"json": {"id": "a1", "base": [0, 0]}}, 422, ["body", "base"]),
    ("POST", "/actors", {"json": {"id": "1a"}}, 422, ["body", "id"]),
    ("POST", "/actors", {"json": {"id": "a1", "wings": 2}}, 422, ["body", "wings"]),
    ("POST", "/actors", {"json": {"id": "a1", "capabilities": ["Teleportation"]}}, 422,
     ["body", "capabilities"]),
    ("POST", "/actors", {"json": {"id": "a1", "reaches": ["Nowhere"]}}, 422,
     ["body", "reaches"]),
    ("POST", "/objects", {"json": {"id": "o1", "type": "Food"}}, 422, ["body", "type"]),
    ("POST", "/objects", {"json": {"id": "o1", "mass": -0.5}}, 422, ["body", "mass"]),
    ("POST", "/objects", {"json": ["o1"]}, 422, ["body"]),
    ("POST", "/capabilities", {"json": {"id": "Levitation", "parents": ["Magic"]}}, 422,
     ["body", "parents"]),
    ("POST", "/recipes", {"json": {"id": "r1", "tasks": [{"id": "t1"}]}}, 422, ["body", "tasks"]),
    # A name already used by another kind (found by schemathesis' stateful phase: the new
    # "device" merged into the object, answering 201 with type Item).
    ("POST", "/devices", {"json": {"id": "box"}}, 409, ["body", "id"]),
    ("POST", "/actors", {"json": {"id": "table"}}, 409, ["body", "id"]),
    ("POST", "/objects", {"json": {"id": "M1"}}, 409, ["body", "id"]),
    ("PATCH", "/actors/Nobody", {"json": {"label": "x"}}, 404, ["path", "id"]),
    ("PATCH", "/actors/Nobody!", {"json": {"label": "x"}}, 404, ["path", "id"]),
    ("DELETE", "/objects/Nothing", {}, 404, ["path", "id"]),
    ("POST", "/state/events", {"json": {"entity": "Ghost", "kind": "availability",
                                        "value": False}}, 422, ["body", "entity"]),
    ("POST", "/state/events", {"json": {"entity": "x", "kind": "mood", "value": "sad"}}, 422,
     ["body", "kind"]),
    ("POST", "/state/events", {"json": {"entity": "x", "kind": "availability", "value": 0}},
     422, ["body", "value"]),
    ("POST", "/state/events", {"json": {"entity": "x", "kind": "availability", "value": True,
                                        "at": "yesterday"}}, 422, ["body", "at"]),
    ("POST", "/state/events", {"json": {"entity": "x", "kind": "availability", "value": True,
                                        "at": -5}}, 422, ["body", "at"]),
    ("GET", "/state", {"params": {"at": "garbage"}}, 422, ["query", "at"]),
    ("GET", "/state", {"params": {"at": "-1"}}, 422, ["query", "at"]),
    ("POST", "/services/NoSuchService/requests", {"json": {}}, 404, ["path", "id"]),
    ("POST", "/services/0/requests", {"json": {}}, 404, ["path", "id"]),
    ("POST", f"/services/{SERVICE}/requests", {"json": {"method": "guess"}}, 422,
     ["body", "method"]),
    ("POST", f"/services/{SERVICE}/requests", {"json": {"environment": 3}}, 422,
     ["body", "environment"]),
    ("POST", "/services/proposals/nope/accept", {}, 404, ["path", "id"]),
    ("POST", "/executions/nope/cancel", {}, 404, ["path", "id"]),
    ("POST", "/plans", {"json": {"robots": "many"}}, 422, None),
    ("POST", "/sparql", {"content": b"INSERT DATA { <a> <b> ", "headers": {
        **AUTH, "Content-Type": "application/sparql-update"}}, 400, None),
    # NaN and Infinity (Python's json reads them): stored, they made every later GET of the
    # record a 500 (SQLite keeps NaN as NULL); ge=0 let Infinity through, stored as nothing.
    ("POST", "/surfaces", {"content": b'{"id": "s1", "position": [NaN, 0, 0]}',
                           "headers": JSON}, 422, ["body", "position", 0]),
    ("PATCH", "/actors/M1", {"content": b'{"base": [0, Infinity, 0]}', "headers": JSON}, 422,
     ["body", "base", 1]),
    ("PATCH", "/objects/sugar", {"content": b'{"mass": Infinity}', "headers": JSON}, 422,
     ["body", "mass"]),
    ("POST", "/actors", {"content": b'{"id": "a1", "payload": -Infinity}', "headers": JSON}, 422,
     ["body", "payload"]),
    # A capability in use (the root of the hierarchy, one actors have): deleting it orphaned
    # its subclasses and users, and the offers answered 422 from then on.
    ("DELETE", "/capabilities/Capability", {}, 409, ["path", "id"]),
    ("DELETE", "/capabilities/Transport", {}, 409, ["path", "id"]),
    # A capability made its own parent: answered 422 after writing it, so it had already left
    # the hierarchy (gone from /capabilities, its actors' offers broken).
    ("PATCH", "/capabilities/Transport", {"json": {"parents": ["Transport"]}}, 422,
     ["body", "parents"]),
    ("PATCH", "/capabilities/Manipulation", {"json": {"parents": ["Transport"]}}, 422,
     ["body", "parents"]),
    # The body itself is wrong.
    ("POST", "/actors", {"content": b'{"id": "a1",', "headers": JSON}, 400, ["body"]),
    ("POST", "/actors", {"content": b'{"id": "a\xff1"}', "headers": JSON}, 400, ["body"]),
    ("POST", "/actors", {"content": b'{"id": "a1"}', "headers": {
        **AUTH, "Content-Type": "text/plain"}}, 415, ["header", "Content-Type"]),
    ("POST", "/state/events", {"content": b"entity=x", "headers": {
        **AUTH, "Content-Type": "application/x-www-form-urlencoded"}}, 415,
     ["header", "Content-Type"]),
    ("POST", "/actors", {"content": b'{"id": "a1", "label": "' + b"x" * LIMIT + b'"}',
                         "headers": JSON}, 413, ["body"]),
]


@pytest.fixture
async def client(seeded_settings):
    app = create_app(seeded_settings.model_copy(update={"max_body_bytes": LIMIT}))
    async for c in _client(app):
        c.app = app
        yield c


def snapshot(app) -> tuple[int, dict]:
    from ontology import state as kb_state

    st = kb_state.state(app.state.kb)
    return app.state.kb.count(), {k: v for k, v in st.items() if k != "time"}


@pytest.mark.anyio
async def test_bad_input_gets_a_located_4xx_and_changes_nothing(client):
    before = snapshot(client.app)
    wrong = []
    for method, path, kwargs, status, loc in CASES:
        kwargs = {"headers": AUTH, **kwargs}
        r = await client.request(method, path, **kwargs)
        body = r.json() if r.headers.get("content-type", "").startswith(
            "application/problem+json") else None
        locs = [e["loc"] for e in body["errors"]] if body else []
        named = any(got[:len(loc)] == loc for got in locs) if loc else bool(locs)
        if (r.status_code != status or body is None or body["status"] != status
                or not body["detail"] or not named):
            wrong.append(f"{method} {path} {kwargs.get('json', kwargs.get('content', ''))!r:.80}"
                         f" -> {r.status_code} {r.text[:300]}")
    assert not wrong, "\n".join(wrong)
    assert snapshot(client.app) == before
