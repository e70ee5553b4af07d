"""The motions that were not checked against the furniture are (simulator.carry_paths):
CAPDI's drives (its base, tucked arm and held item), the detours around standing items
(simulator.clearance) and the item's lift out of its pick; the physics' watch
(simulator.penetration) sees CAPDI's base too. In one kitchen rebuilt per test."""
import numpy as np
import pytest

from simulator import layout, manipulation, motion, penetration, placement
from simulator.motion import MotionError
from simulator.results import TaskRecord
from simulator.world import DOOR_OPEN, Kitchen


@pytest.fixture(scope="module")
def kitchen():
    k = Kitchen("kitchen-sim1")
    yield k
    k.close()


def carry(kitchen, agent, obj, spot, location, others=None, before=None):
    """One pick-and-place from ``spot`` (None: where the kitchen builds it, in the box) to
    ``location`` as the executor makes it, watched, the fridge's door open; ``others``:
    where other items stand; ``before(kitchen)`` runs just before it (adds furniture).
    Returns the record (its error too) and the surface the item ends on."""
    kitchen.reset()
    start = dict(others or {}, **({obj: spot} if spot else {}))
    if start:
        placement.place(kitchen, start)
    kitchen.set_door_angle(DOOR_OPEN)
    kitchen.set_door_target(DOOR_OPEN)
    if before is not None:
        before(kitchen)
    place = motion.slot_xyz(kitchen, obj, location, layout.locations()[location])
    rec = TaskRecord("t", obj, [agent], 0.0, 1.0)
    watch = penetration.FurnitureWatch(kitchen)
    try:
        for _ in manipulation.pick_and_place(kitchen, agent, obj, place, 0.3, []):
            kitchen.step()
            watch.check(0.0, {"t": rec}, {"t"}, {agent: "t"})
    except MotionError as exc:
        rec.error = str(exc)
    for _ in range(30):
        kitchen.step()
    return rec, kitchen.surface_of(obj)


def test_the_watch_sees_capdis_base(kitchen):
    # the base is static, as the furniture is: the physics makes no contacts between them,
    # and a base parked 17 cm into a table leg went unreported
    kitchen.reset()
    kitchen.set_base("CAPDI", (0.9, -0.05, 0.4))  # base centre on the leg at (0.9, -0.15)
    kitchen.step()
    rec = TaskRecord("t", "", ["CAPDI"], 0.0, 1.0)
    penetration.FurnitureWatch(kitchen).check(0.0, {"t": rec}, {"t"}, {"CAPDI": "t"})
    went = {(c["by"], c["part"]): c["depth"] for c in rec.penetration["contacts"]}
    assert went[("CAPDI base", "table leg")] == pytest.approx(0.17, abs=0.005)


@pytest.mark.parametrize("obj", ["sugar", "coffee"])
def test_an_item_comes_off_a_shelf_raised_first(kitchen, obj):
    # slid out at its height the item dragged along the shelf (coffee: 0.4 cm into it) and,
    # hanging in its grasp, ended the way out over the shelf's front edge: the sugar's
    # carry on from there failed ("the move starts 1.3 cm inside the left_cupboard_middle")
    rec, surface = carry(kitchen, "M0", obj, "left_cupboard_middle", "table_left")
    assert rec.error == ""
    assert rec.penetration is None
    assert surface == "table"


def test_capdi_takes_an_item_out_of_the_fridge_and_drives_it_round_the_table(kitchen):
    # every pick of CAPDI's from the fridge failed as its tuck began, the item 1.3 cm
    # inside the fridge's shelf; now out, tucked, driven round the table's end, put down
    rec, surface = carry(kitchen, "CAPDI", "juice", "fridge_shelf", "table_center")
    assert rec.error == ""
    assert rec.penetration is None
    assert surface == "table"


def _board_over(kitchen, obj):
    """A board just above ``obj``'s top on the user's side of it, reaching 1 cm over it:
    clear of the hand coming down from above (arms stand behind the table), in the way of
    the item as it rises."""
    (x, y, z), spec = kitchen.object_pose(obj)[0], kitchen.specs[obj]
    top = z + spec.height / 2
    kitchen._panel((x - 0.1, x + 0.1), (y - 0.25, y - spec.size[1] / 2 + 0.01),
                   (top + 0.03, top + 0.05), name="board")


