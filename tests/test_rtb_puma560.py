"""The Robotics Toolbox for Python's own Puma 560 test values, from the bundled table.

Expected values: petercorke/robotics-toolbox-python, tests/test_DHRobot.py (test_inertia,
test_gravload, test_rne, test_accel, test_coriolis), all at the configuration
qn = [0, pi/4, pi, 0, pi/4, 0], to the toolbox's 4 decimals. The toolbox's inertia and
rne include motor inertia (Jm G^2) and friction, as ours do.
"""

from __future__ import annotations

import numpy as np
import pytest

QN = np.array([0, np.pi / 4, np.pi, 0, np.pi / 4, 0])
Z, O = np.zeros(6), np.ones(6)


@pytest.fixture
def puma(zoo_module):
    return zoo_module("puma560")


def test_inertia(puma):
    Ir = [[3.6594, -0.4044, 0.1006, -0.0025, 0.0000, -0.0000],
          [-0.4044, 4.4137, 0.3509, 0.0000, 0.0024, 0.0000],
          [0.1006, 0.3509, 0.9378, 0.0000, 0.0015, 0.0000],
          [-0.0025, 0.0000, 0.0000, 0.1925, 0.0000, 0.0000],
          [0.0000, 0.0024, 0.0015, 0.0000, 0.1713, 0.0000],
          [-0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941]]
    np.testing.assert_array_almost_equal(puma.M(QN), Ir, decimal=4)


def test_gravload(puma):
    np.testing.assert_array_almost_equal(puma.gravity(QN), [-0.0000, 31.6399, 6.0351, 0.0000, 0.0283, 0],
                                         decimal=4)


@pytest.mark.parametrize("qd, qdd, expected", [
    (Z, Z, [-0.0000, 31.6399, 6.0351, 0.0000, 0.0283, 0]),
    (Z, O, [3.35311, 36.0025, 7.42596, 0.190043, 0.203441, 0.194133]),
    (O, O, [32.4952, 60.867, 17.7436, 1.45452, 1.29911, 0.713781]),
    (O, Z, [29.1421, 56.5044, 16.3528, 1.26448, 1.12392, 0.519648]),
])
def test_rne(puma, qd, qdd, expected):
    np.testing.assert_array_almost_equal(puma.inverse_dynamics(QN, qd, qdd), expected, decimal=4)


def test_accel(puma):
    qd = [0.1, 0.2, 0.8, 0.2, 0.5, 1.0]
    torque = [1.0, 3.2, 1.8, 0.1, 0.7, 4.6]
    res = [-7.4102, -9.8432, -10.9694, -4.4314, -0.9881, 21.0228]
    np.testing.assert_array_almost_equal(puma.forward_dynamics(QN, qd, torque), res, decimal=4)


def test_coriolis(puma):
    Cr = [[-0.1735, -2.0494, -0.1178, -0.0002, -0.0045, 0.0001],
          [0.6274, 1.1572, 1.9287, -0.0015, -0.0003, -0.0000],
          [-0.3608, -0.7734, -0.0018, -0.0009, -0.0064, -0.0000],
          [0.0011, 0.0005, -0.0001, 0.0002, 0.0002, -0.0001],
          [-0.0002, 0.0028, 0.0046, -0.0002, -0.0000, -0.0000],
          [0.0001, 0.0000, 0.0000, 0.0000, 0.0000, 0]]
    np.testing.assert_array_almost_equal(puma.coriolis(QN, [1, 2, 3, 1, 2, 3]), Cr, decimal=4)
