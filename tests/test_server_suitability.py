"""``/suitability``: Φ maps (paper Eq. 1) over HTTP, built lazily and once, kept on disk.

One app per module over one data directory, so the kitchen's map set for pasta at 5 cm is
built once (~15 s cold); reach maps go to a per-session ``CASSIA_CACHE_DIR``."""
from __future__ import annotations

import io
import os

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.suitability_cache import (LAYERS, MAX_IN_MEMORY, MapKey, MapSet, SuitabilityMaps,
                                      load, save)
from server.suitability_png import BOX, HEIGHT, WIDTH
from test_server_support import make_settings, open_unseeded

AGENTS = ["CAPDI", "M0", "M1", "M2"]  # kitchen-sim1's robots (planner/scenarios/kitchen.json)
WAIT = {"wait": 60}


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    """Reach maps in a per-session directory (shared with the web tests of the same run)."""
    path = tmp_path_factory.getbasetemp() / "suitability-reach-cache"
    old = os.environ.get("CASSIA_CACHE_DIR")
    os.environ["CASSIA_CACHE_DIR"] = str(path)
    yield path
    if old is None:
        os.environ.pop("CASSIA_CACHE_DIR", None)
    else:
        os.environ["CASSIA_CACHE_DIR"] = old


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("suitability")


def _app(data_dir, maps: SuitabilityMaps | None = None):
    app = create_app(make_settings(data_dir), open_kb=open_unseeded)
    if maps is not None:
        app.state.suitability = maps
    return app


@pytest.fixture(scope="module")
def app(cache_dir, data_dir):
    return _app(data_dir)


@pytest.fixture(scope="module")
def client(app):
    with TestClient(app) as c:
        yield c


@pytest.fixture(scope="module")
def built(client, app):
    """Start the pasta map set and record what the service answered while it built."""
    first = client.get("/suitability/M1")
    second = client.get("/suitability/M2/slice", params={"z": 0.8})
    ready = client.get("/suitability/M1", params=WAIT)
    return first, second, ready, app.state.suitability.builds_started


def test_first_requests_answer_202_with_progress_and_build_once(built):
    first, second, ready, builds = built
    for r in (first, second):
        assert r.status_code == 202
        assert r.headers["retry-after"] == "2"
        body = r.json()
        assert body["status"] == "building" and body["object"] == "pasta"
        assert body["stages"] == 3 and 0 <= body["stages_done"] < 3
    assert ready.status_code == 200
    assert builds == 1  # the second request joined the first one's build


def test_index_lists_agents_objects_grid_and_built_maps(client, built):
    body = client.get("/suitability").json()
    assert body["scenario"] == "kitchen-sim1"
    assert body["agents"] == AGENTS
    assert "pasta" in body["objects"] and "sugar" in body["objects"]
    assert body["grid"]["shape"] == [64, 48, 36]  # 3.2 x 2.4 x 1.8 m at 5 cm
    assert body["resolutions"] == {"min": 0.02, "max": 0.05, "default": 0.05}
    assert {"object": "pasta", "resolution": 0.05, "status": "ready"} in body["maps"]
    finer = client.get("/suitability", params={"resolution": 0.04}).json()["grid"]
    assert finer["shape"] == [80, 60, 45] and finer["resolution"] == 0.04


def test_summary_agrees_with_the_slices(client, built):
    """Reachable voxels = non-null values over every slice; max Φ is found at ``argmax``."""
    summary = client.get("/suitability/M1").json()
    grid = client.get("/suitability").json()["grid"]
    zs = grid["lower"][2] + (np.arange(grid["shape"][2]) + 0.5) * grid["resolution"]
    count, best = 0, 0.0
    for z in zs:
        phi = client.get("/suitability/M1/slice", params={"z": z, "format": "json"}).json()["phi"]
        values = [v for row in phi for v in row if v is not None]
        count += len(values)
        best = max([best, *values])
    assert summary["reachable_voxels"] == count > 0
    assert summary["max_phi"] == pytest.approx(best, abs=1e-4)
    x, y, z = summary["argmax"]
    at = client.get("/suitability/point", params={"x": x, "y": y, "z": z}).json()
    assert at["agents"]["M1"]["phi"] == pytest.approx(summary["max_phi"])
    assert 0 < summary["means"]["phi"] <= summary["max_phi"] <= 1


