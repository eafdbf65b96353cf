"""Robots from the Robotics Toolbox for Python: its DHRobot objects converted, and tables
written in its field names, checked against the toolbox's own fkine, jacob0, inertia,
gravload, rne, coriolis and friction at seeded states."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

rtb = pytest.importorskip("roboticstoolbox")
from eomgen import TableError, compile_model, derive_model, load_robot, robot_from_toolbox  # noqa: E402
from eomgen.derive.tables.robot import parse_table  # noqa: E402
from tests.conftest import REPO, rel  # noqa: E402

# The toolbox's DH models with dynamics (masses, inertias; the Puma's motors and friction;
# TwoLink's rotated base; the Panda's tool, its flange offset)
DYNAMIC = ["Puma560", "Stanford", "TwoLink"] + [pytest.param(m, marks=pytest.mark.slow) for m in
                                                ("Panda", "UR3", "UR5", "UR10", "IRB140")]
# kinematics only (no masses): fk and the Jacobians; Orion5 has a base and a tool, AL5D
# and LWR4 a tool
KINEMATIC = ["Cobra600", "KR5", "LWR4", "Sawyer", "AL5D", "Orion5"]


def _model(name):
    r = getattr(rtb.models.DH, name)()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the toolbox's inertias break the triangle inequality
        gen = compile_model(derive_model(robot_from_toolbox(r)), "numpy")
    return r, gen


def _states(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, size=(3, 4, n))


@pytest.mark.parametrize("name", DYNAMIC)
def test_dynamics_equal_the_toolboxs(name):
    r, gen = _model(name)
    for q, qd, qdd in zip(*_states(r.n, 7)):
        J = r.jacob0(q)
        assert rel(gen.fk(q), r.fkine(q).A) < 1e-12
        assert rel(gen.jacobian(q), np.r_[J[3:], J[:3]]) < 1e-12      # ours [w; v]
        assert rel(gen.M(q), r.inertia(q)) < 1e-12
        assert rel(gen.gravity(q), r.gravload(q)) < 1e-12
        assert rel(gen.coriolis(q, qd), r.coriolis(q, qd)) < 1e-12
        assert rel(gen.inverse_dynamics(q, qd, qdd), r.rne(q, qd, qdd)) < 1e-12
        # the toolbox's friction() is the friction torque; ours overcomes it
        assert rel(gen.friction(qd), -r.friction(qd)) < 1e-12


@pytest.mark.parametrize("name", KINEMATIC)
def test_kinematics_equal_the_toolboxs(name):
    r, gen = _model(name)
    for q, qd, _ in zip(*_states(r.n, 8)):
        J, Jd = r.jacob0(q), r.jacob0_dot(q, qd)
        assert rel(gen.fk(q), r.fkine(q).A) < 1e-12
        assert rel(gen.jacobian(q), np.r_[J[3:], J[:3]]) < 1e-12
        assert rel(gen.jacobian_dot(q, qd), np.r_[Jd[3:], Jd[:3]]) < 1e-10


def test_puma_reads_as_the_zoo_table():
    """The toolbox's Puma560 converts to the zoo's table link for link (d1 = 26.45 in =
    0.67183 m: the zoo once had 0.672), and its named configurations come along."""
    robot = robot_from_toolbox(rtb.models.DH.Puma560())
    zoo = load_robot("puma560")
    assert robot.name == "puma560" and robot.convention == "standard"
    for ours, theirs in zip(robot.links, zoo.links):
        assert ours.joint == theirs.joint
        for field in ("a", "d", "theta", "mass", "motor_inertia", "gear_ratio"):
            assert float(getattr(ours, field)) == pytest.approx(float(getattr(theirs, field)),
                                                                rel=1e-12, abs=1e-12)
        assert np.allclose(np.array(ours.inertia, float), np.array(theirs.inertia, float))
        assert np.allclose(ours.limits, theirs.limits)
    assert dict(robot.configurations).keys() == dict(zoo.configurations).keys()
    for k, q in zoo.configurations:
        assert np.allclose(dict(robot.configurations)[k], q)


@pytest.mark.parametrize("name, model, dynamics", [
    ("puma560", "Puma560", True), ("stanford", "Stanford", True), ("panda", "Panda", True),
    ("ur5", "UR5", False)])      # the UR5's inertias: the zoo's cylinders (the toolbox has 0)
def test_zoo_tables_equal_their_sources(name, model, dynamics):
    """Each zoo table whose source is a toolbox model holds that model's numbers, link by
    link, to round-off: DH constants, masses, centres of mass and (where the source has
    them) inertias, drives and friction."""
    theirs = getattr(rtb.models.DH, model)()
    zoo = load_robot(name)
    assert len(theirs.links) == zoo.n
    if dynamics:                       # the toolbox's named configurations, where it is the source
        for key, q in zoo.configurations:
            assert np.allclose(theirs.configs[key], q, rtol=0, atol=1e-12), (name, key)
    for i, (L, link) in enumerate(zip(theirs.links, zoo.links), start=1):
        offset = L.offset if link.revolute else L.theta
        pairs = {"a": (link.a, L.a), "alpha": (link.alpha, L.alpha), "mass": (link.mass, L.m),
                 "d": (link.d, L.d if link.revolute else L.offset), "theta": (link.theta, offset)}
        for field, (ours, want) in pairs.items():
            assert float(ours) == pytest.approx(want, rel=1e-12, abs=1e-12), (name, i, field)
        assert np.allclose(np.array(link.com, float), L.r, rtol=0, atol=1e-12), (name, i, "com")
        if dynamics:
            assert np.allclose(np.array(link.inertia_matrix(), float), L.I, atol=1e-12), (name, i)
            for field, want in (("motor_inertia", L.Jm), ("gear_ratio", L.G), ("viscous", L.B)):
                assert float(getattr(link, field)) == pytest.approx(want, rel=1e-12), (name, i, field)
            assert np.allclose(np.array(link.coulomb, float), L.Tc, atol=1e-12), (name, i, "Tc")


def test_gravity_on_a_turned_base_is_the_gradient_of_the_toolboxs_potential():
    """The P8 (a Puma 560 on an XY table, its base turned by 90 degrees about y): fk, J
    and M equal the toolbox's, and g = dV/dq with V = -sum m_i g . c_i from the toolbox's
    own fkine_all (central differences). The toolbox's gravload disagrees with its own
    V on this model (221.99 N on joint 2 at q = (0, 0, 0, 0.5, 0, ...), where V's gradient
    is 0), so it is not the reference here."""
    r, gen = _model("P8")
    g = np.array(r.gravity)

    def V(q):
        T = r.fkine_all(q)
        return -sum(link.m * g @ (T[i + 1].A[:3, :3] @ link.r + T[i + 1].A[:3, 3])
                    for i, link in enumerate(r.links))
    for q, _, _ in zip(*_states(r.n, 11)):
        assert rel(gen.fk(q), r.fkine(q).A) < 1e-12
        assert rel(gen.M(q), r.inertia(q)) < 1e-12
        h = 1e-6
        grad = [(V(q + h * e) - V(q - h * e)) / (2 * h) for e in np.eye(r.n)]
        assert rel(gen.gravity(q), grad) < 1e-7


def test_refused_with_one_line_errors():
    with pytest.raises(TableError, match="link 1, field 'flip'"):   # the Jaco's joints
        robot_from_toolbox(rtb.models.DH.Jaco())
    import sympy
    symbolic = rtb.DHRobot([rtb.RevoluteDH(a=sympy.Symbol("a1"))], name="sym")
    with pytest.raises(TableError, match="link 1, field 'links': expected numbers"):
        robot_from_toolbox(symbolic)
    exact = robot_from_toolbox(rtb.models.DH.Puma560(symbolic=True))   # sympy's pi: numbers
    assert float(exact.links[0].alpha) == pytest.approx(np.pi / 2)


PASTED = b"""
name = "pasted"
[configurations]
qz = [0, 0]
qn = ["pi/4", 0.1]
[[links]]   # RevoluteDH(d=0.2, a=0.5, alpha=pi/2, offset=0.1, m=2, r=[..], I=[..], Jm, G, B, Tc, qlim)
joint = "R"
d = 0.2
a = 0.5
alpha = "pi/2"
offset = 0.1
m = 2.0
r = [-0.2, 0.01, 0.03]
I = [0.02, 0.03, 0.04]
Jm = 2e-4
G = -40.0
B = 1.5e-3
Tc = [0.4, -0.3]
qlim = [-2.5, 2.5]
[[links]]   # PrismaticDH(theta=0.3, a=0.1, alpha=0, offset=0.05, m=1, I as a 3x3 tensor)
joint = "P"
a = 0.1
alpha = 0.0
theta = 0.3
offset = 0.05
m = 1.0
r = [0.0, 0.0, -0.1]
I = [[0.01, 0.001, 0.0], [0.001, 0.02, 0.002], [0.0, 0.002, 0.015]]
qlim = [0.0, 0.5]
"""


def test_a_table_in_the_toolboxs_field_names_is_the_toolboxs_robot():
    """The aliases (m, r, I as diagonal, 6-vector or tensor, offset of either joint type,
    Jm, G, B, Tc, qlim) and the toolbox's own robot built from the same numbers agree."""
    robot = parse_table(PASTED, "pasted.toml", suffix=".toml")
    gen = compile_model(derive_model(robot), "numpy")
    r = rtb.DHRobot([
        rtb.RevoluteDH(d=0.2, a=0.5, alpha=np.pi / 2, offset=0.1, m=2.0, r=[-0.2, 0.01, 0.03],
                       I=[0.02, 0.03, 0.04], Jm=2e-4, G=-40.0, B=1.5e-3, Tc=[0.4, -0.3],
                       qlim=[-2.5, 2.5]),
        rtb.PrismaticDH(theta=0.3, a=0.1, alpha=0.0, offset=0.05, m=1.0, r=[0, 0, -0.1],
                        I=[0.01, 0.02, 0.015, 0.001, 0.002, 0.0], qlim=[0, 0.5])], name="p")
    for q, qd, qdd in zip(*_states(2, 9)):
        q[1] = abs(q[1]) / 4
        assert rel(gen.fk(q), r.fkine(q).A) < 1e-12
        assert rel(gen.M(q), r.inertia(q)) < 1e-12
        assert rel(gen.inverse_dynamics(q, qd, qdd), r.rne(q, qd, qdd)) < 1e-12
    assert gen.configurations == {"qz": (0.0, 0.0), "qn": (np.pi / 4, 0.1)}
    assert gen.joint_limits == ((-2.5, 2.5), (0.0, 0.5))


