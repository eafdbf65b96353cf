"""The lecture's multibody vocabulary (derive/dynamics/screws.py): the dyads, the momentum
screw and the power against hand-written numbers, and the compact Newton-Euler equations
along true rigid-body motions computed without them: a free symmetric top in closed form,
and the links of the Puma 560 driven through Pinocchio's RNEA."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from eomgen import load_robot
from eomgen.derive.dynamics import screws


def _residual(I, m, omega, cdot, omegad, cddot, w_working, w_constraint, flip=1):
    """screws.newton_euler_residual of numpy arrays (base-frame axes), as a (6,) array;
    flip=-1 reverses the W M t term."""
    M = screws.inertia_dyad(sp.Matrix(I), m)
    W = flip * screws.angular_velocity_dyad(sp.Matrix(omega))
    t, tdot = screws.twist(sp.Matrix(omega), sp.Matrix(cdot)), screws.twist(sp.Matrix(omegad), sp.Matrix(cddot))
    return np.array(screws.newton_euler_residual(M, W, t, tdot, sp.Matrix(w_working), sp.Matrix(w_constraint)),
                    float).ravel()


def test_dyads_momentum_and_power_by_hand():
    """Integers worked by hand: I = [[2, 1, 0], [1, 3, 0], [0, 0, 4]], m = 5,
    t = (omega; cdot) = (1, 2, 3; 4, 5, 6), w = (n; f) = (7, 8, 9; -1, 0, 2):
    I omega = (4, 7, 12), m cdot = (20, 25, 30), omega x I omega = (3, 0, -1),
    omega . n + cdot . f = 50 + 8 = 58."""
    I = sp.Matrix([[2, 1, 0], [1, 3, 0], [0, 0, 4]])
    M = screws.inertia_dyad(I, 5)
    assert M == sp.Matrix([[2, 1, 0, 0, 0, 0], [1, 3, 0, 0, 0, 0], [0, 0, 4, 0, 0, 0],
                           [0, 0, 0, 5, 0, 0], [0, 0, 0, 0, 5, 0], [0, 0, 0, 0, 0, 5]])
    W = screws.angular_velocity_dyad(sp.Matrix([1, 2, 3]))
    assert W == sp.Matrix([[0, -3, 2, 0, 0, 0], [3, 0, -1, 0, 0, 0], [-2, 1, 0, 0, 0, 0],
                           [0] * 6, [0] * 6, [0] * 6])
    t = screws.twist(sp.Matrix([1, 2, 3]), sp.Matrix([4, 5, 6]))
    mu = screws.momentum(M, t)
    assert mu == sp.Matrix([4, 7, 12, 20, 25, 30])
    assert W * mu == sp.Matrix([3, 0, -1, 0, 0, 0])
    w = screws.wrench(sp.Matrix([7, 8, 9]), sp.Matrix([-1, 0, 2]))
    assert screws.power(t, w) == 58
    assert screws.power(t, screws.wrench(sp.zeros(3, 1), sp.Matrix([0, 0, 1]))) == 6   # cdot . f only


def test_newton_euler_residual_along_a_free_symmetric_top():
    """A body with principal moments (I1, I1, I3) thrown in gravity: its mass centre flies on
    the parabola c = c0 + v0 t + g t^2/2, and torque-free it turns as R(t) = Rz(rate t)
    Rx(tilt) Rz(spin t), spin = (I1 - I3) rate cos(tilt) / I3 (steady precession, angular
    momentum I1 rate z fixed), with omega = rate z + spin e3, omegadot = spin rate z x e3,
    e3 = R z. The closed form is checked against finite differences of R (Rdot R^T = [omega x])
    and of omega; the residual with w^W = (0; m g) vanishes, and does not when the W M t term
    has the wrong sign or gravity is left out."""
    Rz = lambda a: np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])  # noqa: E731
    Rx = lambda a: np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])  # noqa: E731
    m, I1, I3, rate, tilt = 2.0, 0.3, 0.5, 2.0, 0.7
    spin = (I1 - I3) * rate * np.cos(tilt) / I3
    g, v0, z = np.array([0, 0, -9.81]), np.array([1.0, -0.5, 2.0]), np.array([0, 0, 1.0])
    R = lambda t: Rz(rate * t) @ Rx(tilt) @ Rz(spin * t)  # noqa: E731
    omega = lambda t: rate * z + spin * R(t) @ z  # noqa: E731
    gravity, h = np.r_[0, 0, 0, m * g], 1e-6
    for t in (0.0, 0.4, 1.3):
        omegad = spin * rate * np.cross(z, R(t) @ z)
        Rdot = (R(t + h) - R(t - h)) / (2 * h)
        assert np.abs(Rdot @ R(t).T - np.array(screws.cross_matrix(sp.Matrix(omega(t))), float)).max() < 1e-9
        assert np.abs((omega(t + h) - omega(t - h)) / (2 * h) - omegad).max() < 1e-9
        I = R(t) @ np.diag([I1, I1, I3]) @ R(t).T
        assert np.allclose(I @ omega(t), I1 * rate * z, rtol=0, atol=1e-14)
        state = (I, m, omega(t), v0 + g * t, omegad, g)
        assert np.abs(_residual(*state, gravity, np.zeros(6))).max() < 1e-13
        assert np.abs(_residual(*state, gravity, np.zeros(6), flip=-1)).max() > 0.3
        assert np.abs(_residual(*state, np.zeros(6), np.zeros(6))).max() > 10


@pytest.mark.pinocchio
def test_newton_euler_residual_on_the_links_of_the_puma_against_pinocchio():
    """Each link of the Puma 560 at a seeded state, everything from Pinocchio: twist and twist
    rate of its mass centre (data.v, data.a after forwardKinematics), inertia (model.inertias),
    and the wrenches of its two joints (data.f after rnea, the child's with a minus sign),
    carried to the mass centre in base-frame axes. The residual with gravity as w^W and the
    joints' wrenches as w^C vanishes, and does not with the wrong sign of W M t; the power of
    joint j's wrench on link j's twist relative to link j-1 is tau_j qd_j."""
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.verify.pinocchio_model import build
    pm, data, _ = build(load_robot("puma560"), {})
    q, qd, qdd = np.random.default_rng(59).uniform(-1.5, 1.5, (3, 6))
    tau = pin.rnea(pm, data, q, qd, qdd)
    pin.forwardKinematics(pm, data, q, qd, qdd)          # data.v, data.a (rnea leaves data.f)
    flipped = 0.0
    for j in range(1, 7):
        Y, X = pm.inertias[j], data.oMi[j]
        R, c = X.rotation, X.act(Y.lever)
        v, a = data.v[j], data.a[j]
        omega, cdot_local = R @ v.angular, v.linear + np.cross(v.angular, Y.lever)
        cddot = R @ (a.linear + np.cross(a.angular, Y.lever) + np.cross(v.angular, cdot_local))
        joints = [np.zeros(6)] * 2                         # joints j and j + 1, about c
        for k in range(j, min(j + 2, 7)):
            f = data.oMi[k].act(data.f[k])                 # world axes, moment about the origin
            joints[k - j] = np.r_[f.angular - np.cross(c, f.linear), f.linear]
        w_c = joints[0] - joints[1]
        state = (R @ Y.inertia @ R.T, Y.mass, omega, R @ cdot_local, R @ a.angular, cddot)
        gravity = np.r_[0, 0, 0, Y.mass * pm.gravity.linear]
        assert np.abs(_residual(*state, gravity, w_c)).max() < 1e-12 * max(1.0, np.abs(w_c).max())
        flipped = max(flipped, np.abs(_residual(*state, gravity, w_c, flip=-1)).max())
        e, o = R[:, 2], X.translation                        # joint j: about z of Pinocchio's joint frame
        relative = screws.twist(sp.Matrix(e * qd[j - 1]), sp.Matrix(np.cross(e * qd[j - 1], c - o)))
        power = screws.power(relative, screws.wrench(sp.Matrix(joints[0][:3]), sp.Matrix(joints[0][3:])))
        assert float(power) == pytest.approx(tau[j - 1] * qd[j - 1], rel=1e-12, abs=1e-12)
    assert flipped > 0.5
