"""--symbolic-inertia: the barycentric parameters, the generated module that takes them,
and the faster derivation against the previous (Lagrange, Jacobian M) one."""

from __future__ import annotations

import numpy as np
import pytest

from eomgen import TableError, load_robot
from eomgen.derive.core import inertia
from eomgen.derive.core.evaluate import Evaluator, state_values
from eomgen.derive.export import generate, load
from eomgen.derive.model import derive_model
from eomgen.derive.tables.robot import parse_table
from tests.conftest import ZOO, rel, states


@pytest.fixture(scope="module")
def puma_symbolic(tmp_path_factory):
    robot = load_robot("puma560")
    model = derive_model(robot, symbolic_inertia=True)
    folder, _ = generate(robot, tmp_path_factory.mktemp("si"), model=model, backend="numpy")
    return robot, load(folder, backend="numpy")


def test_parameters_by_hand():
    """Parallel-axis theorem on a link whose numbers are easy to check by hand."""
    table = b"""name = "one"
convention = "standard"
[[links]]
joint = "revolute"
a = 1.0
alpha = 0.0
d = 0.0
mass = 2.0
com = [0.5, 0.0, 0.25]
inertia = [1.0, 2.0, 3.0, 0.0, 0.0, 0.0]
"""
    robot = parse_table(table, "one.toml", suffix=".toml")
    v = inertia.values(robot)
    # h = m c; I_o = I_c + m (|c|^2 1 - c c^T)
    assert (v["m1"], v["mx1"], v["my1"], v["mz1"]) == (2.0, 1.0, 0.0, 0.5)
    assert v["Ixx1"] == pytest.approx(1.0 + 2 * 0.0625)
    assert v["Iyy1"] == pytest.approx(2.0 + 2 * (0.25 + 0.0625))
    assert v["Izz1"] == pytest.approx(3.0 + 2 * 0.25)
    assert v["Ixz1"] == pytest.approx(-2 * 0.5 * 0.25)
    assert v["Ixy1"] == v["Iyz1"] == 0.0


def test_symbolic_module_with_table_values_is_the_numeric_one(puma_symbolic, zoo_module):
    robot, gen = puma_symbolic
    num = zoo_module("puma560")
    assert gen.param_names == inertia.parameter_names(robot)
    pi = np.array([inertia.values(robot)[p] for p in gen.param_names])
    q, qd, qdd = states(robot, count=6, seed=31)
    assert rel(gen.M(q, pi), num.M(q)) < 1e-12
    assert rel(gen.inverse_dynamics(q, qd, qdd, pi), num.inverse_dynamics(q, qd, qdd)) < 1e-12
    assert rel(gen.coriolis(q, qd, pi), num.coriolis(q, qd)) < 1e-12
    assert rel(gen.gravity(q, pi), num.gravity(q)) < 1e-12
    assert rel(gen.potential_energy(q, pi), num.potential_energy(q)) < 1e-12


def test_rigid_body_dynamics_is_linear_in_the_parameters(puma_symbolic):
    """tau - (motor and friction terms, which do not depend on pi) is linear in pi."""
    robot, gen = puma_symbolic
    q, qd, qdd = (x[0] for x in states(robot, count=1, seed=32))
    rng = np.random.default_rng(33)
    a, b = rng.normal(size=(2, len(gen.param_names)))
    zero = np.zeros(len(gen.param_names))

    def rigid(p):
        return gen.inverse_dynamics(q, qd, qdd, p) - gen.inverse_dynamics(q, qd, qdd, zero)
    assert rel(rigid(2 * a - 3 * b), 2 * rigid(a) - 3 * rigid(b)) < 1e-12


def test_clash_with_a_table_symbol():
    table = b"""name = "clash"
convention = "standard"
[[links]]
joint = "revolute"
a = "m1"
alpha = 0.0
d = 0.0
mass = 1.0
"""
    robot = parse_table(table, "clash.toml", suffix=".toml")
    with pytest.raises(TableError, match="'m1' is also the name of an inertial parameter"):
        derive_model(robot, symbolic_inertia=True)


def _slow(name):
    return pytest.param(name, marks=pytest.mark.slow) if load_robot(name).n >= 6 else name


@pytest.mark.parametrize("name", [_slow(n) for n in ZOO])
def test_faster_path_gives_the_previous_numbers(name):
    """Newton-Euler tau, CRBA M and forward-mode Mdot against the earlier derivation
    (M from the link Jacobians, Mdot = sum_k qd_k dM/dq_k, tau in the Lagrange form),
    both evaluated from their symbolic programs."""
    robot = load_robot(name)
    new, old = derive_model(robot), derive_model(robot, mass="jacobian")
    q, qd, qdd = states(robot, count=2, seed=34)
    for x, v, a in zip(q, qd, qdd):
        values = state_values(robot.n, x, v, a)
        e_new = Evaluator(values, new.program.definitions)
        e_old = Evaluator(values, old.program.definitions)
        for quantity in ("M", "Mdot", "C", "dTdq", "dVdq"):
            assert rel(e_new.matrix(getattr(new, quantity)), e_old.matrix(getattr(old, quantity))) < 1e-12, quantity
        assert rel(e_new.matrix(new.rnea_tau), e_old.matrix(old.tau)) < 1e-12
        assert rel(e_new(new.V), e_old(old.V)) < 1e-12


def test_operation_goals_of_the_puma560():
    """Issue 4's goals for the Puma 560 with all 60 inertial parameters symbolic:
    inverse_dynamics <= 700 and M <= 600 operations after CSE (SymPyBotics: 966 and 778),
    motors and friction included; with numeric parameters, fewer still."""
    from eomgen.derive.export import lower_model
    robot = load_robot("puma560")
    symbolic = lower_model(derive_model(robot, symbolic_inertia=True))
    numeric = lower_model(derive_model(robot))
    assert symbolic["inverse_dynamics"].ops.total <= 700      # 662 when written
    assert symbolic["M"].ops.total <= 600                     # 505
    for f in ("M", "inverse_dynamics"):
        assert numeric[f].ops.total < symbolic[f].ops.total
