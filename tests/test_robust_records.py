"""Service requests and executions outlive the app (:mod:`server.records`): after a clean
restart on the same data directory, every past execution is listed with its status,
schedule, progress and events, and its request is found again; the store itself keeps each
record at its last put."""
from __future__ import annotations

import anyio
import pytest

from server.app import create_app
from server.records import RecordStore
from test_server_support import (AUTH, _client, anyio_backend, make_settings,  # noqa: F401
                                 seeded_settings, seeded_template)

SERVICE = "unpack_groceries_service"


def test_store_replaces_records_and_keeps_their_order(tmp_path):
    store = RecordStore(tmp_path / "r.sqlite3")
    store.put("execution", "b", {"n": 1})
    store.put("execution", "a", {"n": 2})
    store.put("request", "a", {"n": 3})
    store.put("execution", "b", {"n": 4})  # replaced in place, not appended
    store.close()
    again = RecordStore(tmp_path / "r.sqlite3")
    assert again.all("execution") == [{"n": 4}, {"n": 2}]
    assert again.all("request") == [{"n": 3}]
    again.close()


async def wait_until_ended(client, ident: str) -> dict:
    with anyio.fail_after(30):
        while True:
            view = (await client.get(f"/executions/{ident}")).json()
            if view["status"] != "running":
                return view
            await anyio.sleep(0.02)


@pytest.mark.anyio
async def test_a_restart_lists_past_requests_and_executions(seeded_settings):
    settings = seeded_settings.model_copy(update={"execution_time_scale": 3000})
    async for client in _client(create_app(settings)):
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        assert r.status_code == 201, r.text
        request = r.json()
        ended = await wait_until_ended(client, request["execution"])
        events = (await client.get(f"/executions/{request['execution']}/events")).text
    assert ended["status"] == "succeeded"

    async for client in _client(create_app(settings)):  # a new app: nothing in memory
        listed = (await client.get("/executions")).json()
        assert listed == [ended]
        # the same request; its status now tells how its execution ended
        assert (await client.get(f"/requests/{request['id']}")).json() == {
            **request, "status": "succeeded"}
        assert (await client.get(f"/executions/{request['execution']}/events")).text == events
        # A second request after the restart (new groceries came) joins the first one.
        for obj in ("sugar", "coffee", "tomato", "pasta", "milk", "juice"):
            await client.post("/state/events", headers=AUTH, json={
                "entity": obj, "kind": "location", "value": "box", "relation": "inside"})
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        await wait_until_ended(client, r.json()["execution"])
        assert [e["id"] for e in (await client.get("/executions")).json()] == [
            request["execution"], r.json()["execution"]]


@pytest.mark.anyio
async def test_a_request_kept_but_whose_execution_never_began_shows_interrupted(
        seeded_settings):
    from server.records import RECORDS_FILE

    settings = seeded_settings.model_copy(update={"execution_time_scale": 3000})
    async for client in _client(create_app(settings)):
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        request = r.json()
        await wait_until_ended(client, request["execution"])
    # As a kill -9 between keeping a request and beginning its execution leaves it (the
    # request is kept first): the request, and no execution of that id.
    store = RecordStore(settings.data_dir / RECORDS_FILE)
    store.put("request", "r2", {**request, "id": "r2", "execution": "never-began"})
    store.close()
    async for client in _client(create_app(settings)):
        assert (await client.get("/requests/r2")).json()["status"] == "interrupted"
        assert (await client.get(f"/requests/{request['id']}")).json()["status"] == "succeeded"
        assert [e["id"] for e in (await client.get("/executions")).json()] == [
            request["execution"]]


RULE = "groceries_on_table"


async def _status(client) -> str | None:
    found = {p["id"]: p for p in (await client.get("/services/proposals")).json()}
    return found[RULE]["status"] if RULE in found else None


async def _move_box(client, surface: str) -> None:
    r = await client.post("/state/events", headers=AUTH, json={
        "entity": "box", "kind": "location", "value": surface, "relation": "on"})
    assert r.status_code == 201, r.text


