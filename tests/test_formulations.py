"""Three derivations that must agree: Newton-Euler (with CRBA), Euler-Lagrange (M from
the link Jacobians) and the natural orthogonal complement; the NOC's own properties; the
Euler-Lagrange alternative form (power, Rayleigh dissipation)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from eomgen import load_robot
from eomgen.derive import symbols
from eomgen.derive.dynamics.energy import power, rayleigh
from eomgen.derive.core.evaluate import Evaluator, state_values
from eomgen.derive.dynamics.lagrange import friction
from eomgen.derive.model import METHODS, derive_model
from eomgen.derive.verify.numeric import NumericRobot
from eomgen.derive.tables.robot import parse_table
from tests.conftest import rel, states
from tests.test_newton_euler import random_table


def _values(robot, x, v, a):
    return state_values(robot.n, x, v, a)


ROBOTS = ["planar2r", "planar3r", "stanford", "puma560", "ur5", pytest.param("panda", marks=pytest.mark.slow),
          *[f"random-{conv}-{seed}" for seed in (4, 5) for conv in ("standard", "modified")]]


def _robot(name):
    if name.startswith("random-"):
        _, conv, seed = name.split("-")
        return parse_table(random_table(int(seed), conv, 4 + int(seed) % 2).encode(),
                           f"{name}.toml", suffix=".toml")
    return load_robot(name)


@pytest.mark.parametrize("name", ROBOTS)
def test_three_methods_agree_and_match_pinocchio(name):
    robot = _robot(name)
    models = {m: derive_model(robot, method=m) for m in METHODS}
    num = NumericRobot(robot)
    try:
        import pinocchio as pin
        from eomgen.derive.verify.pinocchio_model import build
        pm, data, _ = build(robot, {})
    except ImportError:
        pin = None
    q, qd, qdd = states(robot, count=3, seed=41)
    for x, v, a in zip(q, qd, qdd):
        got = {}
        for method, model in models.items():
            ev = Evaluator(_values(robot, x, v, a), model.program.definitions)
            got[method] = (ev.matrix(model.forms.eom_M), ev.matrix(model.forms.eom_tau)[:, 0],
                           ev.matrix(model.forms.eom_nonlinear)[:, 0])
        M, tau, h = got["newton-euler"]
        for method in ("lagrange", "noc"):
            assert rel(got[method][0], M) < 1e-12, method
            assert rel(got[method][1], tau) < 1e-12, method
            assert rel(got[method][2], h) < 1e-12, method
        assert rel(tau, num.rnea(x, v, a)) < 1e-12
        if pin is not None:
            want = pin.rnea(pm, data, x, v, a) + num.armature * a + num.friction(v)
            assert rel(tau, want) < 1e-12


def _noc(robot):
    model = derive_model(robot, method="noc")
    return model, model.noc


def _joint_screws(robot, ev, model):
    """Per joint: unit axis e_j, a point o_j on it (base frame, numbers)."""
    return [(np.array(ev.matrix(e), float).ravel(), np.array(ev.matrix(o), float).ravel())
            for e, o in model.chain.axes]


@pytest.mark.parametrize("name", ["planar3r", "stanford", "random-modified-4", "random-standard-5"])
def test_constraint_wrenches_do_no_work(name):
    """T^T w^C = 0: random joint reaction wrenches, reciprocal to each joint's motion,
    applied equal and opposite to the two bodies a joint connects, are annihilated."""
    robot = _robot(name)
    model, noc = _noc(robot)
    rng = np.random.default_rng(42)
    x, v, _ = rng.uniform(-1.5, 1.5, (3, robot.n))
    ev = Evaluator(_values(robot, x, v, v), model.program.definitions)
    T = np.array(ev.matrix(noc.T), float)
    coms = [np.array(ev.matrix(c), float).ravel() for c in model.chain.coms]
    wc = np.zeros(6 * robot.n)
    for j, (e, o) in enumerate(_joint_screws(robot, ev, model)):
        n_o, f = rng.normal(size=(2, 3))
        # remove the working component: no moment about a revolute axis, no force along
        # a prismatic one
        if robot.links[j].revolute:
            n_o -= e * (e @ n_o)
        else:
            f -= e * (e @ f)
        for body, sign in ((j, 1.0), (j - 1, -1.0)):     # on the child, and on the parent
            if body < 0:
                continue                                 # the base takes it
            n_c = n_o + np.cross(o - coms[body], f)      # the moment about the mass centre
            wc[6 * body: 6 * body + 6] += sign * np.r_[n_c, f]
    assert np.abs(T.T @ wc).max() < 1e-12 * np.abs(wc).max()
    # and a working wrench is not: a pure moment about joint 1's axis on body 1
    e1 = _joint_screws(robot, ev, model)[0][0]
    ww = np.zeros(6 * robot.n)
    ww[0:3] = e1 if robot.links[0].revolute else 0
    ww[3:6] = 0 if robot.links[0].revolute else e1
    assert abs((T.T @ ww)[0] - 1.0) < 1e-12


@pytest.mark.parametrize("name", ["planar3r", "stanford", "random-standard-4"])
def test_noc_coriolis_matrix(name):
    """C_noc = T^T (MM Tdot + WW MM T): C_noc qd is the NOC's Cqd and Newton-Euler's
    Coriolis torque; Mdot - 2 C_noc is skew-symmetric (as for the Christoffel C)."""
    robot = _robot(name)
    model, noc = _noc(robot)
    num = NumericRobot(robot)
    x, v, a = (s[0] for s in states(robot, count=1, seed=43))
    ev = Evaluator(_values(robot, x, v, a), model.program.definitions)
    C = np.array(ev.matrix(noc.C), float)
    assert rel(C @ v, np.array(ev.matrix(noc.Cqd), float).ravel()) < 1e-12
    assert rel(C @ v, num.rnea(x, v, np.zeros(robot.n), gravity=False, friction=False)) < 1e-12
    S = np.array(ev.matrix(model.forms.Mdot), float) - 2 * C
    assert np.abs(S + S.T).max() < 1e-12 * np.abs(S).max()
    # the system momentum and kinetic energy: T = 1/2 t^T MM t with t = T qd
    t = np.array(ev.matrix(noc.T), float) @ v
    MM = np.array(ev.matrix(noc.MM), float)
    assert rel(0.5 * t @ MM @ t, num.kinetic_energy(x, v) - 0.5 * num.armature @ v**2) < 1e-12


def test_alternative_form_power_and_dissipation():
    """Pi = tau^T qd; dDelta/dqd is the viscous friction; along any motion
    d(T + V)/dt = Pi - qd^T friction (power in = stored + dissipated)."""
    robot = load_robot("puma560")
    _, qd, _ = symbols.joint_symbols(robot.n)
    D = rayleigh(robot, qd)
    viscous = sp.Matrix([link.gear_ratio ** 2 * link.viscous * v for link, v in zip(robot.links, qd)])
    assert sp.Matrix([sp.diff(D, v) for v in qd]) == viscous
    assert sp.expand(2 * D - (sp.Matrix(qd).T * viscous)[0, 0]) == 0
    # viscous friction is the part of the friction that is linear in qd
    fr = friction(robot)
    assert all(abs(float(fr[i].subs(qd[i], 2) - fr[i].subs(qd[i], 1) - viscous[i].subs(qd[i], 1))) < 1e-12
               for i in range(robot.n))
    from eomgen import codegen
    from tests.conftest import GENERATED
    gen = codegen.load(GENERATED / "puma560", backend="numpy")
    x, v, a = (s[0] for s in states(robot, count=1, seed=44))
    tau = gen.inverse_dynamics(x, v, a)
    Pi = float(power(tau, v))
    h = 1e-6

    def energy(t):
        y, yd = x + v * t + a * t * t / 2, v + a * t
        return gen.kinetic_energy(y, yd) + gen.potential_energy(y)
    dE = (energy(h) - energy(-h)) / (2 * h)
    assert abs(dE - (Pi - v @ gen.friction(v))) < 1e-6 * abs(Pi)


@pytest.mark.parametrize("name", ["planar2r", "planar3r", "stanford"])
def test_default_method_has_the_fewest_operations(name):
    """The generated M, nonlinear_effects and inverse_dynamics default to Newton-Euler
    because it is the cheapest formulation of each (bench/methods.py: every zoo robot)."""
    from eomgen.derive.export import lower_model
    robot = load_robot(name)
    assert derive_model(robot).method == "newton-euler"
    ops = {m: lower_model(derive_model(robot, method=m)) for m in METHODS}
    for f in ("M", "nonlinear_effects", "inverse_dynamics"):
        counts = {m: ops[m][f].ops.total for m in METHODS}
        assert counts["newton-euler"] == min(counts.values()), (f, counts)
