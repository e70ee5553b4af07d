"""What the executor, the CLI and the service call: the handover policy (from
:mod:`.kitchen_policy`) and the map export."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from simulator.layout import locations, scenario_data
from simulator.world import Kitchen

from .agents import carried_object, kitchen_agents
from .grid import SuitabilityError, VoxelGrid
from .kitchen_policy import DEFAULT_HYSTERESIS, kitchen_handover_policy
from .occupancy import kitchen_occupancy
from .phi import phi_map
from .render import render_slices

__all__ = ["ARRIVAL", "DEFAULT_HYSTERESIS", "kitchen_handover_policy", "object_origin",
           "write_suitability"]


# Where an object no task of the scenario carries (one a user added) starts its maps'
# trajectories: the grocery box, where deliveries arrive, in the part both M0 and M1 reach.
ARRIVAL = "box_east"


def object_origin(obj: str, scenario: str = "kitchen-sim1") -> np.ndarray:
    """The maps' trajectory origin: where the object's first task in the scenario picks it,
    or :data:`ARRIVAL` for an object no task carries."""
    for task in scenario_data()["tasks"]:
        if task["object"] == obj:
            return np.asarray(locations()[task["location"]], dtype=float)
    return np.asarray(locations()[ARRIVAL], dtype=float)


def write_suitability(out_dir: str | Path, scenario: str = "kitchen-sim1", resolution: float = 0.05,
                      object: str = "pasta", progress: bool = True) -> list[Path]:
    """Write ``phi_<agent>.npz`` (Φ, p1..p6, reached, the static and dynamic occupancy layers,
    the grid) and ``phi_<agent>.png`` for each agent of the scenario carrying ``object`` from
    its first pick location. The occupancy comes from the scenario's pybullet kitchen as built
    (items in the box). Returns the written paths."""
    if not 0.02 <= resolution <= 0.05:
        raise SuitabilityError(f"resolution must be within 0.02..0.05 m, got {resolution}")
    obj = carried_object(object)
    grid = VoxelGrid.covering(resolution=resolution)
    kitchen = Kitchen(scenario)
    try:
        static, dynamic = kitchen_occupancy(kitchen, grid)
    finally:
        kitchen.close()
    agents = kitchen_agents(scenario, resolution, progress=progress)
    origin = object_origin(object, scenario)
    maps = phi_map(agents, grid, origin, obj)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, layers in maps.items():
        npz = out / f"phi_{name}.npz"
        np.savez_compressed(npz, lower=np.asarray(grid.lower), resolution=grid.resolution,
                            shape=np.asarray(grid.shape), origin=origin, static_occupancy=static,
                            dynamic_occupancy=dynamic, object_mass=obj.mass, object_width=obj.width,
                            **layers)
        label = ", ".join(f"{c:.2f}" for c in origin)
        png = render_slices(out / f"phi_{name}.png", name, grid, layers["phi"], static,
                            title=f"Φ_{name}, {scenario}, {object} from ({label})")
        written += [npz, png]
    return written