@pytest.mark.anyio
async def test_a_declined_offer_stays_declined_across_a_restart(seeded_settings):
    async for client in _client(create_app(seeded_settings)):
        assert await _status(client) == "proposed"
        r = await client.post(f"/services/proposals/{RULE}/decline", headers=AUTH)
        assert r.status_code == 200, r.text
    async for client in _client(create_app(seeded_settings)):
        assert await _status(client) == "declined"
        await _move_box(client, "left_cupboard_lower")  # the context ends: answer forgotten
        assert await _status(client) is None
        await _move_box(client, "table")
    async for client in _client(create_app(seeded_settings)):
        assert await _status(client) == "proposed"  # the forgetting was kept too


@pytest.mark.anyio
async def test_an_unreadable_records_file_is_set_aside_not_fatal(seeded_settings):
    from server.records import RECORDS_FILE

    path = seeded_settings.data_dir / RECORDS_FILE
    path.write_bytes(b"not a database " * 100)
    async for client in _client(create_app(seeded_settings)):
        assert (await client.get("/executions")).json() == []
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        assert r.status_code == 201, r.text
    assert (path.with_name(RECORDS_FILE + ".unreadable")).read_bytes().startswith(b"not a d")
    async for client in _client(create_app(seeded_settings)):  # the new store works
        assert [e["id"] for e in (await client.get("/executions")).json()] == [
            r.json()["execution"]]


@pytest.mark.anyio
async def test_cancel_right_after_the_request_stops_it_and_is_kept(seeded_settings):
    # Real time (scale 1): the kitchen schedule would run for minutes if not stopped.
    settings = seeded_settings.model_copy(update={"execution_time_scale": 1.0})
    async for client in _client(create_app(settings)):
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        ident = r.json()["execution"]
        c = await client.post(f"/executions/{ident}/cancel", headers=AUTH)
        assert c.status_code == 202, c.text
        ended = await wait_until_ended(client, ident)
        assert ended["status"] == "cancelled"
        states = {t["state"] for t in ended["tasks"].values()}
        assert "cancelled" in states and states <= {"cancelled", "aborted"}  # none finished
    async for client in _client(create_app(settings)):
        assert (await client.get(f"/executions/{ident}")).json() == ended


@pytest.mark.anyio
async def test_a_task_whose_end_was_kept_before_a_crash_comes_back_ended(seeded_settings):
    from server.records import RECORDS_FILE

    settings = seeded_settings.model_copy(update={"execution_time_scale": 3000})
    async for client in _client(create_app(settings)):
        r = await client.post(f"/services/{SERVICE}/requests", json={}, headers=AUTH)
        ended = await wait_until_ended(client, r.json()["execution"])
    assert ended["status"] == "succeeded"
    # As a kill -9 right after the last task's action (and its object's move) was written
    # to the knowledge base, before the execution record was saved, leaves the records:
    # that task still running, no task_finished for it, the execution not ended.
    store = RecordStore(settings.data_dir / RECORDS_FILE)
    doc = store.all("execution")[0]
    last = max(doc["tasks"], key=lambda t: doc["tasks"][t]["planned_finish"])
    doc["tasks"][last] = {k: v for k, v in doc["tasks"][last].items() if k != "finished"}
    doc["tasks"][last]["state"] = "running"
    doc["status"] = "running"
    doc["events"] = [e for e in doc["events"] if e["type"] != "execution_finished"
                     and not (e["type"] == "task_finished" and e["task"] == last)]
    store.put("execution", doc["id"], doc)
    # The same moment in an execution whose actions were never written: nothing kept.
    ghost = {**doc, "id": "ghost", "tasks": {t: {**p, "state": "running"}
                                              for t, p in doc["tasks"].items()}}
    store.put("execution", "ghost", ghost)
    store.close()

    async for client in _client(create_app(settings)):
        back = (await client.get(f"/executions/{doc['id']}")).json()
        assert back["status"] == "interrupted"
        # The knowledge base says the task ended: so does its record now.
        assert back["tasks"][last]["state"] == "succeeded"
        assert back["tasks"][last]["finished"] == ended["tasks"][last]["finished"]
        assert {p["state"] for p in back["tasks"].values()} == {"succeeded"}
        text = (await client.get(f"/executions/{doc['id']}/events")).text
        assert text.count("event: task_finished") == len(doc["tasks"])
        assert '"recovered": true' in text
        lost = (await client.get("/executions/ghost")).json()
        assert {p["state"] for p in lost["tasks"].values()} == {"interrupted"}
