"""Φ maps for the service: built lazily off the event loop, kept in memory and on disk.

A *map set* is what :func:`simulator.suitability.phi.phi_map` computes for one scenario, one
carried object and one resolution: Φ and p1..p6 of every agent over the kitchen's voxel grid
(one set, not one map per agent, because p2 and p5 compare the agents with each other — paper
Table 1). Sets are keyed by (scenario, object, resolution, the object's facts, code version).
The code version is a hash of the sources and the scenario file that determine the values
(the six groceries' masses and sizes among them), so a changed model is rebuilt rather than
served stale. An object a user added to the knowledge base carries its mass and width in the
key: changing them there asks for another set, and the set of the old facts is dropped (one
set per scenario, object and resolution on disk).

Building policy (documented for the routes): the first request for a set starts its build in
a process of its own (:func:`in_process`) and is answered ``202`` with ``Retry-After`` and
the build's progress; a request may instead wait a bounded time (``wait`` seconds) for it.
A set stored on disk is read within that request (up to :data:`DISK_WAIT_S`), not answered 202. One build per key runs at a
time (an entry in :attr:`SuitabilityMaps.builds`, guarded by the event loop, which is single
threaded), and builds run one after another (2-core machines: parallel builds only slow each
other). Files are written to a temporary name and renamed, so a reader never sees half a file.
Cost: 5 cm sets take ~15 s cold (reach maps ~4 s, Φ ~12 s for the kitchen's four agents) and
~14 MB in memory; 2 cm sets minutes and ~220 MB, so at most :data:`MAX_IN_MEMORY` stay loaded.
"""
from __future__ import annotations

import asyncio
import hashlib
import json
import logging
import multiprocessing
import os
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import anyio
import numpy as np

from server.child_process import exit_with_parent

log = logging.getLogger("server.suitability")

PARAMS = ("p1", "p2", "p3", "p4", "p5", "p6")
LAYERS = ("phi", *PARAMS, "reached")
STAGES = ("reach maps", "occupancy", "phi")  # what a build does, in order
MIN_RESOLUTION, MAX_RESOLUTION, DEFAULT_RESOLUTION = 0.02, 0.05, 0.05
DEFAULT_OBJECT = "pasta"
RETRY_AFTER_S = 2
DISK_WAIT_S = 10.0  # a stored set loads in well under a second: wait for it rather than 202
MAX_IN_MEMORY = 4   # sets kept in memory (~14 MB each at 5 cm, ~220 MB at 2 cm); disk keeps all
BUILD_POLL_S = 0.2  # how often a build's progress is read from its process
SUITABILITY_DIR = "suitability"  # in the data directory

_ROOT = Path(__file__).resolve().parents[1]
# Everything a map's values depend on; a change to any of these changes the code version.
# objects.py: the groceries' masses, sizes and places in the box; furniture.py and urdf.py:
# the furniture the static occupancy is made of.
_VERSION_SOURCES = (*sorted((_ROOT / "simulator" / "suitability").glob("*.py")),
                    _ROOT / "simulator" / "robot_models.py", _ROOT / "simulator" / "layout.py",
                    _ROOT / "simulator" / "world.py", _ROOT / "simulator" / "objects.py",
                    _ROOT / "simulator" / "furniture.py", _ROOT / "simulator" / "urdf.py",
                    _ROOT / "planner" / "scenarios" / "kitchen.json",
                    Path(__file__))


def code_version() -> str:
    """A short hash of the sources and data that determine the maps' values."""
    h = hashlib.sha256()
    for path in _VERSION_SOURCES:
        h.update(path.name.encode())
        h.update(path.read_bytes() if path.exists() else b"")
    return h.hexdigest()[:12]


def _digest(value: object, n: int) -> str:
    return hashlib.sha256(repr(value).encode()).hexdigest()[:n]


