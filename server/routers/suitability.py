"""``/suitability``: the agents' spatial suitability maps Φ (paper section 4.3, Eq. 1, Table 1)
for the service's kitchen scenario, per carried object and resolution.

The carried object is one of the kitchen's six groceries (their masses and sizes are the
simulator's, the ones its runs are calibrated on) or an object of the knowledge base with a
mass, width, depth and height (``POST /objects``): its mass (p1, p6) and width (p4) are read
from the knowledge base on every request and are part of the map set's key, so changing them
gives new maps. Such an object's trajectories start in the grocery box
(:data:`simulator.suitability.service.ARRIVAL`), as no task of the scenario carries it.

Maps are built on first use (:mod:`server.suitability_cache`). While a map set is building,
every route needing it answers ``202 Accepted`` with ``Retry-After`` and the build's progress
(:class:`~server.schemas.suitability.Building`); ``wait=S`` (at most 60 s) holds the request
until the set is ready or S seconds have passed. Parameters are checked before any build
starts: an unknown agent or object, an object the knowledge base lacks a fact of ("'cup' has no
mass in the knowledge base"), a point or height off the grid, or a resolution outside
0.02..0.05 m is a 422 problem naming the field.
"""
from __future__ import annotations

from typing import Any, Literal

import numpy as np
from fastapi import APIRouter, Depends, Query, Request, Response
from fastapi.responses import JSONResponse

from server.deps import get_kb, get_settings
from server.errors import ApiError
from server.knowledge import run_blocking
from server.schemas.suitability import (AgentSummary, Building, BuiltMap, Grid, PlotBox,
                                        PointSuitability, Resolutions, Slice, SuitabilityIndex)
from server.settings import Settings
from server.suitability_cache import (DEFAULT_OBJECT, DEFAULT_RESOLUTION, MAX_RESOLUTION,
                                      MIN_RESOLUTION, PARAMS, RETRY_AFTER_S, Build, MapKey,
                                      MapSet, SUITABILITY_DIR, SuitabilityMaps)
from server.suitability_png import BOX, HEIGHT, WIDTH, slice_png

router = APIRouter(prefix="/suitability", tags=["suitability"])

ObjectQ = Query(DEFAULT_OBJECT,
                description="The carried object: an item some task of the scenario carries, or "
                            "an object of the knowledge base with a mass, width, depth and "
                            "height.")
ResolutionQ = Query(DEFAULT_RESOLUTION, ge=MIN_RESOLUTION, le=MAX_RESOLUTION,
                    description="Voxel side (m).")
WaitQ = Query(0.0, ge=0, le=60, description="Seconds to wait for a map set still building.")
BUILDING = {202: {"model": Building, "description": "The map set is being built; retry later."}}


def get_maps(request: Request) -> SuitabilityMaps:
    """Dependency: the app's map sets, created on first use under ``DATA_DIR/suitability``."""
    state = request.app.state
    if getattr(state, "suitability", None) is None:
        state.suitability = SuitabilityMaps(state.settings.data_dir / SUITABILITY_DIR)
    return state.suitability


def _invalid(field: str, msg: str) -> ApiError:
    return ApiError(422, msg, errors=[{"loc": ["query" if field != "agent" else "path", field],
                                       "msg": msg}], kind="validation")


def _agents(scenario: str) -> list[str]:
    from simulator.layout import scenario_agents

    return scenario_agents(scenario)


def _objects() -> list[str]:
    """Items some task of the kitchen carries (a map's trajectory starts at its first pick)."""
    from simulator.layout import scenario_data
    from simulator.objects import OBJECTS

    return sorted({t["object"] for t in scenario_data()["tasks"]} & set(OBJECTS))


def _record_now(kb: Any, name: str) -> dict | None:
    """The knowledge base's record of object ``name``, None if it has none (blocking)."""
    from ontology import crud
    from server.knowledge import KnowledgeError

    try:
        return crud.get(kb, "object", name) if crud.exists(kb, "object", name) else None
    except KnowledgeError:  # not even a well-formed id: nothing can have it
        return None


