"""A DELETE and a service request at the same moment: the request is planned either with the
record or without it, never with a robot deleted under its new execution."""
from __future__ import annotations

import anyio
import pytest

from server.app import create_app
from server.routers import resources
from test_server_support import (AUTH, _client, anyio_backend, seeded_settings,  # noqa: F401
                                 seeded_template)

pytestmark = pytest.mark.anyio
SERVICE = "unpack_groceries_service"


async def test_a_request_is_not_admitted_between_a_delete_check_and_the_delete(
        seeded_settings, monkeypatch):
    """The delete of M2 pauses after its in-use check (as a slow machine may): a request
    arriving then used to be planned with M2 and begin, and M2 was deleted under it (its
    tasks then failed). Now the request waits for the delete and plans without M2."""
    entered, gate = anyio.Event(), anyio.Event()
    original = resources.run_blocking

    async def paused(fn, *args):
        if getattr(fn, "__name__", "") == "write" and not gate.is_set():
            entered.set()
            await gate.wait()
        return await original(fn, *args)

    monkeypatch.setattr(resources, "run_blocking", paused)
    settings = seeded_settings.model_copy(update={"execution_time_scale": 1})
    async for client in _client(create_app(settings)):
        results: dict[str, object] = {}

        async def delete() -> None:
            results["delete"] = await client.delete("/actors/M2", headers=AUTH)

        async def request() -> None:
            results["request"] = await client.post(f"/services/{SERVICE}/requests",
                                                   headers=AUTH, json={})

        async with anyio.create_task_group() as tg:
            tg.start_soon(delete)
            with anyio.fail_after(60):
                await entered.wait()
            tg.start_soon(request)
            # Time for the request to be planned and admitted if nothing holds it back.
            with anyio.move_on_after(3):
                while "request" not in results:
                    await anyio.sleep(0.05)
            gate.set()
        assert results["delete"].status_code == 204, results["delete"].text
        r = results["request"]
        if r.status_code == 201:  # planned after the delete: without M2
            robots = {a["robot"] for a in r.json()["schedule"]["assignments"]}
            assert "M2" not in robots, robots
            await client.post(f"/executions/{r.json()['execution']}/cancel", headers=AUTH)
        else:  # only M2 reaches the right cupboard: refused, naming why
            assert r.status_code in (409, 422), r.text
            assert r.json()["errors"], r.text


async def test_a_device_that_is_also_a_place_is_not_deleted_as_a_surface(seeded_settings):
    """The fridge and the cabinet are containers (places) and devices. DELETE
    /surfaces/cabinet deleted the device with its capabilities and door; it is 409 pointing
    at /devices, and the device is still there."""
    async for client in _client(create_app(seeded_settings)):
        listed = {s["id"] for s in (await client.get("/surfaces")).json()}
        assert {"fridge", "cabinet"} <= listed  # both are places things are put in
        before = (await client.get("/devices/cabinet")).json()
        r = await client.delete("/surfaces/cabinet", headers=AUTH)
        assert r.status_code == 409, r.text
        assert r.json()["errors"] == [{"loc": ["path", "id"],
                                       "msg": "a device: delete it at /devices/cabinet"}]
        assert (await client.get("/devices/cabinet")).json() == before
        # a plain surface nobody uses can go
        r = await client.post("/surfaces", headers=AUTH, json={"id": "spare_shelf",
                                                                "label": "spare shelf"})
        assert r.status_code == 201, r.text
        assert (await client.delete("/surfaces/spare_shelf", headers=AUTH)).status_code == 204