def test_point_gives_every_agent_and_phi_is_the_mean_of_p1_to_p6(client, built):
    body = client.get("/suitability/point", params={"x": 0.3, "y": 0.2, "z": 0.8}).json()
    assert set(body["agents"]) == set(AGENTS)
    assert body["voxel"] == pytest.approx([0.325, 0.175, 0.825])
    reached = [a for a, v in body["agents"].items() if v["reached"]]
    assert reached and len(reached) < len(AGENTS)  # some agents reach the table's middle
    for values in body["agents"].values():
        mean = sum(values[f"p{i}"] for i in range(1, 7)) / 6  # Eq. 1
        assert values["phi"] == pytest.approx(mean if values["reached"] else 0.0)


def test_slice_png_draws_the_map_in_the_advertised_box(client, built):
    from matplotlib.image import imread

    plot = client.get("/suitability").json()["plot"]
    assert plot == {"width": WIDTH, "height": HEIGHT, "box": list(BOX)}
    summary = client.get("/suitability/M1").json()
    x, y, z = summary["argmax"]
    r = client.get("/suitability/M1/slice", params={"z": z})
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    img = imread(io.BytesIO(r.content), format="png")
    assert img.shape[:2] == (HEIGHT, WIDTH)
    grid = client.get("/suitability").json()["grid"]
    left, top, right, bottom = BOX

    def pixel(px: float, py: float) -> np.ndarray:
        u = left + (px - grid["lower"][0]) / (grid["upper"][0] - grid["lower"][0]) * (right - left)
        v = bottom - (py - grid["lower"][1]) / (grid["upper"][1] - grid["lower"][1]) * (
            bottom - top)
        return img[int(v), int(u), :3]

    best = pixel(x, y)  # the best voxel: a coloured (viridis, not grey) pixel
    assert np.ptp(best) > 0.2
    assert np.allclose(pixel(1.5, -1.1), 1.0)  # a far corner M1 cannot reach: white
    other = client.get("/suitability/M1/slice", params={"z": 0.3})
    assert other.status_code == 200 and other.content != r.content


@pytest.mark.parametrize("path, params, loc", [
    ("/suitability/R2D2", {}, ["path", "agent"]),
    ("/suitability/M1", {"object": "anvil"}, ["query", "object"]),
    ("/suitability/M1", {"resolution": 0.1}, ["query", "resolution"]),
    ("/suitability/M1/slice", {"z": 1.9}, ["query", "z"]),
    ("/suitability/M1/slice", {"z": -0.01}, ["query", "z"]),
    ("/suitability/M1/slice", {"z": 0.8, "resolution": 0.01}, ["query", "resolution"]),
    ("/suitability/M1/slice", {"z": 0.8, "format": "gif"}, ["query", "format"]),
    ("/suitability/point", {"x": 2.0, "y": 0, "z": 0.8}, ["query", "x"]),
    ("/suitability/point", {"x": 0, "y": 0, "z": 0.8, "object": "anvil"}, ["query", "object"]),
])
def test_bad_parameters_are_422_naming_the_field_and_start_no_build(client, built, path, params,
                                                                    loc):
    maps = client.app.state.suitability
    before = maps.builds_started
    r = client.get(path, params={**params, "wait": 0})
    assert r.status_code == 422
    assert r.headers["content-type"] == "application/problem+json"
    assert loc in [e["loc"] for e in r.json()["errors"]]
    assert maps.builds_started == before and not maps.builds