@pytest.mark.parametrize("row, message", [
    ({"m": 1.0, "mass": 1.0}, "'mass' and its alias 'm' are both given"),
    ({"offset": 0.1, "theta": 0.1}, "'theta' and its alias 'offset' are both given"),
    ({"I": [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]}, r"symmetric tensor; entry \(1, 2\)"),
    ({"I": [1, 2]}, "expected .Ixx, Iyy, Izz, Ixy, Iyz, Ixz., the diagonal"),
])
def test_alias_errors(row, message):
    from eomgen import robot_from_dict
    with pytest.raises(TableError, match=message):
        robot_from_dict(name="x", links=[{"joint": "R", "a": 1, "alpha": 0, "d": 0, **row}])


def test_configurations_in_the_module_and_the_cli(zoo_module):
    puma = zoo_module("puma560")
    tb = rtb.models.DH.Puma560()
    assert set(puma.configurations) == {"qz", "qr", "qs", "qn"}
    for k, q in puma.configurations.items():
        assert np.allclose(q, tb.configs[k])
    by_name = subprocess.run([sys.executable, "-m", "eomgen", "analyze", "puma560", "--q", "qn"],
                             cwd=REPO, capture_output=True, text=True, check=True).stdout
    numbers = subprocess.run([sys.executable, "-m", "eomgen", "analyze", "puma560", "--q",
                              *map(repr, puma.configurations["qn"])],
                             cwd=REPO, capture_output=True, text=True, check=True).stdout
    assert by_name == numbers and "rank" in by_name
    bad = subprocess.run([sys.executable, "-m", "eomgen", "analyze", "puma560", "--q", "qx"],
                         cwd=REPO, capture_output=True, text=True)
    assert bad.returncode == 2 and "configuration name (qz, qr, qs, qn), got 'qx'" in bad.stderr


def test_payload_equals_the_toolboxs_payload():
    """A payload of 2.5 kg at p in frame {n} (no tool: the tool frame is {n}): our merge
    into the last link against the toolbox's payload(m, p) on its own Puma560."""
    r = rtb.models.DH.Puma560()
    p = [0.01, -0.02, 0.1]
    robot = robot_from_toolbox(r)
    import dataclasses
    import sympy as sp
    robot = dataclasses.replace(robot, payload=(sp.Float(2.5), tuple(sp.Float(x) for x in p),
                                                (sp.Integer(0),) * 6))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gen = compile_model(derive_model(robot), "numpy")
    r.payload(2.5, p)
    for q, qd, qdd in zip(*_states(r.n, 12)):
        assert rel(gen.M(q), r.inertia(q)) < 1e-12
        assert rel(gen.inverse_dynamics(q, qd, qdd), r.rne(q, qd, qdd)) < 1e-12
