"""Φ maps (paper Eq. 1, Tables 1 and 2) for an object a user adds through ``POST /objects``:
p1 (load margin), p4 (grasp capacity) and p6 (wrist torque) from the knowledge base's mass and
width; the map set's key holds those facts, so a changed mass gives new maps, never the old
ones; an object lacking a fact is a 422 naming it, with nothing built or written.

One app per module over an unseeded knowledge base (the cup is added by REST), two real map
sets at 5 cm (~15 s each); reach maps in a per-session ``CASSIA_CACHE_DIR``."""
from __future__ import annotations

import asyncio

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.suitability_cache import (LAYERS, BuildFailed, MapKey, MapSet, SuitabilityMaps,
                                      load)
from simulator.robot_models import kitchen_mounts
from test_server_suitability import cache_dir  # noqa: F401  (reach maps per session)
from test_server_support import AUTH, make_settings, open_unseeded

CUP = {"id": "cup", "label": "cup", "mass": 0.3, "width": 0.08, "depth": 0.08, "height": 0.1}
HEAVY = 0.9  # kg: the same cup filled
WAIT = {"wait": 60}
ATTEMPTS = 5  # of WAIT each
ARMS = ("M0", "M1", "M2")  # fixed arms: the same configuration per voxel whatever the mass


@pytest.fixture(scope="module")
def client(cache_dir, tmp_path_factory):  # noqa: F811
    app = create_app(make_settings(tmp_path_factory.mktemp("user-objects")), open_kb=open_unseeded)
    with TestClient(app) as c:
        assert c.post("/objects", json=CUP, headers=AUTH).status_code == 201
        yield c


def _maps(client) -> SuitabilityMaps:
    return client.app.state.suitability  # made by the first /suitability request


def _models() -> dict:
    return {m.agent: m.model for m in kitchen_mounts("kitchen-sim1")}


def _get(client, path: str, **params) -> dict:
    """A 200 answer, waiting (bounded) while the set builds: ~15 s, more on a busy machine."""
    for _ in range(ATTEMPTS):
        r = client.get(path, params={"object": "cup", **WAIT, **params})
        if r.status_code != 202:
            break
    assert r.status_code == 200, r.text
    return r.json()


def _point(client, xyz) -> dict:
    return _get(client, "/suitability/point", x=xyz[0], y=xyz[1], z=xyz[2])


@pytest.fixture(scope="module")
def light(client):
    """The cup's map (0.3 kg): M1's summary and the values at its best voxel and at a voxel
    of every fixed arm's."""
    summary = _get(client, "/suitability/M1")
    voxels = [tuple(client.get(f"/suitability/{a}", params={"object": "cup"}).json()["argmax"])
              for a in ARMS]
    return summary, {v: _point(client, v) for v in voxels}


@pytest.fixture(scope="module")
def heavy(client, light):
    """The same voxels after the cup's mass is changed to HEAVY through the API."""
    r = client.patch("/objects/cup", json={"mass": HEAVY}, headers=AUTH)
    assert r.status_code == 200 and r.json()["mass"] == HEAVY
    builds = _maps(client).builds_started
    values = {v: _point(client, v) for v in light[1]}
    return values, _maps(client).builds_started - builds


def test_an_added_cup_gets_a_map_listed_in_the_index(client, light):
    summary, _ = light
    assert summary["object"] == "cup" and summary["reachable_voxels"] > 0
    assert 0 < summary["means"]["phi"] <= summary["max_phi"] <= 1
    index = client.get("/suitability").json()
    assert "cup" in index["objects"] and "pasta" in index["objects"]
    assert {"object": "cup", "resolution": 0.05, "status": "ready"} in index["maps"]
    png = client.get("/suitability/M1/slice", params={"z": summary["argmax"][2], "object": "cup"})
    assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"