@dataclass(frozen=True)
class MapKey:
    """What a map set's values depend on besides the code version. ``mass`` (kg) and
    ``width`` (m, the grasp span) are an object's facts from the knowledge base (p1, p4,
    p6); both None for one of the kitchen's own six items, whose facts are in the code."""

    scenario: str
    object: str
    resolution: float
    mass: float | None = None
    width: float | None = None

    def __post_init__(self) -> None:
        if (self.mass is None) != (self.width is None):
            raise ValueError("MapKey: give both mass and width, or neither")

    @property
    def slot(self) -> tuple[str, str, float]:
        """Sets of one slot differ only in the object's facts: only the newest is kept."""
        return self.scenario, self.object, self.resolution

    def _slot_name(self) -> str:
        # Hashes, not the names: object ids may be 200 characters and contain dashes. The
        # key itself is stored in the file (see :func:`stored_key`).
        return _digest((self.scenario, self.object, f"{self.resolution:.3f}"), 16)

    def filename(self, version: str) -> str:
        return f"{self._slot_name()}-{_digest((self.mass, self.width), 8)}-{version}.npz"

    def slot_glob(self) -> str:
        """A glob matching the files of this slot, any facts, any code version."""
        return f"{self._slot_name()}-*.npz"


@dataclass(frozen=True)
class MapSet:
    """One built set: the grid (``lower``, ``resolution``, ``shape``), the trajectory origin,
    the static occupancy and ``layers[agent][name]`` for name in :data:`LAYERS`."""

    key: MapKey
    lower: tuple[float, float, float]
    resolution: float
    shape: tuple[int, int, int]
    origin: tuple[float, float, float]
    occupancy: np.ndarray
    layers: dict[str, dict[str, np.ndarray]]

    @property
    def upper(self) -> tuple[float, float, float]:
        return tuple(lo + n * self.resolution for lo, n in zip(self.lower, self.shape))

    def index(self, point: tuple[float, float, float]) -> tuple[int, int, int] | None:
        """The voxel holding a world point, ``None`` off the grid."""
        idx = tuple(int(np.floor((c - lo) / self.resolution)) for c, lo in zip(point, self.lower))
        return idx if all(0 <= i < n for i, n in zip(idx, self.shape)) else None

    def center(self, idx: tuple[int, ...]) -> tuple[float, float, float]:
        return tuple(lo + (i + 0.5) * self.resolution for lo, i in zip(self.lower, idx))


@dataclass
class Build:
    """A build in progress: ``stage`` is the index in :data:`STAGES` being done (−1 queued)."""

    task: asyncio.Task
    stage: int = -1

    @property
    def progress(self) -> dict:
        done = max(self.stage, 0)
        return {"stage": STAGES[self.stage] if self.stage >= 0 else "queued",
                "stages_done": done, "stages": len(STAGES), "fraction": done / len(STAGES)}


def build_map_set(key: MapKey, on_stage: Callable[[int], None] = lambda i: None) -> MapSet:
    """Compute a map set with the simulator's public functions (blocking; seconds at 5 cm,
    minutes at 2 cm: O(voxels · agents · base poses))."""
    from simulator.suitability.agents import carried_object, kitchen_agents
    from simulator.suitability.grid import VoxelGrid
    from simulator.suitability.occupancy import kitchen_occupancy
    from simulator.suitability.phi import CarriedObject, phi_map
    from simulator.suitability.service import object_origin
    from simulator.world import Kitchen

    obj = (carried_object(key.object) if key.mass is None
           else CarriedObject(key.object, key.mass, key.width))
    origin = object_origin(key.object, key.scenario)
    on_stage(0)
    agents = kitchen_agents(key.scenario, key.resolution, progress=False)
    on_stage(1)
    grid = VoxelGrid.covering(resolution=key.resolution)
    kitchen = Kitchen(key.scenario)
    try:
        static, _dynamic = kitchen_occupancy(kitchen, grid)
    finally:
        kitchen.close()
    on_stage(2)
    maps = phi_map(agents, grid, origin, obj)
    # float32 halves memory and disk; Φ and p_i are in [0, 1], far above its precision.
    layers = {a: {k: np.asarray(v, dtype=bool if k == "reached" else np.float32)
                  for k, v in m.items() if k in LAYERS} for a, m in maps.items()}
    return MapSet(key, grid.lower, grid.resolution, grid.shape,
                  tuple(float(c) for c in origin), static, layers)


