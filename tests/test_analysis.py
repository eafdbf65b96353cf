"""The lecture's kinematic and static analyses: planar 3R, decoupled 6R arms, and rate,
acceleration, static and singularity analysis of any arm. Every expected value comes from
a hand derivation, finite differences, a 6x6 solve or Pinocchio."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from eomgen import load_robot
from eomgen.derive import analysis
from eomgen.derive.analysis.decoupled import DecoupledArm, NotDecoupledError
from eomgen.derive.errors import TableWarning
from eomgen.derive.verify.numeric import NumericRobot
from eomgen.derive.analysis.planar import BOUNDARY_TOL, Planar3R, SingularPoseError
from tests.conftest import DATA, GENERATED, REPO, rel

ARM = Planar3R((1.0, 1.0, 1.0))


def test_lecture_example_wrench():
    """a = 1 m, theta = 45 deg each, tau = (2, 2, 1) N m. By hand: phi_k = 45, 90, 135 deg;
    joints at (0, 0), (s, s), (s, s + 1) and the end effector at (0, 1 + 2s), s = sqrt(2)/2;
    r_1 = (0, 1 + 2s), r_2 = (-s, 1 + s), r_3 = (-s, s), E r = (-r_y, r_x). Then
    tau_i = n + (E r_i) . f reads
        n - (1 + 2s) f_x           = 2
        n - (1 + s) f_x - s f_y    = 2
        n - s f_x - s f_y          = 1
    so f_x = -1 (rows 2 - 3), n = 1 - sqrt(2) (row 1), f_y = -1 (row 3)."""
    theta = np.radians([45, 45, 45])
    w = ARM.wrench(theta, [2, 2, 1])
    assert np.allclose(w, [1 - math.sqrt(2), -1, -1], rtol=0, atol=1e-14)
    assert np.allclose(ARM.torques(theta, w), [2, 2, 1], atol=1e-14)
    x, y, phi = ARM.fk(theta)
    assert (x, y, phi) == pytest.approx((0, 1 + math.sqrt(2), 3 * math.pi / 4), abs=1e-15)


def test_ik_branches_round_trip():
    rng = np.random.default_rng(51)
    arm = Planar3R((0.7, 0.5, 0.3))
    for _ in range(50):
        theta = rng.uniform(-math.pi, math.pi, 3)
        pose = arm.fk(theta)
        sols = arm.ik(*pose)
        assert len(sols) == 2
        for s in sols:
            assert np.allclose(arm.fk(s)[:2], pose[:2], atol=1e-12)
            assert abs(math.remainder(arm.fk(s)[2] - pose[2], 2 * math.pi)) < 1e-12
        assert min(np.abs(np.angle(np.exp(1j * (np.array(s) - theta)))).max() for s in sols) < 1e-9


def test_ik_three_cases_and_round_off():
    a = (0.7, 0.5, 0.3)
    arm = Planar3R(a)
    phi = 0.4
    wrist = lambda r: (r * math.cos(0.3) + a[2] * math.cos(phi), r * math.sin(0.3) + a[2] * math.sin(phi))  # noqa: E731
    assert len(arm.ik(*wrist(1.0), phi)) == 2                  # inside: the line meets the circle twice
    for r in (1.2, 1.2 * (1 + 1e-12), 1.2 * (1 - 1e-12), 0.2):  # on the boundary, within round-off
        (sol,) = arm.ik(*wrist(r), phi)
        assert np.allclose(arm.fk(sol)[:2], wrist(r), atol=1e-9)
    assert arm.ik(*wrist(1.2 * (1 + 1e-6)), phi) == []         # out of reach
    assert arm.ik(*wrist(0.1), phi) == []                      # inside the inner hole
    assert BOUNDARY_TOL < 1e-6


def test_jacobians_against_finite_differences():
    rng = np.random.default_rng(52)
    arm = Planar3R((0.7, 0.5, 0.3))
    num = NumericRobot(load_robot("planar3r"))
    for _ in range(5):
        theta, rate = rng.uniform(-2, 2, (2, 3))
        h = 1e-6
        pose = lambda t: np.array(arm.fk(t))[[2, 0, 1]]  # (phi, x, y): the twist's order  # noqa: E731
        fd = np.column_stack([(pose(theta + h * e) - pose(theta - h * e)) / (2 * h) for e in np.eye(3)])
        assert rel(arm.jacobian(theta), fd) < 1e-8
        fd_dot = (arm.jacobian(theta + h * rate) - arm.jacobian(theta - h * rate)) / (2 * h)
        assert rel(arm.jacobian_dot(theta, rate), fd_dot) < 1e-8
        # the zoo's planar3r (a = 1 m) through the 3-D numeric Jacobian: rows omega_z, v_x, v_y
        J3 = num.jacobian(theta)
        assert rel(ARM.jacobian(theta), J3[[2, 3, 4]]) < 1e-14


def test_rates_accelerations_and_singular_pose():
    """The rate and acceleration problems against the twist and twist rate written out by
    hand (not through J or Jdot): with phi_k = theta_1 + ... + theta_k, u_k = (cos phi_k,
    sin phi_k) and n_k = E u_k, the end effector p = sum a_k u_k moves with
    pdot = sum a_k phidot_k n_k and pddot = sum a_k (phiddot_k n_k - phidot_k^2 u_k)."""
    rng = np.random.default_rng(53)
    theta, rate, acc = rng.uniform(-2, 2, (3, 3))
    phi, phid, phidd = np.cumsum(theta), np.cumsum(rate), np.cumsum(acc)
    u, n = np.c_[np.cos(phi), np.sin(phi)], np.c_[-np.sin(phi), np.cos(phi)]
    a = np.array(ARM.a)[:, None]
    t = np.r_[phid[-1], (a * phid[:, None] * n).sum(axis=0)]
    tdot = np.r_[phidd[-1], (a * (phidd[:, None] * n - phid[:, None] ** 2 * u)).sum(axis=0)]
    assert rel(ARM.twist(theta, rate), t) < 1e-12
    assert rel(ARM.joint_rates(theta, t), rate) < 1e-12
    assert rel(ARM.joint_accelerations(theta, rate, tdot), acc) < 1e-12
    for stretched in ([0.3, 0.0, 0.2], [0.3, math.pi, 0.2]):
        with pytest.raises(SingularPoseError, match="singular pose, theta2"):
            ARM.joint_rates(stretched, [1, 0, 0])
        with pytest.raises(SingularPoseError):
            ARM.wrench(stretched, [1, 1, 1])
    with pytest.raises(ValueError, match="three positive link lengths"):
        Planar3R((1, -1, 1))
    with pytest.raises(ValueError, match="not a planar 3R arm"):
        Planar3R.from_robot(load_robot("puma560"))


@pytest.mark.parametrize("name", ["puma560", "stanford"])
def test_decoupled_blocks_rates_and_statics(name):
    robot = load_robot(name)
    arm = DecoupledArm(robot)
    num = NumericRobot(robot)
    rng = np.random.default_rng(54)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 6)
        if not robot.links[2].revolute:
            q[2] = rng.uniform(0.2, 0.8)                     # the Stanford arm's prismatic joint
        c = arm.wrist_center(q)
        for e, o in num.axes(num.frames(q))[3:]:            # c lies on the three wrist axes
            assert np.linalg.norm(np.cross(c - o, e)) < 1e-12
        J = arm.jacobian(q)
        J11, J12, J21 = arm.blocks(q)
        assert np.abs(J[3:, 3:]).max() < 1e-12
        # independently: the flange Jacobian with its linear part moved to the wrist centre
        Jn = num.jacobian(q)
        p = num.fk(q)[:3, 3]
        moved = Jn.copy()
        moved[3:] = Jn[3:] + np.cross(Jn[:3].T, c - p).T
        assert rel(J, moved) < 1e-12
        assert np.linalg.det(J) == pytest.approx(-np.linalg.det(J12) * np.linalg.det(J21), rel=1e-10)
        twist = rng.normal(size=6)
        assert rel(arm.joint_rates(q, twist), np.linalg.solve(J, twist)) < 1e-10
        tau = rng.normal(size=6)
        assert rel(arm.wrench(q, tau), np.linalg.solve(J.T, tau)) < 1e-10
        # at the tool point: the flange twist of the computed rates, and J_n^T w_n = tau
        qd = arm.joint_rates(q, twist, point="tool")
        assert rel(Jn @ qd, twist) < 1e-10
        assert rel(Jn.T @ arm.wrench(q, tau, point="tool"), tau) < 1e-10


@pytest.mark.pinocchio
def test_decoupled_jacobian_against_pinocchio():
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.verify.pinocchio_model import build
    robot = load_robot("puma560")
    arm = DecoupledArm(robot)
    pm, data, tool = build(robot, {})
    q = np.random.default_rng(55).uniform(-1.5, 1.5, 6)
    pin.forwardKinematics(pm, data, q)
    pin.updateFramePlacements(pm, data)
    J = pin.computeFrameJacobian(pm, data, q, tool, pin.LOCAL_WORLD_ALIGNED)   # [v; omega]
    v, w = J[:3], J[3:]
    p = data.oMf[tool].translation
    moved = np.r_[w, v + np.cross(w.T, arm.wrist_center(q) - p).T]
    assert rel(arm.jacobian(q), moved) < 1e-12


@pytest.mark.pinocchio
@pytest.mark.parametrize("table", ["puma560", str(DATA / "puma560_flange.toml")], ids=["d6=0", "d6=0.1"])
def test_decoupled_point_transfer_against_pinocchio(table):
    """Twists and wrenches at a point P off the wrist centre: J_P qd = t and J_P^T w = tau,
    J_P Pinocchio's Jacobian of a frame at P (rows [v; omega] reordered to [omega; v]), for
    P the tool point (0.1 m from the centre along z6 for the flange table, d6 = 0.1 m) and
    a point of the last link off and across its axis, given in base-frame axes."""
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.verify.pinocchio_model import build
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TableWarning)      # the Puma's inertias, kept as given
        robot = load_robot(table)
    arm = DecoupledArm(robot)
    pm, _, tool = build(robot, {})
    local = np.array([0.12, -0.08, 0.15])                  # P in the last frame {6}
    flange = pm.frames[tool]
    at_p = pm.addFrame(pin.Frame("P", flange.parentJoint, flange.placement * pin.SE3(np.eye(3), local),
                                 pin.FrameType.OP_FRAME))
    data = pm.createData()
    rng = np.random.default_rng(58)
    for q in rng.uniform(-1.5, 1.5, (3, 6)):
        pin.forwardKinematics(pm, data, q)
        pin.updateFramePlacements(pm, data)
        T = arm.kin.fk(q)
        p = T[:3, :3] @ local + T[:3, 3]
        assert np.linalg.norm(data.oMf[at_p].translation - p) < 1e-12
        assert np.linalg.norm(T[:3, 3] - arm.wrist_center(q)) == pytest.approx(float(robot.links[5].d))
        for frame, point in ((tool, "tool"), (at_p, p)):
            J = pin.computeFrameJacobian(pm, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
            J_P = np.r_[J[3:], J[:3]]
            t, tau = rng.normal(size=(2, 6))
            assert rel(J_P @ arm.joint_rates(q, t, point=point), t) < 1e-10
            assert rel(J_P.T @ arm.wrench(q, tau, point=point), tau) < 1e-10


def test_singularity_classification():
    arm = DecoupledArm(load_robot("puma560"))
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert arm.singularity(q)["kind"] == "none"
    wrist = q.copy()
    wrist[4] = 0.0                                           # joints 4 and 6 aligned
    s = arm.singularity(wrist)
    assert s["kind"] == "wrist" and abs(s["det_J12"]) < 1e-12 and s["cond_J12"] > 1e12
    with pytest.raises(np.linalg.LinAlgError, match="wrist singularity"):
        arm.joint_rates(wrist, np.ones(6))
    # the elbow singularity: the wrist centre on the boundary of the workspace (elbow
    # stretched), found by bisection on q3 where det J21 changes sign
    f = lambda t: arm.singularity(np.r_[q[:2], t, q[3:]])["det_J21"]  # noqa: E731
    lo, hi = -np.pi, 0.3
    assert np.sign(f(lo)) != np.sign(f(hi))
    for _ in range(80):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if np.sign(f(mid)) == np.sign(f(lo)) else (lo, mid)
    assert arm.singularity(np.r_[q[:2], lo, q[3:]])["kinds"] == ("elbow",)


def test_not_decoupled():
    with pytest.raises(NotDecoupledError, match="the axes of joints 4 and 6 do not intersect"):
        DecoupledArm(load_robot("ur5"))
    with pytest.raises(NotDecoupledError, match="6 joints"):
        DecoupledArm(load_robot("panda"))


def test_general_analysis_with_the_generated_jacobian_dot(zoo_module):
    """tdot = J qdd + Jdot qd against finite differences of the twist along the motion, and
    the inverse problems against solutions that do not go through the code's solver: for
    the square UR5 the rates and wrench the torques and twists were made from; for the
    7-joint Panda the minimum-norm rates J^T (J J^T)^-1 t and the least-squares wrench of
    the normal equations (J J^T) w = J tau, each a 6x6 solve."""
    for name in ("ur5", "panda"):
        robot = load_robot(name)
        gen = zoo_module(name)
        rng = np.random.default_rng(56)
        q, qd, qdd = rng.uniform(-1, 1, (3, robot.n))
        h = 1e-6
        twist = lambda t: gen.jacobian(q + qd * t + qdd * t * t / 2) @ (qd + qdd * t)  # noqa: E731
        J, Jd = gen.jacobian(q), gen.jacobian_dot(q, qd)
        tdot = analysis.twist_rate(J, Jd, qd, qdd)
        tdot_fd = (twist(h) - twist(-h)) / (2 * h)
        assert rel(tdot, tdot_fd) < 1e-7
        w0, tau = rng.normal(size=6), rng.normal(size=robot.n)
        assert analysis.torques(J, w0) @ qd == pytest.approx(w0 @ (J @ qd), rel=1e-12)  # power
        assert rel(analysis.wrench(J, J.T @ w0), w0) < 1e-10    # tau in the range of J^T
        if robot.n == 6:
            assert rel(analysis.joint_rates(J, J @ qd), qd) < 1e-10
            assert rel(analysis.joint_accelerations(J, Jd, qd, tdot_fd), qdd) < 1e-7
            assert rel(J.T @ analysis.wrench(J, tau), tau) < 1e-10
        else:
            min_norm = lambda t: J.T @ np.linalg.solve(J @ J.T, t)  # noqa: E731
            t = rng.normal(size=6)
            assert rel(analysis.joint_rates(J, t), min_norm(t)) < 1e-10
            # tdot - Jdot qd = J qdd: the minimum-norm qdd is qdd projected on J's row space
            assert rel(analysis.joint_accelerations(J, Jd, qd, tdot_fd), min_norm(J @ qdd)) < 1e-7
            assert rel(analysis.wrench(J, tau), np.linalg.solve(J @ J.T, J @ tau)) < 1e-10
        info = analysis.summary(J)
        sv = np.linalg.svd(J, compute_uv=False)
        assert info["rank"] == 6 and info["manipulability"] == pytest.approx(math.sqrt(np.linalg.det(J @ J.T)))
        assert info["condition"] == pytest.approx(sv[0] / sv[-1])


def test_near_singular_warns():
    J = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 1e-12])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        analysis.joint_rates(J, np.ones(6))
    assert any(issubclass(w.category, analysis.SingularityWarning) for w in caught)


def _run(*args):
    return subprocess.run([sys.executable, "-m", "eomgen", *args], cwd=REPO, capture_output=True, text=True)


def test_cli_analyze_and_plot(tmp_path):
    r = _run("analyze", "puma560", "--q", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6")
    assert r.returncode == 0 and "rank 6 of 6" in r.stdout and "singularity: none" in r.stdout
    r = _run("analyze", "puma560", "--q", "0.1")
    assert r.returncode == 2 and "--q: expected 6 joint values for puma560, got 1" in r.stderr
    pytest.importorskip("matplotlib")
    out = tmp_path / "ik.png"
    r = _run("plot", "planar3r", "--pose", "1.5", "1.0", "0.5", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10000
    r = _run("plot", "planar3r", "--pose", "5", "5", "0", "-o", str(tmp_path / "no.png"))
    assert r.returncode == 2 and "out of reach" in r.stderr and not (tmp_path / "no.png").exists()
    assert GENERATED.is_dir()
