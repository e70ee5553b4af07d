"""Carries keep the arm and the item it holds clear of the furniture (simulator.carry_paths):
the joint-space crossing, the ways in and out, the return home, CAPDI's drives; a move that
cannot be made clear fails naming the part in the way. Measured by the physics
(simulator.penetration), in one kitchen rebuilt per test."""
import numpy as np
import pybullet as p
import pytest

from simulator import carry_paths, ik, layout, manipulation, motion, penetration, placement
from simulator.motion import MotionError
from simulator.results import TaskRecord
from simulator.world import Kitchen


@pytest.fixture(scope="module")
def kitchen():
    k = Kitchen("kitchen-sim1")
    yield k
    k.close()


def carry(kitchen, agent, obj, spot, location):
    """One pick-and-place from ``spot`` to ``location`` as the executor makes it, watched:
    (the record with its penetration, the surface the item ends on, its tilt)."""
    kitchen.reset()
    placement.place(kitchen, {obj: spot})
    place = motion.slot_xyz(kitchen, obj, location, layout.locations()[location])
    rec = TaskRecord("t", obj, [agent], 0.0, 1.0)
    watch = penetration.FurnitureWatch(kitchen)
    for _ in manipulation.pick_and_place(kitchen, agent, obj, place, 0.3, []):
        kitchen.step()
        watch.check(0.0, {"t": rec}, {"t"}, {agent: "t"})
    for _ in range(30):
        kitchen.step()
    return rec, kitchen.surface_of(obj), kitchen.tilt_of(obj)


def test_the_geometry_agrees_with_the_physics(kitchen):
    # the arm's links as spheres along their cylinders, the furniture as boxes: against
    # pybullet's own distances, over random configurations (many inside a cupboard or the
    # table)
    kitchen.reset()
    model = kitchen.mounts["M2"].model
    scene = carry_paths.Scene(kitchen, "M2")
    rng = np.random.default_rng(5)
    inside = near = close = 0
    for q in rng.uniform(model.joint_lower, model.joint_upper, (150, model.dof)):
        kitchen.set_arm("M2", q)
        real = min([c[8] for f in kitchen.furniture if f != kitchen.door
                    for c in p.getClosestPoints(kitchen.robots["M2"], f, 0.05,
                                                physicsClientId=kitchen.cid)
                    if c[3] >= 1] + [0.05])
        mine = float(scene.clearance(q)[0][0])
        inside += real < 0
        # never further than the physics says (a collision missed), at worst a link's
        # radius closer (its spheres stick out past the cylinder's flat ends)
        if real < -0.004:  # deep inside, where its spheres' centres are, it says -radius
            assert mine < 0
        elif real < 0.05:
            assert mine <= real + 0.004
        assert mine >= min(real, 0.05) - carry_paths.LINK_RADIUS - 0.004
        if -0.004 <= real < 0.05:
            near += 1
            close += abs(mine - real) < 0.004
    assert inside > 10  # the comparison covered collisions, not only free space
    assert near > 10 and close > near / 2  # near the furniture, mostly to 4 mm


def test_a_carry_into_the_right_cupboard_keeps_clear_of_its_wall(kitchen):
    # the straight joint-space crossing swung M2's hand and the tomato 5 cm into the right
    # cupboard's left wall (it still ended on the shelf)
    rec, surface, tilt = carry(kitchen, "M2", "tomato", "table_center", "right_cupboard_middle")
    assert rec.penetration is None
    assert surface == "right_cupboard_middle" and tilt < 5


@pytest.mark.parametrize("obj,shelf", [("coffee", "left_cupboard_lower"),
                                       ("sugar", "left_cupboard_middle"),
                                       ("milk", "left_cupboard_middle")])
def test_carries_into_the_left_cupboard_touch_nothing(kitchen, obj, shelf):
    # coffee: the first IK branch into the lower shelf put M0's elbow into the grocery box's
    # wall (another is taken); sugar and milk hang up to 3 cm in the grasp and caught the
    # middle shelf's front edge by 1.7-1.9 cm (they go in raised, then down); the return
    # home swung M0's hand 9 cm into the middle shelf
    rec, surface, tilt = carry(kitchen, "M0", obj, "table_left", shelf)
    assert rec.penetration is None
    assert surface == shelf and tilt < 5
    assert np.allclose(kitchen.arm_q("M0"), kitchen.rest_pose("M0"), atol=0.01)


