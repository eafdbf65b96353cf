"""Newton-Euler and CRBA in the joint frames on the regrouped parameters (derive.dynamics.regroup):
the same torques and M as the link-frame recursions on the original ones and as Pinocchio, for
random parameters that need not be physical, and the regrouped values by hand."""

from __future__ import annotations

import numpy as np
import pytest

from eomgen import load_robot
from eomgen.derive import symbols
from eomgen.derive.core import inertia
from eomgen.derive.dynamics import newton_euler
from eomgen.derive.dynamics import regroup
from eomgen.derive.core.evaluate import Evaluator, state_values
from eomgen.derive.core.program import Program
from eomgen.derive.tables.robot import parse_table
from tests.conftest import rel, states
from tests.test_newton_euler import random_table

CASES = ["planar3r", "puma560", "stanford", "panda", "random-standard-3", "random-modified-2",
         "random-standard-4"]


def _robot(name):
    if name.startswith("random-"):
        _, conv, seed = name.split("-")
        return parse_table(random_table(int(seed), conv, 5).encode(), f"{name}.toml", suffix=".toml")
    return load_robot(name)


@pytest.mark.parametrize("name", CASES)
def test_regrouped_tau_and_M_are_the_link_frame_ones(name):
    """Link frames and original parameters against joint frames and regrouped ones, by
    the same recursions (rigid bodies: the motor term is added to both M alike)."""
    robot = _robot(name)
    _, _, qdd = symbols.joint_symbols(robot.n)
    bodies, syms = inertia.symbolic(robot)
    link, joint = Program(), Program()
    w = newton_euler.velocities(robot, link)
    tau_link = newton_euler.rnea(robot, link, w, qdd, "lf", bodies)
    M_link = newton_euler.crba(robot, link, bodies)
    jrobot = regroup.joint_frame_robot(robot)
    wj = newton_euler.velocities(jrobot, joint, "_wJ")
    grouped = regroup.regroup(robot, bodies, joint)
    tau_joint = newton_euler.rnea(jrobot, joint, wj, qdd, "rg", grouped)
    M_joint = newton_euler.crba(jrobot, joint, grouped)
    rng = np.random.default_rng(71)
    for x, v, a in zip(*states(robot, count=3, seed=72)):
        values = state_values(robot.n, x, v, a)
        values.update({s: rng.normal() for s in syms})      # not physical: any numbers
        ev_link, ev_joint = Evaluator(values, link.definitions), Evaluator(values, joint.definitions)
        assert rel(ev_joint.matrix(tau_joint), ev_link.matrix(tau_link)) < 1e-12
        assert rel(ev_joint.matrix(M_joint), ev_link.matrix(M_link)) < 1e-12


@pytest.mark.pinocchio
@pytest.mark.parametrize("name", CASES)
def test_generated_symbolic_tau_and_M_against_pinocchio(name, tmp_path):
    """The generated --symbolic-inertia inverse_dynamics and M at random parameters
    against Pinocchio's torque regressor times the same bodies in its joint frames."""
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.export import generate, load
    from eomgen.derive.model import derive_model
    from eomgen.derive.verify.pinocchio_model import build
    from tests.test_regressor import _body_placement
    robot = _robot(name)
    folder, _ = generate(robot, tmp_path, model=derive_model(robot, symbolic_inertia=True),
                         backend="numpy")
    gen = load(folder, backend="numpy")
    pm, data, _ = build(robot, {})
    rng = np.random.default_rng(73)
    pi = rng.normal(size=10 * robot.n)
    pi_pin = []
    for i in range(robot.n):
        m, mx, my, mz, xx, xy, xz, yy, yz, zz = pi[10 * i: 10 * i + 10]
        body = pin.Inertia.FromDynamicParameters(np.array([m, mx, my, mz, xx, xy, yy, xz, yz, zz]))
        pi_pin.append(body.se3Action(_body_placement(robot, i, pin)).toDynamicParameters())
    pi_pin = np.concatenate(pi_pin)
    zero = np.zeros_like(pi)
    for x, v, a in zip(*states(robot, count=3, seed=74)):
        rigid = gen.inverse_dynamics(x, v, a, pi) - gen.inverse_dynamics(x, v, a, zero)
        want = pin.computeJointTorqueRegressor(pm, data, x, v, a) @ pi_pin
        assert rel(rigid, want) < 1e-10
    # M(pi) - M(0) (the motor inertia): column k is the regressor's torque at qd = 0,
    # qdd = e_k without gravity
    pm.gravity = pin.Motion.Zero()
    data = pm.createData()
    zeros, eye = np.zeros(robot.n), np.eye(robot.n)
    for x in states(robot, count=3, seed=75)[0]:
        M = np.column_stack([pin.computeJointTorqueRegressor(pm, data, x, zeros, eye[k]) @ pi_pin
                             for k in range(robot.n)])
        assert rel(gen.M(x, pi) - gen.M(x, zero), M) < 1e-10


def test_regrouped_parameters_by_hand():
    """A planar 2R arm (standard DH, a1 = 0.7, a2 = 0.4): the classical base parameters
    ZZR1 = Izz1 + a1^2 (m1 + m2) + 2 a1 mx1, MXR1 = mx1 + a1 (m1 + m2),
    ZZR2 = Izz2 + a2^2 m2 + 2 a2 mx2, MXR2 = mx2 + a2 m2, about the joint axes."""
    table = b"""name = "two"
convention = "standard"
[[links]]
joint = "revolute"
a = 0.7
alpha = 0.0
d = 0.0
mass = 1.0
[[links]]
joint = "revolute"
a = 0.4
alpha = 0.0
d = 0.0
mass = 1.0
"""
    robot = parse_table(table, "two.toml", suffix=".toml")
    program = Program()
    bodies, syms = inertia.symbolic(robot)
    R = regroup.regroup(robot, bodies, program)
    rng = np.random.default_rng(75)
    p = dict(zip(inertia.parameter_names(robot), rng.normal(size=20)))
    ev = Evaluator({symbols.param(k): v for k, v in p.items()}, program.definitions)
    a1, a2 = 0.7, 0.4
    assert ev(R[0].m) == ev(R[1].m) == 0.0
    assert ev(R[0].I[2, 2]) == pytest.approx(p["Izz1"] + a1 ** 2 * (p["m1"] + p["m2"])
                                             + 2 * a1 * p["mx1"], rel=1e-14)
    assert ev(R[0].h[0]) == pytest.approx(p["mx1"] + a1 * (p["m1"] + p["m2"]), rel=1e-14)
    assert ev(R[1].I[2, 2]) == pytest.approx(p["Izz2"] + a2 ** 2 * p["m2"] + 2 * a2 * p["mx2"],
                                             rel=1e-14)
    assert ev(R[1].h[0]) == pytest.approx(p["mx2"] + a2 * p["m2"], rel=1e-14)
    assert ev(R[1].h[1]) == pytest.approx(p["my2"], rel=1e-14)
    assert ev(R[1].h[2]) == ev(R[1].I[1, 1]) == 0.0