def test_p1_and_p4_are_table_1_of_the_cups_mass_and_width(light):
    models = _models()
    seen = set()
    for values in light[1].values():
        for agent, v in values["agents"].items():
            if not v["reached"]:
                assert v["phi"] == 0.0
                continue
            seen.add(agent)
            payload, opening = models[agent].payload, models[agent].gripper_opening
            # Table 1: p1 = (P_max - P_r) / P_max; p4 = (h_max - h_r) / h_max (see params.py)
            assert v["p1"] == pytest.approx((payload - CUP["mass"]) / payload, rel=1e-6)
            assert v["p4"] == pytest.approx((opening - CUP["width"]) / opening, rel=1e-6)
            assert v["phi"] == pytest.approx(sum(v[f"p{i}"] for i in range(1, 7)) / 6, abs=1e-6)
    assert set(ARMS) <= seen


def test_a_changed_mass_gives_new_maps_heavier_lower_p1_and_p6(light, heavy):
    models = _models()
    after, builds = heavy
    assert builds == 1  # the old set was not served: the new facts made a new one
    compared = 0
    for voxel, before in light[1].items():
        for agent in ARMS:
            old, new = before["agents"][agent], after[voxel]["agents"][agent]
            assert new["reached"] == old["reached"]
            if not old["reached"]:
                continue
            payload = models[agent].payload
            assert new["p1"] == pytest.approx((payload - HEAVY) / payload, rel=1e-6)
            assert new["p1"] < old["p1"]
            assert new["p4"] == pytest.approx(old["p4"])  # the width did not change
            # Table 2's p6 = 1 - Γ_r/Γ_max, Γ_r the wrist's gravity torque: m·g through the
            # same configuration, so the torque grows with the mass exactly
            if old["p6"] < 0.99 and new["p6"] > 0:  # float32 maps: 1 - p6 not too small
                assert (1 - new["p6"]) / (1 - old["p6"]) == pytest.approx(HEAVY / CUP["mass"],
                                                                          rel=1e-4)
                compared += 1
    assert compared >= len(ARMS)


def test_the_old_facts_set_is_gone_from_memory_and_disk(client, heavy):
    maps = _maps(client)
    cup = [k for k in maps.ready if k.object == "cup"]
    assert cup == [MapKey("kitchen-sim1", "cup", 0.05, mass=HEAVY, width=CUP["width"])]
    stored = [k for k in maps.on_disk() if k.object == "cup"]
    assert stored == cup
    # A new service over the same directory serves the stored set for these facts only.
    fresh = SuitabilityMaps(maps.directory, build=_no_build, version=maps.version)

    async def ask() -> None:
        assert isinstance(await fresh.get(cup[0], wait_s=30), MapSet)
        with pytest.raises(BuildFailed, match="must not build"):
            await fresh.get(MapKey("kitchen-sim1", "cup", 0.05, mass=CUP["mass"],
                                   width=CUP["width"]), wait_s=60)

    asyncio.run(ask())


@pytest.mark.parametrize("missing", ["mass", "width"])
def test_an_object_without_a_fact_is_422_naming_it_and_builds_nothing(client, light, missing):
    name = f"bowl_{missing}"
    body = {**CUP, "id": name}
    del body[missing]
    assert client.post("/objects", json=body, headers=AUTH).status_code == 201
    maps = _maps(client)
    before, files = maps.builds_started, sorted(maps.directory.iterdir())
    for path, params in (("/suitability/M1", {}), ("/suitability/M1/slice", {"z": 0.8}),
                         ("/suitability/point", {"x": 0.3, "y": 0.2, "z": 0.8})):
        r = client.get(path, params={"object": name, **params, **WAIT})
        assert r.status_code == 422, r.text
        assert r.headers["content-type"] == "application/problem+json"
        problem = r.json()
        assert f"{name!r} has no {missing} in the knowledge base" in problem["detail"]
        assert [e["loc"] for e in problem["errors"]] == [["query", "object"]]
    assert maps.builds_started == before and not maps.builds
    assert sorted(maps.directory.iterdir()) == files  # nothing written
    assert name not in client.get("/suitability").json()["objects"]


def test_an_object_nobody_knows_is_422_naming_the_object(client):
    r = client.get("/suitability/M1", params={"object": "vase"})
    assert r.status_code == 422
    assert "'vase'" in r.json()["detail"] and "knowledge base" in r.json()["detail"]
    assert [e["loc"] for e in r.json()["errors"]] == [["query", "object"]]