def save(path: Path, maps: MapSet) -> None:
    arrays = {f"{agent}/{name}": arr for agent, layer in maps.layers.items()
              for name, arr in layer.items()}
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(tmp, "wb") as f:
        np.savez_compressed(f, key=np.asarray(json.dumps(asdict(maps.key))),
                            lower=np.asarray(maps.lower), resolution=maps.resolution,
                            shape=np.asarray(maps.shape), origin=np.asarray(maps.origin),
                            occupancy=maps.occupancy, agents=np.asarray(list(maps.layers)),
                            **arrays)
    os.replace(tmp, path)  # atomic: readers see the old file or the whole new one
    # Sets of the same slot from other code versions, or of the object's former facts, are
    # stale: drop them.
    for old in path.parent.glob(maps.key.slot_glob()):
        if old != path:
            old.unlink(missing_ok=True)


def drop_dead_temporaries(directory: Path) -> None:
    """Delete the temporary files of :func:`save` whose process is gone: a build killed
    while it wrote (its service killed by ``kill -9``, which the build follows within
    :data:`~server.child_process.PARENT_CHECK_S`) left one behind for good, as big as a map
    set (~14 MB at 5 cm, ~220 MB at 2 cm), and every such kill another."""
    for tmp in directory.glob(".*.npz.*.tmp"):
        try:
            os.kill(int(tmp.suffixes[-2][1:]), 0)
        except (ValueError, IndexError):
            continue  # not one of ours
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)
        except PermissionError:
            pass  # a live process of another user


# What reading a stored set can raise when its file is damaged, truncated (a crash of the
# machine before the disk had it), of an old layout or not an npz at all: it is rebuilt.
UNREADABLE = (OSError, EOFError, KeyError, ValueError, TypeError, zipfile.BadZipFile)


def stored_key(data: Any) -> MapKey:
    """The key a loaded ``.npz`` was saved under (json: floats round-trip exactly)."""
    return MapKey(**json.loads(str(data["key"])))


def load(path: Path, key: MapKey) -> MapSet:
    with np.load(path) as data:
        if stored_key(data) != key:  # a hash collision, or a file copied under another name
            raise ValueError(f"{path.name} holds the set of {stored_key(data)}, not {key}")
        agents = [str(a) for a in data["agents"]]
        layers = {a: {name: data[f"{a}/{name}"] for name in LAYERS} for a in agents}
        return MapSet(key, tuple(float(v) for v in data["lower"]), float(data["resolution"]),
                      tuple(int(n) for n in data["shape"]), tuple(float(v) for v in data["origin"]),
                      data["occupancy"], layers)


class BuildFailed(RuntimeError):
    """The build's process raised (its message names the error) or died."""


def _build_and_save(build: Callable[[MapKey, Callable[[int], None]], MapSet], key: MapKey,
                    path: Path, stage: Any, report: Any, parent: int) -> None:
    """In the build's process: build the set, save it to ``path``, and send ``report`` None
    or the error's message; ``stage.value`` follows the build's stages. It ends with the
    service (``parent``)."""
    exit_with_parent(parent)

    def on_stage(i: int) -> None:
        stage.value = i
    try:
        save(path, build(key, on_stage))
    except BaseException as exc:  # the parent raises it: the exception may not pickle
        report.send(f"{type(exc).__name__}: {exc}")
    else:
        report.send(None)
    finally:
        report.close()


