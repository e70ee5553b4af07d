"""Reachability maps by batched FK: per-voxel best p3, consistency with FK, cache behaviour."""
import numpy as np
import pytest

from simulator.robot_models import MICO
from simulator.suitability import reachability as R
from simulator.suitability.params import distance_to_singularity, p3_accessibility


def test_stretched_arm_is_singular():
    # Joints 2 and 3 aligned (Kinova's physical angles 180° apart from folded): a straight
    # upper arm and forearm, the classic elbow singularity.
    q = np.radians([0.0, 180.0, 180.0, 0.0, 180.0, 0.0])
    assert p3_accessibility(distance_to_singularity(MICO.jacobian(q))) < 0.02
    bent = np.radians([0.0, 180.0, 90.0, 0.0, 120.0, 0.0])
    assert p3_accessibility(distance_to_singularity(MICO.jacobian(bent))) > 0.05


def test_map_keeps_per_voxel_maximum_of_the_samples():
    samples, seed = 3000, 7
    reach = R.build_reach_map(MICO, 0.1, samples, seed=seed, progress=False, refine_rounds=0)
    # Brute force over the same samples (the builder draws one chunk of uniform configurations).
    lo, hi = R._joint_ranges(MICO)
    q = lo + (hi - lo) * np.random.default_rng(seed).random((samples, 6))
    pos = MICO.fk(q)[:, :3, 3]
    p3 = p3_accessibility(distance_to_singularity(MICO.jacobian(q)))
    best = {}
    for i, (p, v) in enumerate(zip(pos, p3)):
        idx, inside = reach.grid.index_of(p)
        key = tuple(idx)
        if inside and v > best.get(key, (-1, None))[0]:
            best[key] = (v, i)
    assert int(reach.reached.sum()) == len(best)
    for key, (v, i) in best.items():
        assert reach.p3[key] == pytest.approx(v, rel=1e-5)
        assert np.allclose(reach.q[key], q[i], atol=1e-5)


def test_stored_configurations_land_in_their_voxels():
    reach = R.build_reach_map(MICO, 0.05, 20000, progress=False)
    idx = np.argwhere(reach.reached)
    q = reach.q[reach.reached].astype(float)
    pos = MICO.fk(q)[:, :3, 3]
    got, _ = reach.grid.index_of(pos)
    assert np.array_equal(got, idx)
    assert np.allclose(reach.p3[reach.reached],
                       p3_accessibility(distance_to_singularity(MICO.jacobian(q))), atol=1e-4)
    # nothing beyond the arm's length bound
    assert np.linalg.norm(reach.grid.centers()[reach.reached], axis=1).max() <= MICO.reach + 0.05


def test_deterministic_and_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("CASSIA_CACHE_DIR", str(tmp_path))
    first = R.load_or_build(MICO, 0.1, 5000, progress=False)
    path = R.cache_path(MICO, 0.1, 5000)
    assert path.exists() and path.parent == tmp_path and "mico" in path.name
    # A cache hit must not rebuild.
    monkeypatch.setattr(R, "build_reach_map", lambda *a, **k: pytest.fail("rebuilt despite cache"))
    again = R.load_or_build(MICO, 0.1, 5000, progress=False)
    assert np.array_equal(first.reached, again.reached) and np.array_equal(first.p3, again.p3)
    assert again.grid == first.grid
    # Another resolution or sample count is another key.
    assert R.cache_path(MICO, 0.05, 5000) != path and R.cache_path(MICO, 0.1, 6000) != path


def test_dh_hash_changes_with_geometry():
    import dataclasses
    longer = dataclasses.replace(MICO, dh=MICO.dh + np.array([[0, 0, 0.01, 0]] + [[0, 0, 0, 0]] * 5))
    assert R.model_hash(longer) != R.model_hash(MICO)


def test_bad_samples():
    with pytest.raises(R.SuitabilityError, match="samples"):
        R.build_reach_map(MICO, 0.05, 0, progress=False)


def test_a_2cm_map_refines_the_5cm_one():
    """The issue allows 2–5 cm: at 2 cm (1.5M configurations, cached like any other) every
    stored configuration still lands in its voxel, the reached volume is the 5 cm one's
    less its boundary voxelisation, and nearly every reached 5 cm voxel holds reached 2 cm
    voxels."""
    fine = R.load_or_build(MICO, 0.02, progress=False)
    coarse = R.load_or_build(MICO, 0.05, progress=False)
    idx = np.argwhere(fine.reached)
    pick = np.random.default_rng(0).choice(len(idx), size=min(20000, len(idx)), replace=False)
    q = fine.q[tuple(idx[pick].T)].astype(float)
    got, _ = fine.grid.index_of(MICO.fk(q)[:, :3, 3])
    assert np.array_equal(got, idx[pick])
    v_fine = fine.reached.sum() * 0.02 ** 3
    v_coarse = coarse.reached.sum() * 0.05 ** 3
    assert 0.5 * v_coarse < v_fine < v_coarse < 4 / 3 * np.pi * (MICO.reach + 0.05) ** 3
    # where the fine voxels fall in the coarse grid
    inside, ok = coarse.grid.index_of(fine.grid.centers()[fine.reached])
    hit = np.zeros(coarse.grid.shape, bool)
    hit[tuple(inside[ok].T)] = True
    assert (hit & coarse.reached).sum() >= 0.95 * coarse.reached.sum()
    assert (hit & ~coarse.reached).sum() <= 0.05 * hit.sum()  # fine adds little the coarse missed
