"""`eomgen analyze` solves the lecture's rate, acceleration and static problems. Expected
values: the lecture's worked example and closed forms by hand (planar arms), the plain
numpy reference's Jacobian (derive.verify.numeric, independent of the symbolic chain the
command evaluates) and finite differences of its twist along the motion."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest

from eomgen import load_robot
from eomgen.derive.analysis.decoupled import DecoupledArm, NotDecoupledError
from eomgen.derive.verify.numeric import NumericRobot
from tests.conftest import REPO, rel


def _run(*args):
    return subprocess.run([sys.executable, "-m", "eomgen", "analyze", *args], cwd=REPO,
                          capture_output=True, text=True)


def _numbers(stdout: str, prefix: str) -> np.ndarray:
    """The numbers after the last ': ' of the line starting with `prefix` (closed forms
    in "(= ...)" dropped)."""
    (line,) = [x for x in stdout.splitlines() if x.startswith(prefix)]
    tail = re.sub(r"\(= [^)]*\)", "", line.rsplit(": ", 1)[1])
    return np.array([float(x) for x in re.findall(r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?", tail)])


def test_the_lecture_worked_example():
    """a = 1 m, theta = 45 deg each, tau = (2, 2, 1) N m: n = 1 - sqrt(2) N m and
    f = (-1, -1) N (the hand solution is in test_analysis.test_lecture_example_wrench),
    in the lecture's planar 3 x 3 form with det J = a1 a2 sin(theta2)."""
    r = _run("planar3r", "--deg", "--q", "45", "45", "45", "--tau", "2", "2", "1")
    assert r.returncode == 0, r.stderr
    assert "n = -0.414214 (= 1 - √2) N·m, f = (-1, -1) N" in r.stdout
    assert "planar arm in the x0-y0 plane" in r.stdout
    assert f"det J = a1 a2 sin θ2 = {math.sin(math.pi / 4):.6g}" in r.stdout
    s = math.sqrt(2) / 2     # J's columns [1; E r_i] by hand: r_1 = (0, 1 + 2s), ...
    J = np.array([[1, 1, 1], [-(1 + 2 * s), -(1 + s), -s], [0, -s, -s]])
    rows = re.findall(r"\[\[?([^\[\]]+)\]", r.stdout.split("E = [[0, -1], [1, 0]]):")[1])[:3]
    assert rel(np.array([[float(x) for x in row.split()] for row in rows]), J) < 1e-6


def test_planar_rates_and_accelerations_against_hand_formulas():
    """The planar 3R arm (a = 1 m): omega = the sum of the rates, v = d/dt of the end
    point (cos phi_1 + cos phi_2 + cos phi_3, sin ...), phi_k = theta_1 + ... + theta_k,
    and the twist rate by central differences of that twist along the motion."""
    rng = np.random.default_rng(81)
    theta, rate, acc = rng.uniform(-1.5, 1.5, (3, 3))

    def twist(t):
        th, w = theta + rate * t + acc * t * t / 2, rate + acc * t
        phi, dphi = np.cumsum(th), np.cumsum(w)
        return np.r_[dphi[-1], -(np.sin(phi) * dphi).sum(), (np.cos(phi) * dphi).sum()]
    h = 1e-5
    tdot = (twist(h) - twist(-h)) / (2 * h)
    f = lambda v: [f"{x:.17g}" for x in v]  # noqa: E731
    r = _run("planar3r", "--q", *f(theta), "--qd", *f(rate), "--qdd", *f(acc),
             "--twist", *f(twist(0)), "--twist-rate", *f(tdot))
    assert r.returncode == 0, r.stderr
    assert rel(_numbers(r.stdout, "twist t = J q̇"), twist(0)) < 1e-5
    assert rel(_numbers(r.stdout, "twist rate ṫ"), tdot) < 1e-5
    assert rel(_numbers(r.stdout, "joint rates q̇"), rate) < 1e-5
    assert rel(_numbers(r.stdout, "joint accelerations q̈"), acc) < 1e-5
    # degrees in and out: the same motion
    d = np.degrees
    r = _run("planar3r", "--deg", "--q", *f(d(theta)), "--qd", *f(d(rate)), "--qdd", *f(d(acc)))
    assert rel(_numbers(r.stdout, "twist t = J q̇"), twist(0) * [180 / math.pi, 1, 1]) < 1e-5
    assert rel(_numbers(r.stdout, "twist rate ṫ"), tdot * [180 / math.pi, 1, 1]) < 1e-5
    assert "deg/s²" in r.stdout


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_spatial_problems_against_the_numpy_reference(name):
    """Twist, joint rates, twist rate, joint accelerations, wrench and torques of a
    decoupled (the Puma's two 3x3 systems) and a general 6R arm, against 6x6 solves with
    the plain numpy reference's Jacobian and finite differences of its twist."""
    robot = load_robot(name)
    num = NumericRobot(robot)
    rng = np.random.default_rng(82)
    q, qd, qdd = rng.uniform(-1, 1, (3, 6))
    J = num.jacobian(q)                       # rows [omega; v], origin of frame n
    h = 1e-6
    twist = lambda t: num.jacobian(q + qd * t + qdd * t * t / 2) @ (qd + qdd * t)  # noqa: E731
    tdot = (twist(h) - twist(-h)) / (2 * h)
    t, w, tau = rng.normal(size=(3, 6))
    f = lambda v: [f"{x:.17g}" for x in v]  # noqa: E731
    r = _run(name, "--q", *f(q), "--qd", *f(qd), "--qdd", *f(qdd), "--twist", *f(t),
             "--twist-rate", *f(tdot), "--tau", *f(tau), "--wrench", *f(w))
    assert r.returncode == 0, r.stderr
    assert rel(_numbers(r.stdout, "twist t = J q̇"), J @ qd) < 1e-5
    assert rel(_numbers(r.stdout, "twist rate ṫ"), tdot) < 1e-5
    assert rel(_numbers(r.stdout, "joint rates q̇"), np.linalg.solve(J, t)) < 1e-5
    Jdot_qd = tdot - J @ qdd
    assert rel(_numbers(r.stdout, "joint accelerations q̈"), qdd) < 1e-5
    assert rel(_numbers(r.stdout, "statics: the wrench"), np.linalg.solve(J.T, tau)) < 1e-5
    assert rel(_numbers(r.stdout, "statics: joint torques"), J.T @ w) < 1e-5
    assert np.abs(Jdot_qd).max() > 0.01      # the acceleration test needs a real Jdot qd


