"""Exact symbolic results: the planar 2R arm against its textbook closed form, written out
by hand here (e.g. Spong, Hutchinson & Vidyasagar, "Robot Modeling and Control", 7.4.2)."""

from __future__ import annotations

import numpy as np
import sympy as sp

from eomgen import load_robot
from eomgen.derive import symbols as S
from eomgen.derive.core.calculus import Derivative
from eomgen.derive.model import derive_model
from tests.conftest import REPO

TABLE = REPO / "tests" / "data" / "planar2r_symbolic.toml"


def _trig(model, expr):
    n = model.robot.n
    q, _, _ = S.joint_symbols(n)
    s, c = S.trig_atoms(n)
    e = model.program.inline(expr)
    return e.xreplace({**{s[i]: sp.sin(q[i]) for i in range(n)},
                       **{c[i]: sp.cos(q[i]) for i in range(n)}})


def _zero(e):
    return sp.simplify(sp.expand_trig(sp.expand(e))) == 0


def test_planar2r_closed_form():
    robot = load_robot(TABLE)
    assert robot.params == ("g", "l1", "m1", "lc1", "I1", "l2", "m2", "lc2", "I2")
    model = derive_model(robot)
    g, l1, m1, lc1, I1, l2, m2, lc2, I2 = sp.symbols("g l1 m1 lc1 I1 l2 m2 lc2 I2", real=True)
    (q1, q2), (qd1, qd2), _ = S.joint_symbols(2)
    M = sp.Matrix([
        [m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(q2)) + I1 + I2,
         m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2],
        [m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2, m2 * lc2**2 + I2]])
    h = -m2 * l1 * lc2 * sp.sin(q2)
    C = sp.Matrix([[h * qd2, h * (qd1 + qd2)], [-h * qd1, 0]])
    grav = sp.Matrix([(m1 * lc1 + m2 * l1) * g * sp.cos(q1) + m2 * lc2 * g * sp.cos(q1 + q2),
                      m2 * lc2 * g * sp.cos(q1 + q2)])
    for k in range(4):
        assert _zero(_trig(model, model.M[k]) - M[k]), f"M entry {k}"
        assert _zero(_trig(model, model.C[k]) - C[k]), f"C entry {k}"
    for k in range(2):
        assert _zero(_trig(model, model.dVdq[k]) - grav[k]), f"gravity entry {k}"
    Mdot = M.diff(q1) * qd1 + M.diff(q2) * qd2
    for k in range(4):
        assert _zero(_trig(model, model.Mdot[k]) - Mdot[k]), f"Mdot entry {k}"


def test_chain_rule_derivative_matches_sympy_diff():
    x, y, a = sp.symbols("x y a", real=True)
    e = (x**3 * y + a * x) * (y - 2) ** 2 / 7 + sp.cos(a) * x
    d = Derivative({x: sp.S.One})
    assert sp.expand(d(e) - sp.diff(e, x)) == 0
    # chain rule through atoms: d/dt with x' = y, y' = -x
    dt = Derivative({x: y, y: -x})
    assert sp.expand(dt(e) - (sp.diff(e, x) * y - sp.diff(e, y) * x)) == 0