def test_capdi_drives_tucked_past_the_tap(kitchen):
    # CAPDI at rest right of the sink (as a task there leaves it) takes the pasta from the
    # table's left part: at rest its hand is out ahead over the table's front, and the base
    # pose that reaches the pasta from there held it inside the tap
    kitchen.reset()
    kitchen.set_base("CAPDI", (0.6, -0.27, 0.4))
    z = kitchen.surfaces["table"].z + kitchen.specs["pasta"].height / 2 + 0.001
    p.resetBasePositionAndOrientation(kitchen.objects["pasta"], (-0.4, -0.05, z), (0, 0, 0, 1),
                                      physicsClientId=kitchen.cid)
    for _ in range(30):
        kitchen.step()
    place = motion.slot_xyz(kitchen, "pasta", "table_center")
    rec = TaskRecord("t", "pasta", ["CAPDI"], 0.0, 1.0)
    watch = penetration.FurnitureWatch(kitchen)
    for _ in manipulation.pick_and_place(kitchen, "CAPDI", "pasta", place, 0.3, []):
        kitchen.step()
        watch.check(0.0, {"t": rec}, {"t"}, {"CAPDI": "t"})
    assert rec.penetration is None
    assert kitchen.surface_of("pasta") == "table"
    # it ends tucked, ready to drive on
    base = np.asarray(kitchen.base_xyz["CAPDI"])
    assert np.allclose(kitchen.tool_pose("CAPDI")[:3, 3], base + manipulation.TUCK, atol=0.01)


def _through_the_wall(kitchen):
    """M2 from its home pose to a configuration with its hand in front of the right
    cupboard at shelf height, and one with the hand inside the cupboard's left wall."""
    kitchen.reset()
    mount = kitchen.mounts["M2"]
    T = kitchen.base_transform("M2")
    seed = kitchen.rest_pose("M2")
    outside = motion.first_grasp(kitchen, "M2", np.array([0.45, 0.38, 1.48]), (0, 1, 0), seed)
    wall = np.array([0.49, 0.6, 1.48])
    res = [r for r in ik.candidates(mount.model, T, wall, (0, 1, 0)) if r.ok]
    return seed, outside, res[0].q


def test_a_blocked_move_goes_around_deterministically(kitchen):
    seed, outside, _ = _through_the_wall(kitchen)
    scene = carry_paths.Scene(kitchen, "M2", "milk")
    straight = scene.clearance(scene.dense(seed, outside))[0]
    first = carry_paths.plan(kitchen, "M2", seed, outside, "milk")
    again = carry_paths.plan(kitchen, "M2", seed, outside, "milk")
    assert len(first) == len(again) and all(np.array_equal(a, b) for a, b in zip(first, again))
    assert np.array_equal(first[0], seed) and np.array_equal(first[-1], outside)
    path = np.concatenate([scene.dense(a, b) for a, b in zip(first, first[1:])])
    clear = scene.clearance(path)[0].min()
    assert straight.min() < 0  # the straight move goes through the cupboard's wall ...
    assert len(first) > 2      # ... so the plan goes around it
    assert clear >= min(carry_paths.MARGIN, float(scene.clearance(
        np.array([seed, outside]))[0].min())) - 0.002


def test_a_move_into_the_wall_fails_naming_it(kitchen):
    seed, _, inside = _through_the_wall(kitchen)
    with pytest.raises(MotionError, match="inside the right_cupboard left wall"):
        carry_paths.plan(kitchen, "M2", seed, inside)


def test_no_path_found_fails_naming_the_part_in_the_way(kitchen, monkeypatch):
    # the search given nothing to try: the straight move's blocker is named
    kitchen.reset()
    rec_q = kitchen.rest_pose("M0")
    place = motion.slot_xyz(kitchen, "sugar", "left_cupboard_middle")
    inside = motion.first_grasp(kitchen, "M0", place, (0, 1, 0), rec_q)
    scene = carry_paths.Scene(kitchen, "M0")
    d, part = scene.clearance(scene.dense(rec_q, inside))
    assert d.min() < 0  # the straight move from home goes through the cupboard
    monkeypatch.setattr(carry_paths, "MAX_NODES", 0)
    with pytest.raises(MotionError, match=f"the {scene.names[part[d.argmin()]]} is in the way"):
        carry_paths.plan(kitchen, "M0", rec_q, inside)


def test_a_task_with_no_clear_carry_fails_naming_the_part(kitchen, monkeypatch):
    # no search: the crossing that went through the right cupboard's wall is not made, and
    # the task fails saying why (it used to succeed through the wall)
    import planner
    from simulator.executor import execute

    monkeypatch.setattr(carry_paths, "MAX_NODES", 0)
    base = planner.load_scenario("kitchen-sim1").to_dict()
    problem = planner.Problem.from_dict({
        "name": "kitchen-sim1", "locations": base["locations"], "robots": base["robots"],
        "tasks": [{"id": "a", "capability": "PickAndPlace", "duration": 30.0,
                   "location": "right_cupboard_middle", "action": "store",
                   "object": "tomato"}]})
    schedule = {"assignments": [{"task": "a", "robot": "M2", "start": 0.0, "finish": 30.0}]}
    rec = execute(schedule, problem, kitchen=kitchen, start={"tomato": "table_center"}).records["a"]
    assert not rec.ok
    assert "M2 holding tomato: no move clear of the furniture" in rec.error
    assert rec.error.endswith("the right_cupboard left wall is in the way")
    assert rec.final_surface != "right_cupboard_middle"
