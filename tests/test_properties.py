"""Physical properties of the generated models and finite-difference checks."""

from __future__ import annotations

import numpy as np

from eomgen.derive.verify.numeric import NumericRobot
from tests.conftest import rel, states

H = 1e-6


def fd(f, x, v):
    return (f(x + H * v) - f(x - H * v)) / (2 * H)


def test_mass_matrix_symmetric_positive_definite(robot, zoo_module):
    gen = zoo_module(robot.name)
    for q in states(robot)[0]:
        M = gen.M(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_mdot_minus_2c_is_skew(robot, zoo_module):
    gen = zoo_module(robot.name)
    for q, qd, _ in zip(*states(robot, seed=3)):
        N = gen.Mdot(q, qd) - 2 * gen.coriolis(q, qd)
        assert np.abs(N + N.T).max() < 1e-10 * max(1.0, np.abs(N).max())


def test_christoffel_form_from_finite_differences(robot, zoo_module):
    """C_kj = sum_i Gamma_ijk qd_i with Gamma from finite differences of the numpy CRBA."""
    gen = zoo_module(robot.name)
    num = NumericRobot(robot)
    n = robot.n
    q, qd, _ = states(robot, count=2, seed=4)
    for x, v in zip(q, qd):
        dM = [fd(num.M, x, e) for e in np.eye(n)]                   # dM[i] = dM/dq_i
        C = np.zeros((n, n))
        for k in range(n):
            for j in range(n):
                C[k, j] = 0.5 * sum((dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * v[i]
                                    for i in range(n))
        assert rel(gen.coriolis(x, v), C) < 1e-6


def test_derivatives_against_finite_differences(robot, zoo_module):
    gen = zoo_module(robot.name)
    num = NumericRobot(robot)
    for q, qd, _ in zip(*states(robot, seed=5)):
        assert rel(gen.Mdot(q, qd), fd(num.M, q, qd)) < 1e-6
        assert rel(gen.jacobian_dot(q, qd), fd(num.jacobian, q, qd)) < 1e-6
        dT = [fd(lambda y: num.kinetic_energy(y, qd), q, e) for e in np.eye(robot.n)]
        assert rel(gen.dTdq(q, qd), dT) < 1e-6
        dV = [fd(num.potential_energy, q, e) for e in np.eye(robot.n)]
        assert rel(gen.gravity(q), dV) < 1e-6


def test_power_balance(robot, zoo_module):
    """(tau - friction) . qd = dE/dt along q(t) = q + t qd + t^2/2 qdd, E = T + V."""
    gen = zoo_module(robot.name)
    for q, qd, qdd in zip(*states(robot, seed=6)):
        def energy(t):
            x, v = q + t * qd + 0.5 * t * t * qdd, qd + t * qdd
            return gen.kinetic_energy(x, v) + gen.potential_energy(x)
        dE = (energy(H) - energy(-H)) / (2 * H)
        power = (gen.inverse_dynamics(q, qd, qdd) - gen.friction(qd)) @ qd
        assert abs(power - dE) < 1e-6 * max(1.0, abs(dE))


def test_argument_checks(zoo_module):
    gen = zoo_module("puma560")
    try:
        gen.M([0.0] * 5)
    except ValueError as exc:
        assert "M: q must have shape (..., 6), got (5,)" in str(exc)
    else:
        raise AssertionError("a wrong shape was accepted")
    assert gen.M(np.zeros(6, dtype=np.int32)).dtype == np.float64
    assert gen.M(list(range(6))).shape == (6, 6)


def test_nan_in_nan_out(zoo_module):
    """Documented: NaN in a state gives NaN out, no exception."""
    gen = zoo_module("puma560")
    out = gen.inverse_dynamics([np.nan] * 6, [0.0] * 6, [0.0] * 6)
    assert np.isnan(out).all()
