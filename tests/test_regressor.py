"""--regressor: Y pi = tau and Y_b pi_b = tau against Pinocchio, Y as a linear map against
Pinocchio's computeJointTorqueRegressor, the number of base parameters against the
published one, and the README's identification example. --base-parameters:
inverse_dynamics_base against the numpy reference of robots with other inertias."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from eomgen import load_robot
from eomgen.derive.export import generate, load
from eomgen.derive.model import derive_model
from eomgen.derive.verify.numeric import NumericRobot
from eomgen.derive.tables.robot import parse_table
from tests.conftest import rel, states
from tests.test_newton_euler import random_table

CASES = ["puma560", "stanford", "random-modified-2", "random-standard-3"]


def _robot(name):
    if name.startswith("random-"):
        _, conv, seed = name.split("-")
        return parse_table(random_table(int(seed), conv, 5).encode(), f"{name}.toml", suffix=".toml")
    return load_robot(name)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    cache = {}

    def get(name):
        if name not in cache:
            robot = _robot(name)
            model = derive_model(robot, base_parameters=True)
            folder, _ = generate(robot, tmp_path_factory.mktemp(name), model=model, backend="numpy")
            cache[name] = robot, load(folder, backend="numpy")
        return cache[name]
    return get


@pytest.mark.parametrize("name", CASES)
def test_regressor_times_parameters_is_tau(name, generated):
    robot, gen = generated(name)
    num = NumericRobot(robot)
    p, b = len(gen.parameter_names), len(gen.base_parameter_names)
    assert gen.regressor(np.zeros(robot.n), np.zeros(robot.n), np.zeros(robot.n)).shape == (robot.n, p)
    q, qd, qdd = states(robot, count=4, seed=61)
    Y, Yb = gen.regressor(q, qd, qdd), gen.base_regressor(q, qd, qdd)     # batch
    assert Y.shape == (4, robot.n, p) and Yb.shape == (4, robot.n, b)
    for k in range(4):
        want = num.rnea(q[k], qd[k], qdd[k])
        assert rel(Y[k] @ np.array(gen.inertial_parameters), want) < 1e-12
        assert rel(Yb[k] @ np.array(gen.base_parameters), want) < 1e-12
    # b is the numerical rank of Y stacked over many states (here other ones than the
    # derivation used)
    q, qd, qdd = states(robot, count=40, seed=62)
    W = gen.regressor(q, qd, qdd).reshape(-1, p)
    assert np.linalg.matrix_rank(W, tol=1e-8 * np.abs(W).max()) == b
    Wb = gen.base_regressor(q, qd, qdd).reshape(-1, b)
    assert np.linalg.matrix_rank(Wb, tol=1e-8 * np.abs(Wb).max()) == b


@pytest.mark.pinocchio
@pytest.mark.parametrize("name", CASES)
def test_regressor_against_pinocchio(name, generated):
    """For random parameters (not the table's), Y_ours pi = Y_pinocchio pi_pin, with
    pi_pin the same bodies' parameters in Pinocchio's joint frames and order
    [m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]."""
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.verify.pinocchio_model import build
    robot, gen = generated(name)
    pm, data, _ = build(robot, {})
    n = robot.n
    rng = np.random.default_rng(63)
    pi = rng.normal(size=len(gen.parameter_names))
    pi[10 * n:] = 0                           # rigid-body parameters only
    pi_pin = []
    for i in range(n):
        m, mx, my, mz, xx, xy, xz, yy, yz, zz = pi[10 * i: 10 * i + 10]
        body = pin.Inertia.FromDynamicParameters(np.array([m, mx, my, mz, xx, xy, yy, xz, yz, zz]))
        # the DH frame {i} within Pinocchio's joint i (see derive/verify/pinocchio_model.py)
        placement = _body_placement(robot, i, pin)
        pi_pin.append(body.se3Action(placement).toDynamicParameters())
    pi_pin = np.concatenate(pi_pin)
    for x, v, a in zip(*states(robot, count=3, seed=64)):
        Ypin = pin.computeJointTorqueRegressor(pm, data, x, v, a)
        assert rel(gen.regressor(x, v, a)[:, :10 * n] @ pi[:10 * n], Ypin @ pi_pin) < 1e-10


def _body_placement(robot, i, pin):
    from eomgen.derive.verify.pinocchio_model import _dh
    num = NumericRobot(robot)
    a, alpha, d, theta = num.geometry[i]
    if not num.standard:
        return pin.SE3.Identity()
    Rz, Rx = _dh(a, alpha, d, theta)
    return pin.SE3(Rz @ Rx, Rz @ np.array([a, 0.0, d]))


def test_puma560_has_36_base_inertial_parameters(generated):
    """Gautier (1990) and Khalil & Dombre: 36 base inertial parameters for the Puma 560;
    its motors add Jm3..Jm6 (Jm1, Jm2 fold into inertias), friction 18 columns."""
    _, gen = generated("puma560")
    names = gen.base_parameter_names
    drive = [s for s in names if s.split()[0].rstrip("0123456789") in ("Jm", "B", "Tcp", "Tcn")]
    assert len(names) - len(drive) == 36
    assert len(drive) == 4 + 6 + 12
    # a classical grouping: Izz6 alone, Iyy5 + Iyy6 together, Ixx6 - Iyy6
    assert {"Izz6", "Iyy5 + Iyy6", "Ixx6 - Iyy6"} <= set(names)


def test_identification_example(generated):
    """The README's example: least squares on noisy torques along one trajectory,
    then the torques of another trajectory predicted from the identified pi_b."""
    robot, puma = generated("puma560")
    rng = np.random.default_rng(65)
    t = np.linspace(0, 10, 1000)[:, None, None]
    k = np.arange(1, 6)[None, None, :]                   # 5 harmonics of 0.1 Hz

    def trajectory():
        """A Fourier-series excitation: every joint, five harmonics, random phases."""
        amp = rng.uniform(0.2, 0.8, (1, 6, 5)) / k
        ph = rng.uniform(0, 2 * np.pi, (1, 6, 5))
        w = 2 * np.pi * 0.1 * k
        s, c = np.sin(w * t + ph), np.cos(w * t + ph)
        return ((amp * s).sum(-1), (amp * w * c).sum(-1), (-amp * w * w * s).sum(-1))
    q, qd, qdd = trajectory()
    tau = puma.inverse_dynamics(q, qd, qdd)
    measured = tau + rng.normal(scale=0.01 * np.abs(tau).max(), size=tau.shape)   # 1 % noise
    Yb = puma.base_regressor(q, qd, qdd).reshape(-1, len(puma.base_parameters))
    pi_b = np.linalg.lstsq(Yb, measured.ravel(), rcond=None)[0]
    q2, qd2, qdd2 = trajectory()
    predicted = puma.base_regressor(q2, qd2, qdd2) @ pi_b
    actual = puma.inverse_dynamics(q2, qd2, qdd2)
    assert np.sqrt(np.mean((predicted - actual) ** 2)) < 0.01 * np.abs(actual).max()


def _other_inertia(robot, seed):
    """`robot` with other masses, centres of mass, inertias (positive definite) and drive
    parameters; zeros of the drives stay zero (they decide which columns exist)."""
    rng = np.random.default_rng(seed)
    links = []
    for link in robot.links:
        d, p = rng.uniform(0.06, 0.1, 3), rng.uniform(-0.01, 0.01, 3)
        def f(x):           # a Link holds SymPy numbers
            return sp.Float(x)

        def scaled(x):      # an exact zero stays one (sympy: Float(0.0) != 0)
            return x if x == 0 else f(float(x) * rng.uniform(0.5, 1.5))
        links.append(dataclasses.replace(
            link, mass=f(float(link.mass) * rng.uniform(0.5, 1.5) + rng.uniform(0.1, 1.0)),
            com=tuple(f(float(c) + rng.uniform(-0.05, 0.05)) for c in link.com),
            inertia=tuple(map(f, (*d, *p))),
            motor_inertia=scaled(link.motor_inertia), viscous=scaled(link.viscous),
            coulomb=tuple(scaled(c) for c in link.coulomb)))
    return dataclasses.replace(robot, links=tuple(links))


@pytest.mark.parametrize("name", CASES)
def test_inverse_dynamics_base(name, generated):
    """tau(q, qd, qdd, pi_b) at the table's base parameters is the numpy RNEA; at the base
    parameters of a robot of the same geometry with other inertias (found by a second
    derivation's QR) it is that robot's numpy RNEA, motors and friction included; every
    other pi_b gives Y_b pi_b. Single states and batches."""
    robot, gen = generated(name)
    n, b = robot.n, len(gen.base_parameters)
    q, qd, qdd = states(robot, count=4, seed=66)
    got = gen.inverse_dynamics_base(q, qd, qdd, np.array(gen.base_parameters))
    assert got.shape == (4, n)
    num = NumericRobot(robot)
    for k in range(4):
        assert rel(got[k], num.rnea(q[k], qd[k], qdd[k])) < 1e-12
    other = _other_inertia(robot, 67)
    reg = derive_model(other, regressor=True).regressor
    assert reg.base_names == gen.base_parameter_names       # the same combinations
    num = NumericRobot(other)
    for k in range(4):
        single = gen.inverse_dynamics_base(q[k], qd[k], qdd[k], np.array(reg.base_values))
        assert rel(single, num.rnea(q[k], qd[k], qdd[k])) < 1e-12
    pb = np.random.default_rng(68).normal(size=(4, b))
    Yb = gen.base_regressor(q, qd, qdd)
    assert rel(gen.inverse_dynamics_base(q, qd, qdd, pb), np.einsum("knb,kb->kn", Yb, pb)) < 1e-12


def test_inverse_dynamics_base_operations():
    """Fewer operations than tau on the symbolic-inertia parameters (the regrouped ones,
    all 10 n nonzero)."""
    from eomgen.derive.export import model_ops
    robot = _robot("random-standard-3")
    model = derive_model(robot, base_parameters=True)
    ops, _ = model_ops(model)
    full, _ = model_ops(derive_model(robot, symbolic_inertia=True))
    assert ops["inverse_dynamics_base"].total < full["inverse_dynamics"].total


def test_c_regressor_and_inverse_dynamics_base(tmp_path):
    """The C backend's regressor, base_regressor and inverse_dynamics_base, on one state
    and on a batch past two SIMD blocks (with a broadcast pi_b and one per state), against
    the numeric RNEA of the table and Y_b pi_b: motors and friction included."""
    from eomgen.codegen.emit_c import LANES
    robot = load_robot(str(Path(__file__).parent / "data" / "friction2r.toml"))
    model = derive_model(robot, base_parameters=True)
    folder, _ = generate(robot, tmp_path, model=model, backend="numpy,c")
    gen = load(folder, backend="c")
    assert gen.__name__.startswith("_eomgen_")          # the extension, not numpy
    num = NumericRobot(robot)
    count = 2 * LANES + 3
    q, qd, qdd = states(robot, count=count, seed=69)
    qd[3, 0] = 0.0                                      # Coulomb friction at rest on joint 1
    pi, pb = np.array(gen.inertial_parameters), np.array(gen.base_parameters)
    want = np.array([num.rnea(*x) for x in zip(q, qd, qdd)])
    Y, Yb = gen.regressor(q, qd, qdd), gen.base_regressor(q, qd, qdd)
    assert rel(Y @ pi, want) < 1e-12 and rel(Yb @ pb, want) < 1e-12
    assert rel(gen.inverse_dynamics_base(q, qd, qdd, pb), want) < 1e-12          # broadcast
    assert rel(gen.inverse_dynamics_base(q[5], qd[5], qdd[5], pb), want[5]) < 1e-12
    other = np.random.default_rng(70).normal(size=(count, len(pb)))
    assert rel(gen.inverse_dynamics_base(q, qd, qdd, other),
               np.einsum("knb,kb->kn", Yb, other)) < 1e-12