def _added_objects_now(kb: Any, kitchen: list[str]) -> list[str]:
    """Objects of the knowledge base beyond the kitchen's items that a map can be built for
    (every fact :func:`simulator.objects.spec_from_record` needs; blocking)."""
    from ontology import crud
    from simulator.objects import spec_from_record

    names = []
    for record in crud.list_(kb, "object"):
        try:
            spec_from_record(record)
        except ValueError:
            continue
        if record["id"] not in kitchen:
            names.append(record["id"])
    return names


def _grid(resolution: float) -> Grid:
    from simulator.suitability.grid import VoxelGrid

    g = VoxelGrid.covering(resolution=resolution)
    return Grid(lower=g.lower, upper=tuple(float(v) for v in g.upper), resolution=g.resolution,
                shape=g.shape)


async def _key(settings: Settings, kb: Any, object: str, resolution: float) -> MapKey:
    """The map set's key; for an object of the knowledge base with its facts there now."""
    scenario, kitchen = settings.simulator_scenario, _objects()
    if object in kitchen:
        return MapKey(scenario, object, round(resolution, 3))
    from simulator.objects import spec_from_record

    record = await run_blocking(_record_now, kb, object)
    if record is None:
        raise _invalid("object", f"object: unknown item {object!r}: neither one of the "
                                 f"kitchen's {kitchen} nor an object of the knowledge base")
    try:
        spec = spec_from_record(record)  # the same facts, and checks, as the simulated kitchen
    except ValueError as exc:
        raise _invalid("object", f"object: {exc}") from None
    return MapKey(scenario, object, round(resolution, 3), mass=spec.mass, width=spec.width)


def _check_agent(settings: Settings, agent: str) -> None:
    known = _agents(settings.simulator_scenario)
    if agent not in known:
        raise _invalid("agent", f"agent: unknown agent {agent!r}; known: {known}")


def _check_inside(grid: Grid, **coords: float) -> None:
    for name, value in coords.items():
        lo, hi = grid.lower["xyz".index(name)], grid.upper["xyz".index(name)]
        if not lo <= value < hi:
            raise _invalid(name, f"{name}: {value} m is outside the grid [{lo:.2f}, {hi:.2f}) m")


def _building(build: Build, key: MapKey) -> JSONResponse:
    body = Building(object=key.object, resolution=key.resolution, **build.progress)
    return JSONResponse(body.model_dump(), status_code=202,
                        headers={"Retry-After": str(RETRY_AFTER_S)})


async def _map_set(maps: SuitabilityMaps, key: MapKey, wait: float) -> MapSet | JSONResponse:
    got = await maps.get(key, wait)
    return _building(got, key) if isinstance(got, Build) else got


@router.get("", response_model=SuitabilityIndex, summary="Agents, objects, grid and built maps")
async def index(resolution: float = ResolutionQ, settings: Settings = Depends(get_settings),
                maps: SuitabilityMaps = Depends(get_maps), kb: Any = Depends(get_kb)) -> dict:
    built = [BuiltMap(object=k.object, resolution=k.resolution, status="ready")
             for k in maps.ready if k.scenario == settings.simulator_scenario]
    built += [BuiltMap(object=k.object, resolution=k.resolution, status="building")
              for k in maps.builds if k.scenario == settings.simulator_scenario]
    seen = {(b.object, b.resolution) for b in built}
    on_disk = await run_blocking(maps.on_disk)
    built += [BuiltMap(object=k.object, resolution=k.resolution, status="stored") for k in on_disk
              if k.scenario == settings.simulator_scenario and (k.object, k.resolution) not in seen]
    kitchen = _objects()
    added = await run_blocking(_added_objects_now, kb, kitchen)
    return {"scenario": settings.simulator_scenario, "agents": _agents(settings.simulator_scenario),
            "objects": kitchen + added,
            "resolutions": Resolutions(min=MIN_RESOLUTION, max=MAX_RESOLUTION,
                                       default=DEFAULT_RESOLUTION),
            "grid": _grid(resolution), "plot": PlotBox(width=WIDTH, height=HEIGHT, box=BOX),
            "maps": built, "code_version": maps.version}


