"""Arm models: numpy forward kinematics and Jacobian agree with pybullet on the URDF."""
import numpy as np
import pybullet as p
import pytest

from simulator import urdf
from simulator.robot_models import CAPDI_ARM, MICO


@pytest.fixture(scope="module")
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _load(model, cid):
    path = urdf.write(f"test_{model.name}", urdf.arm_urdf(model))
    body = p.loadURDF(path, useFixedBase=True, physicsClientId=cid)
    tool = p.getNumJoints(body, physicsClientId=cid) - 1
    return body, tool


def _random_q(model, rng, k):
    return rng.uniform(model.joint_lower, model.joint_upper, size=(k, model.dof))


@pytest.mark.parametrize("model", [MICO, CAPDI_ARM], ids=lambda m: m.name)
def test_fk_matches_pybullet_link_state(model, client):
    body, tool = _load(model, client)
    rng = np.random.default_rng(1)
    qs = _random_q(model, rng, 25)
    T = model.fk(qs)  # vectorized over the batch
    for q, Tq in zip(qs, T):
        for j in range(model.dof):
            p.resetJointState(body, j, float(q[j]), physicsClientId=client)
        state = p.getLinkState(body, tool, computeForwardKinematics=True, physicsClientId=client)
        pos = np.array(state[4])
        R = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        np.testing.assert_allclose(pos, Tq[:3, 3], atol=1e-6)
        np.testing.assert_allclose(R, Tq[:3, :3], atol=1e-6)


@pytest.mark.parametrize("model", [MICO, CAPDI_ARM], ids=lambda m: m.name)
def test_jacobian_matches_pybullet(model, client):
    body, tool = _load(model, client)
    rng = np.random.default_rng(2)
    qs = _random_q(model, rng, 10)
    J = model.jacobian(qs)
    zeros = [0.0] * model.dof
    for q, Jq in zip(qs, J):
        for j in range(model.dof):
            p.resetJointState(body, j, float(q[j]), physicsClientId=client)
        # pybullet wants plain lists here, not numpy arrays
        jl, ja = p.calculateJacobian(body, tool, [0.0, 0.0, 0.0], [float(v) for v in q],
                                     zeros, zeros, physicsClientId=client)
        np.testing.assert_allclose(np.array(jl), Jq[:3], atol=1e-6)
        np.testing.assert_allclose(np.array(ja), Jq[3:], atol=1e-6)


def test_jacobian_is_derivative_of_fk():
    rng = np.random.default_rng(3)
    q = _random_q(MICO, rng, 1)[0]
    J = MICO.jacobian(q)
    h = 1e-6
    for i in range(MICO.dof):
        dq = np.zeros(MICO.dof)
        dq[i] = h
        dp = (MICO.fk(q + dq)[:3, 3] - MICO.fk(q - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(dp, J[:3, i], atol=1e-6)


def test_mico_reach_is_about_0_7_m():
    # Kinova quotes ~0.7 m reach for the MICO; the tool point's distance from the shoulder
    # over many random configurations must approach but not exceed that.
    rng = np.random.default_rng(4)
    q = _random_q(MICO, rng, 20000)
    pts = MICO.fk(q)[:, :3, 3]
    shoulder = np.array([0.0, 0.0, MICO.dh[0, 2]])
    r = np.linalg.norm(pts - shoulder, axis=1).max()
    assert 0.65 < r < 0.76


@pytest.mark.parametrize("model", [MICO, CAPDI_ARM], ids=lambda m: m.name)
def test_ik_seeds_refined_together_end_as_each_would_alone(model):
    # The fixed seeds are refined in one vectorized loop (speed); a seed's result must not
    # depend on which others share the loop, or on when they stop.
    from simulator import ik

    rng = np.random.default_rng(7)
    chain = ik._chain(model)
    reached = 0
    for _ in range(25):
        tool = model.fk(rng.uniform(model.joint_lower, model.joint_upper))
        target = tool[:3, 3] + rng.normal(0, 0.05, 3)  # some reachable, some not
        together = list(ik.candidates(model, np.eye(4), target, tool[:3, 2]))
        if len(together) == 1:
            continue  # rejected at once: nothing was refined
        tgt, app = ik._in_base(np.eye(4), target, tool[:3, 2])
        problem = ik._Problem(model, tgt, app, 2e-3, 0.03, 150, 0.05, 1.0)
        alone = [next(ik._refine_all(problem, seed[None])) for seed in chain.seeds]
        assert [r.q.tolist() for r in together] == [r.q.tolist() for r in alone]
        assert [r.ok for r in together] == [r.ok for r in alone]
        reached += any(r.ok for r in together)
    assert reached >= 5  # the case that matters: targets some seed reaches