def _no_build(key, on_stage):
    raise RuntimeError("this test must not build")


def _tiny(key: MapKey, on_stage=lambda i: None) -> MapSet:
    """A 2x2x2 set whose values follow the key's mass (the cache's bookkeeping only)."""
    value = np.float32(0.0 if key.mass is None else key.mass)
    layer = {name: np.full((2, 2, 2), value, np.float32) for name in LAYERS if name != "reached"}
    layer["reached"] = np.ones((2, 2, 2), bool)
    return MapSet(key, (0.0, 0.0, 0.0), key.resolution, (2, 2, 2), (0.1, 0.1, 0.1),
                  np.zeros((2, 2, 2), bool), {"A": layer})


def test_keys_with_other_facts_are_other_sets_and_one_file_per_object_stays(tmp_path):
    maps = SuitabilityMaps(tmp_path, build=_tiny, version="v")
    light_key = MapKey("kitchen-sim1", "paper-cup.2", 0.05, mass=0.3, width=0.08)
    heavy_key = MapKey("kitchen-sim1", "paper-cup.2", 0.05, mass=0.9, width=0.08)
    wide_key = MapKey("kitchen-sim1", "paper-cup.2", 0.05, mass=0.9, width=0.12)

    async def run() -> list[float]:
        got = [await maps.get(k, wait_s=10) for k in (light_key, heavy_key, wide_key)]
        return [float(m.layers["A"]["p1"][0, 0, 0]) for m in got]

    assert asyncio.run(run()) == pytest.approx([0.3, 0.9, 0.9])
    assert maps.builds_started == 3  # each change of a fact was a build of its own
    assert list(maps.ready) == [wide_key] and maps.on_disk() == [wide_key]
    (path,) = tmp_path.iterdir()
    assert load(path, wide_key).key == wide_key
    with pytest.raises(ValueError, match="holds the set of"):
        load(path, heavy_key)  # a file is only ever read as the key it was saved under


@pytest.mark.parametrize("damage", ["truncated", "not a zip", "empty"])
def test_a_damaged_stored_set_is_rebuilt_not_a_500(tmp_path, damage):
    """A stored set cut short (the machine died before the disk had it all) used to raise
    zipfile.BadZipFile out of the build task: every request for it answered 500."""
    key = MapKey("kitchen-sim1", "cup", 0.05, mass=0.3, width=0.08)
    good = SuitabilityMaps(tmp_path / "good", build=_tiny, version="v")
    asyncio.run(good.get(key, wait_s=10))
    whole = good.path(key).read_bytes()
    maps = SuitabilityMaps(tmp_path / "damaged", build=_tiny, version="v")
    maps.path(key).parent.mkdir(parents=True, exist_ok=True)
    maps.path(key).write_bytes({"truncated": whole[: len(whole) // 2], "not a zip": b"x" * 64,
                                "empty": b""}[damage])
    got = asyncio.run(maps.get(key, wait_s=10))
    assert maps.builds_started == 1 and got.key == key
    assert float(got.layers["A"]["p1"][0, 0, 0]) == pytest.approx(0.3)
    assert load(maps.path(key), key).key == key  # and the file is whole again


def test_make_key_needs_both_facts_or_neither():
    with pytest.raises(ValueError, match="both mass and width"):
        MapKey("kitchen-sim1", "cup", 0.05, mass=0.3)


def test_the_code_version_covers_the_groceries_facts_and_the_furniture():
    """The groceries' masses and widths (p1, p4, p6) and the furniture of the static
    occupancy are in modules of their own since they left world.py: a change to them must
    change the code version, or the old maps are served."""
    from pathlib import Path

    from server import suitability_cache
    from simulator import furniture, objects, urdf, world

    sources = {Path(p).resolve() for p in suitability_cache._VERSION_SOURCES}
    for module in (objects, furniture, urdf):
        assert Path(module.__file__).resolve() in sources, module.__name__
    assert world.OBJECTS is objects.OBJECTS  # what the kitchen builds comes from there
