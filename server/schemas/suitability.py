"""Bodies of the ``/suitability`` routes (paper section 4.3, Eq. 1)."""
from __future__ import annotations

from pydantic import BaseModel, Field

Vec3 = tuple[float, float, float]


class Grid(BaseModel):
    """The workspace map's voxel grid at one resolution."""

    lower: Vec3 = Field(description="Corner of the grid (m), world frame.")
    upper: Vec3
    resolution: float = Field(description="Voxel side (m).")
    shape: tuple[int, int, int] = Field(description="Voxels along x, y, z.")


class Resolutions(BaseModel):
    min: float
    max: float
    default: float


class PlotBox(BaseModel):
    """Where the slice PNG draws the map: image size and the map's pixel box
    ``[left, top, right, bottom]``; the box spans the grid's x (left→right) and y
    (bottom→top)."""

    width: int
    height: int
    box: tuple[int, int, int, int]


class BuiltMap(BaseModel):
    object: str
    resolution: float
    status: str = Field(description="'ready' (in memory), 'stored' (on disk) or 'building'.")


class SuitabilityIndex(BaseModel):
    scenario: str
    agents: list[str]
    objects: list[str] = Field(
        description="What a map can be built for: the kitchen's items some task carries, then "
                    "the knowledge base's objects with a mass, width, depth and height.")
    resolutions: Resolutions
    grid: Grid
    plot: PlotBox
    maps: list[BuiltMap] = Field(description="Map sets of this code version built or building.")
    code_version: str


class Building(BaseModel):
    """Answered with 202 while a map set is being built; retry after ``Retry-After`` s."""

    status: str = "building"
    object: str
    resolution: float
    stage: str
    stages_done: int
    stages: int
    fraction: float


class AgentSummary(BaseModel):
    agent: str
    object: str
    resolution: float
    origin: Vec3 = Field(description="Trajectory origin: where the object's first task picks it "
                                     "(an object no task carries: the grocery box, box_east).")
    max_phi: float
    argmax: Vec3 | None = Field(
        description="Centre of a voxel with the largest Φ (None if nothing is reached).")
    reachable_voxels: int
    means: dict[str, float] = Field(description="p1..p6 and Φ averaged over the reachable voxels.")


class Slice(BaseModel):
    """A horizontal slice: ``phi[ix][iy]`` (x rows, y columns), ``null`` where unreachable;
    ``occupied[ix][iy]`` from the static occupancy."""

    agent: str
    object: str
    resolution: float
    z: float = Field(description="Centre height of the slice's voxel layer (m).")
    grid: Grid
    phi: list[list[float | None]]
    occupied: list[list[bool]]


class PointValues(BaseModel):
    phi: float
    p1: float
    p2: float
    p3: float
    p4: float
    p5: float
    p6: float
    reached: bool


class PointSuitability(BaseModel):
    object: str
    resolution: float
    voxel: Vec3 = Field(description="Centre of the voxel holding the point.")
    agents: dict[str, PointValues]