def test_errors_are_one_line_with_exit_2():
    for args, message in [
            (("planar3r", "--q", "0", "1", "0", "--twist", "1", "2"), "--twist: expected 3 (in the plane) or 6 values"),
            (("puma560", "--q", "qn", "--qdd", *"123456"), "need the joint rates --qd"),
            (("puma560", "--q", "qn", "--deg"), "a named configuration is in radians"),
            (("puma560", "--q", "0", "0", "0", "0", "0", "0", "--tau", "1", "nan", *"1111"),
             "--tau: expected finite numbers"),
            (("puma560", "--q", *"000000", "--twist", *"123456"), "singularity at q"),
            (("ur5", "--q", *"000000", "--tau", *"1234"), "--tau: expected 6 values")]:
        r = _run(*args)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_near_singular_solution_warns_once():
    """The planar arm stretched (theta2 = 1e-9): a solution with a warning, not an error."""
    r = _run("planar3r", "--q", "0.3", "1e-9", "0.2", "--twist", "1", "0", "0")
    assert r.returncode == 0 and "near a singularity" in r.stderr
    assert r.stderr.count("warning") == 1


def test_singularities_named():
    """The Puma 560's three singularities by their closed forms (a2, a3, d4 of its table):
    wrist q5 = 0; elbow stretched at q3 = -atan2(d4, a3); shoulder (the wrist centre in
    the plane through axis 1 parallel to axis 2) at q2 = atan2(a2 + a3 c3 - d4 s3,
    a3 s3 + d4 c3)."""
    robot = load_robot("puma560")
    a2, a3, d4 = float(robot.links[1].a), float(robot.links[2].a), float(robot.links[3].d)
    q3 = 0.3
    shoulder = math.atan2(a2 + a3 * math.cos(q3) - d4 * math.sin(q3),
                          a3 * math.sin(q3) + d4 * math.cos(q3))
    for q, kind in (([0.1, 0.2, 0.3, 0.4, 0.0, 0.6], "wrist"),
                    ([0.1, 0.2, -math.atan2(d4, a3), 0.4, 0.5, 0.6], "elbow"),
                    ([0.1, shoulder, q3, 0.4, 0.5, 0.6], "shoulder"),
                    ([0.1, 0.2, 0.3, 0.4, 0.5, 0.6], "none")):
        r = _run("puma560", "--q", *[f"{x:.17g}" for x in q])
        assert r.returncode == 0 and f"singularity: {kind}\n" in r.stdout, (kind, r.stdout)
        assert "distance to each: shoulder" in r.stdout


