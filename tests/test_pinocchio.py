"""Every generated function of every zoo robot against Pinocchio at 10 seeded states."""

from __future__ import annotations

import numpy as np
import pytest

from eomgen.derive.verify.numeric import NumericRobot
from tests.conftest import rel, states

pin = pytest.importorskip("pinocchio")
from eomgen.derive.verify.pinocchio_model import build  # noqa: E402

pytestmark = pytest.mark.pinocchio
TOL = 1e-10


@pytest.fixture
def oracle(robot):
    model, data, tool = build(robot)
    return model, data, tool, NumericRobot(robot)


def test_kinematics(robot, zoo_module, oracle):
    gen = zoo_module(robot.name)
    model, data, tool, _ = oracle
    for q, qd, _ in zip(*states(robot)):
        pin.forwardKinematics(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        assert rel(gen.fk(q), data.oMf[tool].homogeneous) < TOL
        J = pin.computeFrameJacobian(model, data, q, tool, pin.LOCAL_WORLD_ALIGNED)
        assert rel(gen.jacobian(q), np.r_[J[3:], J[:3]]) < TOL      # ours: [omega; v]
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        Jd = pin.getFrameJacobianTimeVariation(model, data, tool, pin.LOCAL_WORLD_ALIGNED)
        assert rel(gen.jacobian_dot(q, qd), np.r_[Jd[3:], Jd[:3]]) < TOL


def test_dynamics(robot, zoo_module, oracle):
    gen = zoo_module(robot.name)
    model, data, _, num = oracle
    z = np.zeros(robot.n)
    for q, qd, qdd in zip(*states(robot, seed=1)):
        # Motor inertia and friction are not in the Pinocchio model: add them here.
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(num.armature)
        assert rel(gen.M(q), M) < TOL
        g = pin.computeGeneralizedGravity(model, data, q)
        assert rel(gen.gravity(q), g) < TOL
        h = pin.rnea(model, data, q, qd, z)
        assert rel(gen.coriolis(q, qd) @ qd, h - g) < TOL
        # Pinocchio's Coriolis matrix is the Christoffel one too
        assert rel(gen.coriolis(q, qd), pin.computeCoriolisMatrix(model, data, q, qd)) < TOL
        assert rel(gen.Mdot(q, qd) @ qd - gen.dTdq(q, qd), h - g) < TOL
        tau = pin.rnea(model, data, q, qd, qdd) + num.armature * qdd + num.friction(qd)
        assert rel(gen.inverse_dynamics(q, qd, qdd), tau) < TOL
        assert rel(gen.nonlinear_effects(q, qd), h + num.friction(qd)) < TOL
        assert rel(gen.forward_dynamics(q, qd, tau), qdd) < 1e-9
        pin.computeAllTerms(model, data, q, qd)
        T = 0.5 * qd @ M @ qd
        assert rel(gen.kinetic_energy(q, qd), T) < TOL


def test_batch_matches_pinocchio(robot, zoo_module, oracle):
    """A leading batch axis gives the same numbers as single calls and as Pinocchio."""
    gen = zoo_module(robot.name)
    model, data, _, num = oracle
    q, qd, qdd = states(robot, count=7, seed=2)
    tau = gen.inverse_dynamics(q, qd, qdd)
    M = gen.M(q)
    assert tau.shape == (7, robot.n) and M.shape == (7, robot.n, robot.n)
    for k in range(7):
        ref = pin.rnea(model, data, q[k], qd[k], qdd[k]) + num.armature * qdd[k] + num.friction(qd[k])
        assert rel(tau[k], ref) < TOL
        assert rel(M[k], gen.M(q[k])) == 0.0
    assert gen.forward_dynamics(q, qd, tau).shape == (7, robot.n)
    assert rel(gen.forward_dynamics(q, qd, tau), qdd) < 1e-9
    assert gen.jacobian(q.reshape(7, 1, robot.n)).shape == (7, 1, 6, robot.n)