def test_symbolic_table_generates_params_api(tmp_path):
    """A table with symbols gives functions taking `params`, matching the numpy reference."""
    from eomgen.derive.export import generate, load
    from eomgen.derive.verify.numeric import NumericRobot
    robot = load_robot(TABLE)
    folder, _ = generate(robot, tmp_path)
    gen = load(folder)
    assert gen.param_names == robot.params
    values = dict(zip(robot.params, [9.81, 1.1, 2.0, 0.4, 0.05, 0.8, 1.5, 0.35, 0.03]))
    p = np.array([values[k] for k in robot.params])
    num = NumericRobot(robot, values)
    q, qd, qdd = np.array([0.3, -0.7]), np.array([1.2, 0.4]), np.array([-0.5, 2.0])
    np.testing.assert_allclose(gen.M(q, p), num.M(q), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(gen.inverse_dynamics(q, qd, qdd, p), num.rnea(q, qd, qdd),
                               rtol=1e-12)
    # params broadcast against a batch of states
    assert gen.M(np.zeros((4, 2)), p).shape == (4, 2, 2)


def test_lecture_steps_for_the_planar_2r_arm():
    """`eomgen show --steps`: each step of the lecture's example against the closed form
    written out by hand (angles relative, gravity along -y0)."""
    from eomgen.derive.present.steps import steps
    robot = load_robot(TABLE)
    model = derive_model(robot)
    g, l1, m1, lc1, I1, l2, m2, lc2, I2 = sp.symbols("g l1 m1 lc1 I1 l2 m2 lc2 I2", real=True)
    (q1, q2), (qd1, qd2), (qdd1, qdd2) = S.joint_symbols(2)
    s1, c1, s12, c12 = sp.sin(q1), sp.cos(q1), sp.sin(q1 + q2), sp.cos(q1 + q2)
    w12 = qd1 + qd2
    cdot1 = sp.Matrix([-lc1 * s1 * qd1, lc1 * c1 * qd1, 0])
    cdot2 = sp.Matrix([-l1 * s1 * qd1 - lc2 * s12 * w12, l1 * c1 * qd1 + lc2 * c12 * w12, 0])
    T = (m1 * lc1**2 * qd1**2 + I1 * qd1**2 + I2 * w12**2
         + m2 * (l1**2 * qd1**2 + lc2**2 * w12**2 + 2 * l1 * lc2 * sp.cos(q2) * qd1 * w12)) / 2
    V = g * (m1 * lc1 * s1 + m2 * (l1 * s1 + lc2 * s12))
    dTdq = sp.Matrix([0, -m2 * l1 * lc2 * sp.sin(q2) * qd1 * w12])
    M = sp.Matrix([[sp.diff(T, a, b) for b in (qd1, qd2)] for a in (qd1, qd2)])
    Mdot = M.diff(q2) * qd2
    dVdq = sp.Matrix([sp.diff(V, q1), sp.diff(V, q2)])
    v, a = sp.Matrix([qd1, qd2]), sp.Matrix([qdd1, qdd2])
    eom = M * a + Mdot * v - dTdq + dVdq
    zero = sp.zeros(2, 1)
    want = [sp.Matrix([0, 0, qd1]), sp.Matrix([0, 0, w12]), cdot1, cdot2,
            cdot1.dot(cdot1), cdot2.dot(cdot2), T, M, V, T - V, M * v, Mdot, M * a + Mdot * v,
            dTdq, dVdq, sp.S.Zero, zero, None, eom]
    got = steps(model)
    assert [t.split(")")[0] for t, _ in got] == [
        "1", "1", "2", "2", "3", "3", "4", "   generalized inertia matrix M = ∂²T/∂q̇²", "5",
        "6", "7", "8", "9", "10", "11", "12", "13", "14", "15"]
    for (title, value), expected in zip(got, want):
        if expected is None:        # the power tau^T qd
            tau1, tau2 = sp.symbols("tau1 tau2", real=True)
            assert sp.expand(value - tau1 * qd1 - tau2 * qd2) == 0
            continue
        diff = sp.Matrix(value) - sp.Matrix(expected) if isinstance(expected, sp.MatrixBase) \
            else sp.Matrix([value - expected])
        assert all(_zero(e) for e in diff), title


def test_noc_steps_for_the_planar_2r_arm():
    """`eomgen show --steps --method noc`: M = T^T MM T, C qd, gamma and the equations of
    motion of the natural orthogonal complement against the 2R closed form by hand."""
    from eomgen.derive.present.steps import steps
    model = derive_model(load_robot(TABLE), method="noc")
    g, l1, m1, lc1, I1, l2, m2, lc2, I2 = sp.symbols("g l1 m1 lc1 I1 l2 m2 lc2 I2", real=True)
    (q1, q2), (qd1, qd2), (qdd1, qdd2) = S.joint_symbols(2)
    v, a = sp.Matrix([qd1, qd2]), sp.Matrix([qdd1, qdd2])
    M = sp.Matrix([
        [m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(q2)) + I1 + I2,
         m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2],
        [m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2, m2 * lc2**2 + I2]])
    h = -m2 * l1 * lc2 * sp.sin(q2)
    Cqd = sp.Matrix([[h * qd2, h * (qd1 + qd2)], [-h * qd1, 0]]) * v
    grav = sp.Matrix([(m1 * lc1 + m2 * l1) * g * sp.cos(q1) + m2 * lc2 * g * sp.cos(q1 + q2),
                      m2 * lc2 * g * sp.cos(q1 + q2)])
    got = dict(steps(model))
    pick = lambda prefix: next(value for title, value in got.items() if title.startswith(prefix))  # noqa: E731
    assert pick("1) twist-shaping matrix T").shape == (12, 2)
    assert pick("3) system mass dyad").shape == (12, 12)
    checks = [(pick("6) generalized inertia matrix"), M),
              (pick("7) Coriolis matrix") * v, Cqd),
              (pick("8) gravity"), -grav),
              (pick("10) equations of motion"), M * a + Cqd + grav)]
    for value, expected in checks:
        assert all(_zero(e) for e in sp.Matrix(value) - expected)


def test_exact_numbers_read_back():
    """What a table's exact entries became in float64 reads back exactly; decimals as
    written; nothing else is rounded into a fraction."""
    from eomgen.derive.present.steps import exact_number, plain, readable
    assert exact_number(1 / 12) == sp.Rational(1, 12) and exact_number(4.0) == 4
    assert exact_number(3.141592653589793 / 2) == sp.pi / 2
    assert exact_number(-0.9428090415820634) == sp.Rational("-0.942809041582063")   # not 2√2/3
    assert [plain(x) for x in (0.672, 4.0, -0.5, 1 / 12, sp.pi / 2, 0.1 + 0.2)] == \
        ["0.672", "4", "-0.5", "1/12", "π/2", "0.3"]
    model = derive_model(load_robot("planar2r"))
    M = readable(model, model.M)
    q2 = S.joint_symbols(2)[0][1]
    assert M[0, 0] == sp.cos(q2) + sp.Rational(5, 3) and M[1, 1] == sp.Rational(1, 3)