def test_review_cases():
    """A decoupled arm's twist-rate problem goes through the same singularity check as its
    twist problem; degrees for statics; planar arms take 3 or 6 components; a planar arm
    whose later axes point the other way is labelled so; negative exponents are numbers;
    huge values and coincident wrist axes are one-line errors or plain answers."""
    r = _run("puma560", "--q", "0", "0.5", "-1", "0", "0", "0", "--qd", *"111111",
             "--twist-rate", *"100000")
    assert r.returncode == 2 and "wrist singularity" in r.stderr
    # --deg changes angles, not torques: the worked example's wrench from 45 deg and pi/4
    deg = _run("planar3r", "--deg", "--q", "45", "45", "45", "--wrench", "1", "-1", "-1")
    rad = _run("planar3r", "--q", *[f"{math.pi / 4:.17g}"] * 3, "--wrench", "1", "-1", "-1",
               "--twist", "1", "0", "0", "0", "0", "0")
    assert rel(_numbers(deg.stdout, "statics: joint torques"), _numbers(rad.stdout, "statics: joint torques")) < 1e-6
    s = math.sqrt(2) / 2                      # tau = J^T w by hand, w = (1, -1, -1)
    J = np.array([[1, 1, 1], [-(1 + 2 * s), -(1 + s), -s], [0, -s, -s]])
    assert rel(_numbers(deg.stdout, "statics: joint torques"), J.T @ [1, -1, -1]) < 1e-5
    assert "= 2 + √2" in deg.stdout
    # a spatial twist of a planar arm: omega_x is off the plane, the rates are zero
    assert np.abs(_numbers(rad.stdout, "joint rates")).max() == 0
    r = _run("planar3r", "--q", "0.1", "-2e-3", "0.3", "--qd", "1", "-1E-1", "2")
    assert r.returncode == 0 and "(0.1 rad, -0.002 rad, 0.3 rad)" in r.stdout, r.stderr
    r = _run("planar3r", "--q", "0.1", "0.2", "0.3", "--tau", "1e31", "1", "1")
    assert r.returncode == 2 and "--tau: expected numbers of magnitude at most 1e+30" in r.stderr


def test_planar_axes_against_the_normal(tmp_path):
    """Joint 1 about z0, joints 2 and 3 about -z0 (alpha1 = pi): by hand the columns are
    [1; E r_1], [-1; -E r_2], [-1; -E r_3]; and three wrist axes on one line are not a
    wrist centre (not decoupled), not an error."""
    link = 'joint = "revolute"\na = 1.0\nalpha = {alpha}\nd = 0.0\nmass = 1.0\n' \
           'inertia = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0]\n'
    table = tmp_path / "flip.toml"
    table.write_text('name = "flip"\n' + "".join(
        "[[links]]\n" + link.format(alpha=a) for a in ('"pi"', 0.0, 0.0)))
    r = _run(str(table), "--q", "0.3", "0.4", "0.5")
    assert r.returncode == 0, r.stderr
    assert "[±1; ±E r_i] (− for axes against it)" in r.stdout
    rows = re.findall(r"\[\[?([^\[\]]+)\]", r.stdout.split("E = [[0, -1], [1, 0]]):")[1])[:1]
    assert [float(x) for x in rows[0].split()] == [1, -1, -1]
    col = tmp_path / "col.toml"
    col.write_text('name = "col"\n' + "".join(                # joints 4-6 about one line
        "[[links]]\n" + link.format(alpha=0.0).replace("a = 1.0", f"a = {a}") for a in (1, 1, 1, 0, 0, 0)))
    r = _run(str(col), "--q", *"123456", "--twist", "1", "0", "0")
    assert r.returncode == 0 and "planar arm" in r.stdout, r.stderr
    with pytest.raises(NotDecoupledError, match="the axes of joints 4, 5 and 6 are one line"):
        DecoupledArm(load_robot(col))


def test_closed_forms():
    from eomgen.derive.present.analyze import closed_form
    assert closed_form(1 - math.sqrt(2)) == "1 - √2"
    assert closed_form(math.sqrt(2) / 2) == "√2/2" and closed_form(-math.sqrt(3) / 2) == "-√3/2"
    assert closed_form((1 + math.sqrt(3)) / 2) == "(1 + √3)/2"
    assert closed_form(0.5) is None and closed_form(2.0) is None and closed_form(0.123456789) is None
    assert closed_form(1 - math.sqrt(2) + 1e-9) is None