@router.get("/point", response_model=PointSuitability, responses=BUILDING,
            summary="Φ and p1..p6 of every agent at a point")
async def point(x: float, y: float, z: float, object: str = ObjectQ,
                resolution: float = ResolutionQ, wait: float = WaitQ,
                settings: Settings = Depends(get_settings),
                maps: SuitabilityMaps = Depends(get_maps), kb: Any = Depends(get_kb)):
    key = await _key(settings, kb, object, resolution)
    _check_inside(_grid(key.resolution), x=x, y=y, z=z)
    got = await _map_set(maps, key, wait)
    if isinstance(got, Response):
        return got
    idx = got.index((x, y, z))
    if idx is None:  # a float at the grid's very edge: the grid check above rounds the other way
        raise _invalid("x", f"point ({x}, {y}, {z}) is outside the grid")
    agents = {a: {name: (bool(layer[name][idx]) if name == "reached" else float(layer[name][idx]))
                  for name in ("phi", *PARAMS, "reached")} for a, layer in got.layers.items()}
    return {"object": key.object, "resolution": key.resolution, "voxel": got.center(idx),
            "agents": agents}


@router.get("/{agent}", response_model=AgentSummary, responses=BUILDING,
            summary="One agent's map: largest Φ and where, reachable voxels, mean p1..p6")
async def summary(agent: str, object: str = ObjectQ, resolution: float = ResolutionQ,
                  wait: float = WaitQ, settings: Settings = Depends(get_settings),
                  maps: SuitabilityMaps = Depends(get_maps), kb: Any = Depends(get_kb)):
    _check_agent(settings, agent)
    key = await _key(settings, kb, object, resolution)
    got = await _map_set(maps, key, wait)
    if isinstance(got, Response):
        return got
    layer = got.layers[agent]
    reached = layer["reached"].astype(bool)
    n = int(reached.sum())
    best = tuple(int(i) for i in np.unravel_index(np.argmax(layer["phi"]), got.shape))
    means = {k: (float(layer[k][reached].mean()) if n else 0.0) for k in ("phi", *PARAMS)}
    return {"agent": agent, "object": key.object, "resolution": key.resolution,
            "origin": got.origin, "max_phi": float(layer["phi"].max()),
            "argmax": got.center(best) if n else None, "reachable_voxels": n, "means": means}


@router.get("/{agent}/slice", response_model=Slice, summary="A horizontal slice of an agent's map",
            responses={**BUILDING, 200: {"content": {"image/png": {}}}})
async def slice_(agent: str, z: float, object: str = ObjectQ, resolution: float = ResolutionQ,
                 format: Literal["png", "json"] = "png", wait: float = WaitQ,
                 settings: Settings = Depends(get_settings),
                 maps: SuitabilityMaps = Depends(get_maps), kb: Any = Depends(get_kb)):
    _check_agent(settings, agent)
    key = await _key(settings, kb, object, resolution)
    grid = _grid(key.resolution)
    _check_inside(grid, z=z)
    got = await _map_set(maps, key, wait)
    if isinstance(got, Response):
        return got
    iz = min(int(np.floor((z - got.lower[2]) / got.resolution)), got.shape[2] - 1)
    layer = got.layers[agent]
    phi = layer["phi"][:, :, iz]
    reached = layer["reached"][:, :, iz].astype(bool)
    occupied = got.occupancy[:, :, iz].astype(bool)
    z_center = got.center((0, 0, iz))[2]
    if format == "json":
        values = np.where(reached, np.round(phi.astype(float), 4), np.nan).tolist()
        values = [[None if v != v else v for v in row] for row in values]  # NaN -> null
        return {"agent": agent, "object": key.object, "resolution": key.resolution,
                "z": z_center, "grid": grid, "phi": values, "occupied": occupied.tolist()}
    extent = (got.lower[0], got.upper[0], got.lower[1], got.upper[1])
    title = f"Φ_{agent} carrying {key.object}, z = {z_center:.2f} m"
    png = await run_blocking(slice_png, np.where(reached, phi, 0.0), occupied, extent, title)
    return Response(png, media_type="image/png", headers={"X-Slice-Z": f"{z_center:.3f}"})
