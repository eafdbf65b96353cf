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

from derive import load_robot
from derive.verify.numeric import NumericRobot
from tests.conftest import REPO, rel


def _run(*args):
    return subprocess.run([sys.executable, "-m", "derive", "analyze", *args], cwd=REPO,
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
            (("planar3r", "--q", "0", "1", "0", "--twist", "1", "2"), "--twist: expected 3 values"),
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
