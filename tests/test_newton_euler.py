"""Newton-Euler tau and composite-rigid-body M against the Lagrange forms, the numpy
reference and Pinocchio, on seeded random robots of both conventions with mixed joints."""

from __future__ import annotations

import numpy as np
import pytest

from eomgen.derive.core.evaluate import Evaluator, state_values
from eomgen.derive.model import derive_model
from eomgen.derive.verify.numeric import NumericRobot
from eomgen.derive.tables.robot import parse_table
from tests.conftest import rel


def random_table(seed: int, convention: str, n: int) -> str:
    """A TOML table with random geometry (special and generic twists), masses, centres
    of mass, positive definite inertias, motors and viscous friction."""
    rng = np.random.default_rng(seed)
    lines = [f'name = "random{seed}"', f'convention = "{convention}"',
             "gravity = [0.3, -0.5, -9.81]"]
    for i in range(n):
        joint = "prismatic" if rng.random() < 0.35 else "revolute"
        alpha = rng.choice(["0.0", '"pi/2"', '"-pi/2"', repr(float(rng.uniform(-3, 3)))])
        # a solid ellipsoid of random semi-axes, turned at random: a physical inertia
        # (positive definite, principal moments within the triangle inequality)
        m_axes = rng.uniform(0.05, 0.3, 3) ** 2
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        I = Q @ np.diag([m_axes[1] + m_axes[2], m_axes[0] + m_axes[2], m_axes[0] + m_axes[1]]) @ Q.T
        com = rng.normal(size=3) * 0.2
        lines += ["", "[[links]]", f'joint = "{joint}"',
                  f"a = {rng.uniform(-0.5, 0.5)!r}", f"alpha = {alpha}",
                  f"d = {rng.uniform(-0.4, 0.4)!r}", f"theta = {rng.uniform(-1, 1)!r}",
                  f"mass = {rng.uniform(0.5, 5)!r}",
                  f"com = [{', '.join(repr(float(x)) for x in com)}]",
                  "inertia = [" + ", ".join(repr(float(x)) for x in
                                            (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[1, 2], I[0, 2]))
                  + "]",
                  f"motor_inertia = {rng.uniform(0, 1e-3)!r}",
                  f"gear_ratio = {rng.uniform(-50, 50)!r}",
                  f"viscous = {rng.uniform(0, 1e-3)!r}"]
    return "\n".join(lines) + "\n"


CASES = [(seed, conv, n) for seed, n in ((1, 3), (2, 5), (3, 6)) for conv in ("standard", "modified")]


@pytest.fixture(scope="module", params=CASES, ids=[f"{c}-{n}j-seed{s}" for s, c, n in CASES])
def case(request):
    seed, conv, n = request.param
    robot = parse_table(random_table(seed, conv, n).encode(), f"random{seed}.toml", suffix=".toml")
    return robot, derive_model(robot), derive_model(robot, mass="jacobian")


def _evaluator(model, x, v, a):
    return Evaluator(state_values(model.robot.n, x, v, a), model.program.definitions)


def test_three_formulations_agree(case):
    robot, ne, lagrange = case
    num = NumericRobot(robot)
    rng = np.random.default_rng(11)
    for _ in range(3):
        x, v, a = rng.uniform(-2, 2, (3, robot.n))
        e_ne, e_l = _evaluator(ne, x, v, a), _evaluator(lagrange, x, v, a)
        M_crba, M_jac = e_ne.matrix(ne.M), e_l.matrix(lagrange.M)
        assert rel(M_crba, M_jac) < 1e-12
        assert rel(M_crba, num.M(x)) < 1e-12
        tau_ne = e_ne.matrix(ne.rnea_tau)[:, 0]
        assert rel(tau_ne, e_l.matrix(lagrange.tau)[:, 0]) < 1e-12
        assert rel(tau_ne, num.rnea(x, v, a)) < 1e-12
        assert rel(e_ne.matrix(ne.rnea_nonlinear)[:, 0], e_l.matrix(lagrange.nonlinear_effects)[:, 0]) < 1e-12
        # Mdot in forward mode equals sum_k qd_k dM/dq_k of the Lagrange model
        assert rel(e_ne.matrix(ne.Mdot), e_l.matrix(lagrange.Mdot)) < 1e-12


@pytest.mark.pinocchio
def test_newton_euler_against_pinocchio(case):
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.verify.pinocchio_model import build
    robot, ne, _ = case
    num = NumericRobot(robot)
    pm, data, _ = build(robot, {})
    rng = np.random.default_rng(12)
    for _ in range(3):
        x, v, a = rng.uniform(-2, 2, (3, robot.n))
        ev = _evaluator(ne, x, v, a)
        want = pin.rnea(pm, data, x, v, a) + num.armature * a + num.friction(v)
        assert rel(ev.matrix(ne.rnea_tau)[:, 0], want) < 1e-12
        M = pin.crba(pm, data, x)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(num.armature)
        assert rel(ev.matrix(ne.M), M) < 1e-12


def test_newton_euler_is_shorter_than_lagrange():
    """The reason the generated tau comes from Newton-Euler: on the Puma560 it is far
    shorter than the Lagrange form M qdd + Mdot qd - dT/dq + dV/dq + friction."""
    from eomgen.codegen import FunctionSpec, Output
    from eomgen.codegen.lower import lower
    from eomgen import load_robot
    from eomgen.derive.export import _arguments, _trig_locals
    robot = load_robot("puma560")
    model = derive_model(robot)
    args = _arguments(robot)

    def ops(expr):
        f = FunctionSpec("tau", "", tuple(args[k] for k in ("q", "qd", "qdd")),
                         Output.from_matrix(expr, (robot.n,)), _trig_locals(robot),
                         tuple(model.program.items()))
        return lower(f).ops.total
    # 446 against 1317 (458 against 2004 before the second CSE pass shortened both)
    assert 2.5 * ops(model.forms.rnea_tau) < ops(model.forms.tau)     # as derived