def _maps_dir(data_dir):
    return make_settings(data_dir).data_dir / "suitability"


def _no_build(key, on_stage):
    raise RuntimeError("this test must not build")


def test_a_new_app_reads_the_stored_maps_without_building(app, data_dir, built, tmp_path):
    ready = built[2].json()
    # The same code version as the first app's (the hash covers files others may be editing).
    maps = SuitabilityMaps(_maps_dir(data_dir), build=_no_build,
                           version=app.state.suitability.version)
    assert MapKey("kitchen-sim1", "pasta", 0.05) in maps.on_disk()
    # another data directory (the first app's service holds its own): the maps are the same
    with TestClient(_app(tmp_path, maps)) as c:
        assert {"object": "pasta", "resolution": 0.05, "status": "stored"} in \
            c.get("/suitability").json()["maps"]
        r = c.get("/suitability/M1")  # no wait asked: a stored set is read, not 202
        assert r.status_code == 200 and r.json() == ready
    assert maps.builds_started == 0


def test_another_code_version_is_not_served_and_a_failed_build_is_500_then_retried(data_dir,
                                                                                   built,
                                                                                   tmp_path):
    maps = SuitabilityMaps(_maps_dir(data_dir), build=_no_build, version="other")
    assert maps.on_disk() == []
    with TestClient(_app(tmp_path, maps), raise_server_exceptions=False) as c:
        for expected_builds in (1, 2):  # the failure is not cached: the next request rebuilds
            r = c.get("/suitability/M1", params=WAIT)
            assert r.status_code == 500
            assert r.headers["content-type"] == "application/problem+json"
            assert maps.builds_started == expected_builds
    assert not list(_maps_dir(data_dir).glob("*-other.npz"))


def _tiny(key: MapKey, on_stage=lambda i: None) -> MapSet:
    """A 2x2x2 map set (for the cache's own bookkeeping; the kitchen's is tested above)."""
    on_stage(2)
    rng = np.random.default_rng(len(key.object))
    layer = {name: rng.random((2, 2, 2)).astype(np.float32) for name in LAYERS if name != "reached"}
    layer["reached"] = layer["phi"] > 0.5
    return MapSet(key, (0.0, 0.0, 0.0), key.resolution, (2, 2, 2), (0.1, 0.1, 0.1),
                  np.zeros((2, 2, 2), bool), {"A": layer})


def test_save_load_round_trip_and_stale_versions_are_dropped(tmp_path):
    key = MapKey("kitchen-sim1", "pasta", 0.05)
    maps = _tiny(key)
    save(tmp_path / key.filename("v1"), maps)
    save(tmp_path / key.filename("v2"), maps)
    assert [p.name for p in tmp_path.iterdir()] == [key.filename("v2")]
    back = load(tmp_path / key.filename("v2"), key)
    assert back.shape == maps.shape and back.origin == maps.origin
    for name in LAYERS:
        assert np.array_equal(back.layers["A"][name], maps.layers["A"][name])


def test_memory_keeps_the_newest_sets_and_reloads_evicted_ones_from_disk(tmp_path):
    import asyncio

    maps = SuitabilityMaps(tmp_path, build=_tiny, version="v")
    keys = [MapKey("kitchen-sim1", f"item{i}", 0.05) for i in range(MAX_IN_MEMORY + 1)]

    async def run() -> MapSet:
        for key in keys:
            assert isinstance(await maps.get(key, wait_s=10), MapSet)
        assert list(maps.ready) == keys[1:]  # the oldest left memory
        return await maps.get(keys[0])  # stored: read back without a build

    again = asyncio.run(run())
    assert maps.builds_started == len(keys)
    assert np.array_equal(again.layers["A"]["phi"], _tiny(keys[0]).layers["A"]["phi"])
    assert sorted(maps.on_disk(), key=str) == sorted(keys, key=str)