def test_a_lift_into_the_furniture_fails_naming_the_part(kitchen):
    # the lift was not checked with the item: the sugar rose into the board
    rec, surface = carry(kitchen, "M0", "sugar", "table_left", "left_cupboard_lower",
                         before=lambda k: _board_over(k, "sugar"))
    assert rec.error == "M0: lifting the sugar out would take its arm or the sugar into the board"
    assert rec.penetration is None   # it failed before it moved
    assert surface == "table"        # let go where it stood


def _crate(kitchen):
    """A crate on the floor in front of the table, across CAPDI's path from its home
    (base centre at x = -0.2) to where it reaches the tomato on the table's centre."""
    kitchen._panel((0.08, 0.14), (-0.5, -0.3), (0.0, 0.3), name="crate")


def test_a_drive_into_the_furniture_fails_naming_the_part(kitchen):
    # CAPDI from home to the tomato on the table's centre drove its base into the crate
    rec, surface = carry(kitchen, "CAPDI", "tomato", "table_center", "table_left",
                         before=_crate)
    assert rec.error.startswith("CAPDI: driving to ")
    assert rec.error.endswith("would go into the crate")
    assert rec.penetration is None
    assert np.allclose(kitchen.base_xyz["CAPDI"], kitchen.mounts["CAPDI"].base_xyz)


def test_a_drive_clear_of_the_furniture_is_made(kitchen):
    # the same crate, out of the way (behind the path's start): the drive goes on
    rec, surface = carry(kitchen, "CAPDI", "tomato", "table_center", "table_left",
                         before=lambda k: k._panel((-0.7, -0.6), (-0.5, -0.3), (0.0, 0.3),
                                                   name="crate"))
    assert rec.error == ""
    assert rec.penetration is None
    assert surface == "table"


def test_a_detour_round_the_items_keeps_clear_of_the_tap(kitchen):
    # M1 takes the pasta to the table's centre past the coffee standing there: the detour
    # it took (clearance.detours) carried the pasta 0.8 cm into the tap
    rec, surface = carry(kitchen, "M1", "pasta", "table_left", "table_center",
                         others={"coffee": "table_center"})
    assert rec.error == ""
    assert rec.penetration is None
    assert surface == "table"


def test_the_way_down_to_a_place_keeps_the_item_clear_of_the_tap(kitchen):
    # M1 brought the pasta down to above its place on the table's centre along the way
    # in (checked for the arm only): the pasta went 1 cm into the tap; the crossing now
    # goes on to above the place, around the tap
    rec, surface = carry(kitchen, "M1", "pasta", "table_left", "table_center")
    assert rec.error == ""
    assert rec.penetration is None
    assert surface == "table"


def test_capdi_tucks_clear_of_the_freezer_after_a_place_from_behind_the_table(kitchen):
    # from the fridge CAPDI puts the coffee on the table's centre from behind the table;
    # the tuck nearest its arm then had its elbow 3.5 cm inside the freezer and the task
    # failed ("CAPDI: the move ends 3.5 cm inside the freezer")
    rec, surface = carry(kitchen, "CAPDI", "coffee", "fridge_shelf", "table_center")
    assert rec.error == ""
    assert rec.penetration is None
    assert surface == "table"
    base = np.asarray(kitchen.base_xyz["CAPDI"])
    assert np.allclose(kitchen.tool_pose("CAPDI")[:3, 3], base + manipulation.TUCK, atol=0.01)


def test_a_way_into_a_shelf_clear_in_the_physics_is_made(kitchen):
    # the item's bounding cylinder is wider than the milk carton: checked with it, M2's way
    # into the right cupboard (clear in the physics) was refused
    rec, surface = carry(kitchen, "M2", "milk", "table_center", "right_cupboard_middle")
    assert rec.error == ""
    assert rec.penetration is None
    assert surface == "right_cupboard_middle"