async def in_process(build: Callable[[MapKey, Callable[[int], None]], MapSet], key: MapKey,
                     path: Path, on_stage: Callable[[int], None]) -> None:
    """Build ``key``'s set with ``build`` (a module-level function: it is sent by name) and
    save it to ``path``, in a process of its own; raises :class:`BuildFailed`.

    A process, not a thread: a build is seconds to minutes of Python and numpy work, and in a
    thread of the service it starved the service's other threads (``GET /state`` took 1.7 s
    instead of 30 ms meanwhile). "spawn": a fresh interpreter, nothing inherited from the
    service's threads. Stopping the service (this task cancelled) ends the process at once;
    the atomic save leaves no half file."""
    ctx = multiprocessing.get_context("spawn")
    stage = ctx.Value("i", -1, lock=False)
    receive, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_build_and_save,
                       args=(build, key, path, stage, send, os.getpid()),
                       name="suitability build", daemon=True)
    try:
        proc.start()
    except BaseException:  # e.g. out of file descriptors: no pipe is left open
        receive.close()
        send.close()
        raise
    send.close()  # the child has its own end: EOF here once it is gone
    try:
        while not receive.poll():  # ends with the process: its end of the pipe closes
            if stage.value >= 0:
                on_stage(stage.value)
            await anyio.sleep(BUILD_POLL_S)
        try:
            error = receive.recv()
        except EOFError:
            error = "its process died"
    except BaseException:  # cancelled: nobody waits for the set any more
        proc.terminate()
        raise
    finally:
        receive.close()
        with anyio.CancelScope(shield=True):
            await anyio.to_thread.run_sync(proc.join)
    if error is not None:
        raise BuildFailed(f"the suitability build of {key.object} at {key.resolution} m "
                          f"failed: {error}")


@dataclass
class SuitabilityMaps:
    """The service's map sets: memory, then ``directory`` on disk, then a build."""

    directory: Path
    build: Callable[[MapKey, Callable[[int], None]], MapSet] = build_map_set
    version: str = field(default_factory=code_version)
    ready: dict[MapKey, MapSet] = field(default_factory=dict)
    builds: dict[MapKey, Build] = field(default_factory=dict)
    builds_started: int = 0
    _limiter: anyio.CapacityLimiter = field(default_factory=lambda: anyio.CapacityLimiter(1))

    def path(self, key: MapKey) -> Path:
        return self.directory / key.filename(self.version)

    def on_disk(self) -> list[MapKey]:
        """Keys of this code version stored in the directory (read from the files: O(files)
        small reads; unreadable files are left out, as :meth:`get` rebuilds them)."""
        keys = []
        for p in sorted(self.directory.glob(f"*-{self.version}.npz")):
            try:
                with np.load(p) as data:
                    keys.append(stored_key(data))
            except UNREADABLE as exc:
                log.warning("ignoring unreadable suitability file %s: %s", p, exc)
        return keys

    async def get(self, key: MapKey, wait_s: float = 0.0) -> MapSet | Build:
        """The map set if ready (memory or disk), else the running :class:`Build` after
        waiting at most ``wait_s`` for it. A failed build raises its error (once; the next
        call starts a new build)."""
        if key in self.ready:
            return self.ready[key]
        build = self.builds.get(key)
        if build is None:
            build = self._start(key)
            if self.path(key).exists():
                wait_s = max(wait_s, DISK_WAIT_S)
        if wait_s > 0 and not build.task.done():
            await asyncio.wait({build.task}, timeout=wait_s)
        if not build.task.done():
            return build
        self.builds.pop(key, None)
        maps = build.task.result()  # re-raises the build's error
        for old in [k for k in self.ready if k.slot == key.slot]:  # the object's former facts
            del self.ready[old]
        self.ready[key] = maps
        while len(self.ready) > MAX_IN_MEMORY:  # the oldest first (dicts keep insertion order)
            del self.ready[next(iter(self.ready))]
        return maps

    def _start(self, key: MapKey) -> Build:
        build = Build(task=None)  # type: ignore[arg-type]  # set just below, same loop turn
        build.task = asyncio.get_running_loop().create_task(self._run(key, build))
        self.builds[key] = build
        return build

    async def _run(self, key: MapKey, build: Build) -> MapSet:
        path = self.path(key)
        if path.exists():
            try:
                return await anyio.to_thread.run_sync(load, path, key)
            except UNREADABLE as exc:  # damaged or of an old layout: rebuilt
                log.warning("ignoring unreadable suitability file %s: %s", path, exc)
        async with self._limiter:
            self.builds_started += 1

            def on_stage(i: int) -> None:
                build.stage = i

            await in_process(self.build, key, path, on_stage)
            # Still under the limiter: the next build of this slot (other facts) deletes this
            # file when it saves.
            return await anyio.to_thread.run_sync(load, path, key)
