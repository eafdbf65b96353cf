"""Singularities of decoupled arms told apart: shoulder, elbow and wrist, each named, with
its distance, a SingularityWarning near it and a LinAlgError at it; one threshold
(general.WARN_COND) for the decoupled, planar and general analyses.

Expected values never come from derive's kinematics: joint axes and the wrist centre C
from a standard-DH product written here (the Puma 560 and the Stanford arm, constants
copied from derive/tables/robots/*.toml) or from the Robotics Toolbox's fkine_all (the
IRB 140, a skewed arm); J21 = [e_j x (c - o_j)] (e_j for a prismatic joint) built from
those with numpy; the singular joint values and the distances from closed forms by hand.
The blocks are near singular where cond > WARN_COND = 1e8 and rank deficient (the
LinAlgError) where cond >= 1/(3 eps), about 1.5e15, numpy's matrix_rank tolerance.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from eomgen import load_robot
from eomgen.derive import analysis
from eomgen.derive.analysis.decoupled import DecoupledArm
from eomgen.derive.analysis.general import WARN_COND, SingularityWarning
from eomgen.derive.analysis.planar import Planar3R, SingularPoseError

# derive/tables/robots/puma560.toml (standard DH): a2, a3, d3, d4 in metres
PUMA = dict(a2=0.4318, a3=0.0203, d3=0.15005, d4=0.4318)
PUMA_DH = [(0.0, math.pi / 2, 0.672, 0.0, "R"), (0.4318, 0.0, 0.0, 0.0, "R"),
           (0.0203, -math.pi / 2, 0.15005, 0.0, "R"), (0.0, math.pi / 2, 0.4318, 0.0, "R"),
           (0.0, -math.pi / 2, 0.0, 0.0, "R"), (0.0, 0.0, 0.0, 0.0, "R")]
# derive/tables/robots/stanford.toml: (a, alpha, d, theta, joint); joint 3 slides along z2
STANFORD_DH = [(0.0, -math.pi / 2, 0.412, 0.0, "R"), (0.0, math.pi / 2, 0.154, 0.0, "R"),
               (0.0203, 0.0, 0.0, -math.pi / 2, "P"), (0.0, -math.pi / 2, 0.0, 0.0, "R"),
               (0.0, math.pi / 2, 0.0, 0.0, "R"), (0.0, 0.0, 0.0, 0.0, "R")]
RANK_COND = 1 / (3 * np.finfo(float).eps)


# -- independent references --------------------------------------------------------------
def dh_frames(dh, q) -> list[np.ndarray]:
    """^0T_i, i = 0..6, of a standard-DH table: A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha),
    the joint variable added to theta (R) or d (P)."""
    T, out = np.eye(4), [np.eye(4)]
    for (a, alpha, d, theta, joint), qi in zip(dh, q):
        theta, d = (theta + qi, d) if joint == "R" else (theta, d + qi)
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0, sa, ca, d], [0, 0, 0, 1]])
        out.append(T)
    return out


def reference(frames, joints="RRR"):
    """(C, axes, J21, J12) from frames 0..6: axis j is z_{j-1} through o_{j-1}; C is the
    origin of frame 4 (all arms here: the wrist axes meet there, a4 = a5 = d5 = 0)."""
    c = frames[4][:3, 3]
    axes = [(T[:3, 2], T[:3, 3]) for T in frames[:6]]
    J21 = np.column_stack([np.cross(e, c - o) if kind == "R" else e
                           for (e, o), kind in zip(axes[:3], joints)])
    J12 = np.column_stack([e for e, _ in axes[3:]])
    return c, axes, J21, J12


def toolbox_frames(model, q):
    return [T.A for T in model.fkine_all(q)]


def unit(v):
    return v / np.linalg.norm(v)


def plane_distance(point, on_plane, normal) -> float:
    return abs(float((point - on_plane) @ unit(normal)))


def expected_parallel(frames):
    """Shoulder and elbow distances by their geometric definitions, for revolute joints 2,
    3 with parallel axes: C from the plane through axis 1 parallel to axis 2, and C from the
    plane of axes 2 and 3."""
    c, axes, _, _ = reference(frames)
    (e1, o1), (e2, o2), (_, o3) = axes[:3]
    return plane_distance(c, o1, np.cross(e1, e2)), plane_distance(c, o2, np.cross(e2, o3 - o2))


@pytest.fixture(scope="module")
def puma():
    return DecoupledArm(load_robot("puma560"))


@pytest.fixture(scope="module")
def stanford():
    return DecoupledArm(load_robot("stanford"))


@pytest.fixture(scope="module")
def irb140():
    """The toolbox's ABB IRB 140 (a model written by others) and its DecoupledArm."""
    rtb = pytest.importorskip("roboticstoolbox")
    from eomgen.derive.tables.toolbox import robot_from_toolbox
    model = rtb.models.DH.IRB140()
    return model, DecoupledArm(robot_from_toolbox(model))


def no_warning(call, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return call(*args)


def check_singular(arm, q, kinds):
    """At q: exactly `kinds` named, rank deficient: LinAlgError naming them."""
    s = arm.singularity(q)
    assert s["kinds"] == kinds and s["kind"] == " and ".join(kinds)
    with pytest.raises(np.linalg.LinAlgError, match=f"{s['kind']} singularity"):
        arm.joint_rates(q, np.ones(6))
    with pytest.raises(np.linalg.LinAlgError, match=f"{s['kind']} singularity"):
        arm.wrench(q, np.ones(6))
    return s


def check_near(arm, q, kinds, J):
    """Near (not at) a singularity: the reference block J's cond lies between the two
    thresholds; `kinds` named, and both inverse problems warn and still solve."""
    cond = np.linalg.cond(J)
    assert WARN_COND < cond < RANK_COND / 10, cond        # precondition on the reference
    assert arm.singularity(q)["kinds"] == kinds
    for solve in (arm.joint_rates, arm.wrench):
        with pytest.warns(SingularityWarning, match=f"near a {' and '.join(kinds)} singularity"):
            assert np.all(np.isfinite(solve(q, np.ones(6))))


def check_regular(arm, q):
    s = no_warning(arm.singularity, q)
    assert s["kinds"] == () and s["kind"] == "none"
    no_warning(arm.joint_rates, q, np.ones(6))
    no_warning(arm.wrench, q, np.ones(6))


# -- Puma 560 ----------------------------------------------------------------------------
def test_puma_distances_are_the_geometric_ones(puma):
    """At seeded random states: shoulder_distance = C's distance from the plane through
    axis 1 parallel to axis 2 = |a2 c2 + a3 c23 - d4 s23|; elbow_distance = C's distance
    from the plane of axes 2, 3 = |a3 s3 + d4 c3|; cond of both blocks as numpy's of the
    hand-built ones, and cond J12 = sqrt((1 + |c5|) / (1 - |c5|)) (columns e4, e6 at angle q5, e5 normal
    to both: singular values sqrt(1 + |c5|), 1, sqrt(1 - |c5|))."""
    p = PUMA
    rng = np.random.default_rng(2101)
    for q in rng.uniform(-math.pi, math.pi, (6, 6)):
        s = puma.singularity(q)
        frames = dh_frames(PUMA_DH, q)
        _, _, J21, J12 = reference(frames)
        shoulder, elbow = expected_parallel(frames)
        q2, q3, q5 = q[1], q[2], q[4]
        assert shoulder == pytest.approx(abs(p["a2"] * math.cos(q2) + p["a3"] * math.cos(q2 + q3)
                                             - p["d4"] * math.sin(q2 + q3)), abs=1e-14)
        assert elbow == pytest.approx(abs(p["a3"] * math.sin(q3) + p["d4"] * math.cos(q3)), abs=1e-14)
        assert s["shoulder_distance"] == pytest.approx(shoulder, rel=1e-12)
        assert s["elbow_distance"] == pytest.approx(elbow, rel=1e-12)
        assert s["cond_J21"] == pytest.approx(np.linalg.cond(J21), rel=1e-10)
        c5 = abs(math.cos(q5))
        assert s["cond_J12"] == pytest.approx(math.sqrt((1 + c5) / (1 - c5)), rel=1e-10)
        assert s["det_J21"] == pytest.approx(np.linalg.det(J21), rel=1e-10)
        # det J21 = +-a2 (elbow)(shoulder): Craig's closed form, from the factors
        assert abs(s["det_J21"]) == pytest.approx(p["a2"] * elbow * shoulder, rel=1e-10)
        assert abs(s["det_J12"]) == pytest.approx(abs(math.sin(q5)), rel=1e-10)


def test_puma_wrist(puma):
    """q5 = 0 (axes 4 and 6 aligned): "wrist"; cond J12 = cot(q5/2) grows like 2/q5, the
    threshold WARN_COND crossed at q5 = 2 atan(1/WARN_COND)."""
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.0, 0.6])
    s = check_singular(puma, q, ("wrist",))
    assert abs(s["det_J12"]) < 1e-15 and s["cond_J12"] >= RANK_COND
    conds = [puma.singularity(np.r_[q[:4], h, q[5]])["cond_J12"] for h in (1e-1, 1e-3, 1e-5, 1e-7)]
    assert conds == pytest.approx([1 / math.tan(h / 2) for h in (1e-1, 1e-3, 1e-5, 1e-7)], rel=1e-7)
    assert all(a < b for a, b in zip(conds, conds[1:]))
    edge = 2 * math.atan(1 / WARN_COND)
    assert puma.singularity(np.r_[q[:4], 0.99 * edge, q[5]])["kinds"] == ("wrist",)
    assert puma.singularity(np.r_[q[:4], 1.01 * edge, q[5]])["kinds"] == ()
    near = np.r_[q[:4], 1e-10, q[5]]
    check_near(puma, near, ("wrist",), reference(dh_frames(PUMA_DH, near))[3])
    check_regular(puma, np.r_[q[:4], 1e-6, q[5]])


def test_puma_elbow(puma):
    """a3 s3 + d4 c3 = 0: q3 = -atan2(d4, a3) stretched (C at a2 + sqrt(a3^2 + d4^2) from
    axis 2) and q3 + pi folded (at |a2 - sqrt(a3^2 + d4^2)|); "elbow" at both, the elbow
    distance |a3 s3 + d4 c3| -> 0 and cond J21 -> infinity approaching."""
    p = PUMA
    reach = math.hypot(p["a3"], p["d4"])
    stretched = -math.atan2(p["d4"], p["a3"])
    for q3, from_axis2 in ((stretched, p["a2"] + reach), (stretched + math.pi, abs(p["a2"] - reach))):
        q = np.array([0.1, 0.2, q3, 0.4, 0.5, 0.6])
        c, axes, _, _ = reference(dh_frames(PUMA_DH, q))
        e2, o2 = axes[1]
        assert np.linalg.norm(np.cross(e2, c - o2)) == pytest.approx(from_axis2, abs=1e-12)
        s = check_singular(puma, q, ("elbow",))
        # folded, C is 0.5 mm from axis 2, which meets axis 1: near the shoulder plane too
        assert s["elbow_distance"] < 1e-15
        shoulder = expected_parallel(dh_frames(PUMA_DH, q))[0]
        assert s["shoulder_distance"] == pytest.approx(shoulder, rel=1e-10)
        steps = [puma.singularity(np.r_[q[:2], q3 + h, q[3:]]) for h in (1e-1, 1e-3, 1e-5, 1e-7)]
        dist = [t["elbow_distance"] for t in steps]
        assert dist == pytest.approx([abs(p["a3"] * math.sin(q3 + h) + p["d4"] * math.cos(q3 + h))
                                      for h in (1e-1, 1e-3, 1e-5, 1e-7)], rel=1e-8)
        assert all(a > b for a, b in zip(dist, dist[1:]))
        conds = [t["cond_J21"] for t in steps]
        assert all(a < b for a, b in zip(conds, conds[1:])) and conds[-1] > 1e6
        near = np.r_[q[:2], q3 + 1e-10, q[3:]]
        check_near(puma, near, ("elbow",), reference(dh_frames(PUMA_DH, near))[2])
        check_regular(puma, np.r_[q[:2], q3 + 1e-3, q[3:]])


def test_puma_shoulder_is_off_axis_1(puma):
    """The Puma's shoulder offset d3 keeps C at least d3 from axis 1 (C's coordinate along
    axis 2 is d3), so C is never on axis 1; J21 is singular instead when C lies in the
    plane through axis 1 parallel to axis 2, a2 c2 + a3 c23 - d4 s23 = 0, i.e.
    q2 = atan2(a2 + a3 c3 - d4 s3, a3 s3 + d4 c3) (or + pi), C then exactly d3 from
    axis 1. It is named "shoulder", never "elbow"."""
    p = PUMA
    rng = np.random.default_rng(2102)
    for q in rng.uniform(-math.pi, math.pi, (20, 6)):
        c = dh_frames(PUMA_DH, q)[4][:3, 3]
        assert math.hypot(c[0], c[1]) >= p["d3"] - 1e-12
    for q3 in (-0.7, 0.3, 2.0):
        X = p["a2"] + p["a3"] * math.cos(q3) - p["d4"] * math.sin(q3)
        Y = p["a3"] * math.sin(q3) + p["d4"] * math.cos(q3)
        for q2 in (math.atan2(X, Y), math.atan2(X, Y) + math.pi):
            q = np.array([0.1, q2, q3, 0.4, 0.5, 0.6])
            frames = dh_frames(PUMA_DH, q)
            c = frames[4][:3, 3]
            assert math.hypot(c[0], c[1]) == pytest.approx(p["d3"], abs=1e-12)
            assert abs(np.linalg.det(reference(frames)[2])) < 1e-15      # singular indeed
            s = check_singular(puma, q, ("shoulder",))
            assert s["shoulder_distance"] < 1e-15 and s["elbow_distance"] > 0.1
            dist = [puma.singularity(np.r_[q[0], q2 + h, q[2:]])["shoulder_distance"]
                    for h in (1e-1, 1e-3, 1e-5, 1e-7)]
            assert all(a > b for a, b in zip(dist, dist[1:])) and dist[-1] < 1e-6
            near = np.r_[q[0], q2 + 1e-10, q[2:]]
            check_near(puma, near, ("shoulder",), reference(dh_frames(PUMA_DH, near))[2])
            check_regular(puma, np.r_[q[0], q2 + 1e-3, q[2:]])


def test_puma_regular_and_all_three(puma):
    """qn of the table (a dexterous pose) is regular; the stretched elbow in the shoulder
    plane with q5 = 0 is all three."""
    check_regular(puma, np.array([0, math.pi / 4, -math.pi, 0, math.pi / 4, 0]))
    p = PUMA
    q3 = -math.atan2(p["d4"], p["a3"])
    X = p["a2"] + p["a3"] * math.cos(q3) - p["d4"] * math.sin(q3)
    q = np.array([0.3, math.atan2(X, 0.0), q3, 0.2, 0.0, 0.1])
    s = check_singular(puma, q, ("shoulder", "elbow", "wrist"))
    assert s["kind"] == "shoulder and elbow and wrist"


# -- ABB IRB 140 (the Robotics Toolbox's model) -------------------------------------------
def test_irb140_three_kinds(irb140):
    """No shoulder offset (a1 = 0.07 m along the arm): C's distance from axis 1 is
    |a1 + a2 c2 - d4 s23| and the shoulder singularity puts C on axis 1, at
    q2 = acos(-a1 / R) - phi with R cos phi = a2 - d4 s3, R sin phi = d4 c3; the elbow at
    c3 = 0 (q3 = -pi/2 stretched, +pi/2 folded); the wrist at q5 = 0."""
    model, arm = irb140
    a1, a2, d4 = model.links[0].a, model.links[1].a, model.links[3].d
    rng = np.random.default_rng(2103)
    for q in rng.uniform(-math.pi, math.pi, (6, 6)):         # the distances, geometrically
        frames = toolbox_frames(model, q)
        c, _, J21, _ = reference(frames)
        s = arm.singularity(q)
        shoulder, elbow = expected_parallel(frames)
        assert shoulder == pytest.approx(math.hypot(c[0], c[1]), abs=1e-14)
        assert shoulder == pytest.approx(abs(a1 + a2 * math.cos(q[1])
                                             - d4 * math.sin(q[1] + q[2])), abs=1e-14)
        assert elbow == pytest.approx(abs(d4 * math.cos(q[2])), abs=1e-14)
        assert s["shoulder_distance"] == pytest.approx(shoulder, rel=1e-12)
        assert s["elbow_distance"] == pytest.approx(elbow, rel=1e-12)
        assert s["cond_J21"] == pytest.approx(np.linalg.cond(J21), rel=1e-10)
        c5 = abs(math.cos(q[4]))
        assert s["cond_J12"] == pytest.approx(math.sqrt((1 + c5) / (1 - c5)), rel=1e-10)
    base = np.array([0.2, 0.3, 0.4, 0.5, 0.6, 0.7])
    check_regular(arm, base)

    def shoulder_q2(q3):
        R = math.hypot(a2 - d4 * math.sin(q3), d4 * math.cos(q3))
        return math.acos(-a1 / R) - math.atan2(d4 * math.cos(q3), a2 - d4 * math.sin(q3))

    q = np.r_[base[0], shoulder_q2(base[2]), base[2:]]
    c = reference(toolbox_frames(model, q))[0]
    assert math.hypot(c[0], c[1]) < 1e-15                      # C on axis 1
    check_singular(arm, q, ("shoulder",))
    dist = [arm.singularity(np.r_[q[0], q[1] + h, q[2:]])["shoulder_distance"]
            for h in (1e-2, 1e-4, 1e-6)]
    assert all(a > b for a, b in zip(dist, dist[1:])) and dist[-1] < 1e-6
    near = np.r_[q[0], q[1] + 1e-10, q[2:]]
    check_near(arm, near, ("shoulder",), reference(toolbox_frames(model, near))[2])

    for q3 in (-math.pi / 2, math.pi / 2):
        q = np.r_[base[:2], q3, base[3:]]
        assert arm.singularity(q)["elbow_distance"] < 1e-15
        check_singular(arm, q, ("elbow",))
        near = np.r_[base[:2], q3 + 1e-10, base[3:]]
        check_near(arm, near, ("elbow",), reference(toolbox_frames(model, near))[2])

    q = np.r_[base[:4], 0.0, base[5]]
    check_singular(arm, q, ("wrist",))
    near = np.r_[base[:4], 1e-10, base[5]]
    check_near(arm, near, ("wrist",), reference(toolbox_frames(model, near))[3])

    # stretched (q3 = -pi/2, C at a2 + d4 along link 2) with C on axis 1: both at once
    q = np.r_[base[0], math.acos(-a1 / (a2 + d4)), -math.pi / 2, base[3:]]
    check_singular(arm, q, ("shoulder", "elbow"))
    check_singular(arm, np.r_[q[:4], 0.0, q[5]], ("shoulder", "elbow", "wrist"))


# -- Stanford arm (prismatic joint 3) -----------------------------------------------------
def test_stanford_prismatic_elbow_and_offset_shoulder(stanford):
    """Joint 3 slides along z2, perpendicular to axis 2; C - o1 = (0, d2 - a3, q3) in
    frame 2, so elbow_distance = C's distance from the plane through axis 2 normal to the
    slide = |q3| and shoulder_distance = |q3 s2|: det J21 = +-q3^2 s2 (the classic
    Stanford det J = -q3^2 s2 s5). q2 = 0 (the slide along axis 1, C at d2 - a3 from it)
    is "shoulder"; q3 = 0 (C on axis 2; outside the slide's 0.3-1.27 m range) is a double
    root, "shoulder and elbow"."""
    rng = np.random.default_rng(2104)
    for q in rng.uniform(-math.pi, math.pi, (6, 6)):
        frames = dh_frames(STANFORD_DH, q)
        c, axes, J21, _ = reference(frames, "RRP")
        (e1, o1), (e2, o2), (e3, _) = axes[:3]
        s = stanford.singularity(q)
        assert plane_distance(c, o2, e3) == pytest.approx(abs(q[2]), abs=1e-14)
        assert plane_distance(c, o1, np.cross(e1, e2)) == pytest.approx(
            abs(q[2] * math.sin(q[1])), abs=1e-14)
        assert s["elbow_distance"] == pytest.approx(abs(q[2]), rel=1e-12)
        assert s["shoulder_distance"] == pytest.approx(abs(q[2] * math.sin(q[1])), rel=1e-12)
        assert s["det_J21"] == pytest.approx(np.linalg.det(J21), rel=1e-10)
        assert abs(s["det_J21"]) == pytest.approx(q[2] ** 2 * abs(math.sin(q[1])), rel=1e-10)
    base = np.array([0.2, 0.7, 0.5, 0.4, 0.6, 0.3])
    check_regular(stanford, base)
    q = np.r_[base[0], 0.0, base[2:]]
    c = reference(dh_frames(STANFORD_DH, q), "RRP")[0]
    assert math.hypot(c[0], c[1]) == pytest.approx(0.154 - 0.0203, abs=1e-12)
    check_singular(stanford, q, ("shoulder",))
    near = np.r_[base[0], 1e-10, base[2:]]
    check_near(stanford, near, ("shoulder",), reference(dh_frames(STANFORD_DH, near), "RRP")[2])
    check_singular(stanford, np.r_[base[:2], 0.0, base[3:]], ("shoulder", "elbow"))
    near = np.r_[base[:2], 1e-6, base[3:]]            # det ~ q3^2: cond ~ 1/q3
    check_near(stanford, near, ("shoulder", "elbow"), reference(dh_frames(STANFORD_DH, near), "RRP")[2])
    check_singular(stanford, np.r_[base[:4], 0.0, base[5]], ("wrist",))


# -- an arm without a fixed plane of joints 2, 3 ---------------------------------------------
def test_skewed_arm_shoulder_is_the_distance_from_the_span():
    """A Puma-like toolbox arm with alpha2 = 0.3 rad (axes 2 and 3 skew): no fixed normal
    of the plane of u2, u3; shoulder_distance is u1's distance from span(u2, u3), the
    elbow distance |u2 x u3| / a2 (a2 the distance between axes 2 and 3), their product
    times a2 is |det J21|."""
    rtb = pytest.importorskip("roboticstoolbox")
    from eomgen.derive.tables.toolbox import robot_from_toolbox
    model = rtb.DHRobot([rtb.RevoluteDH(d=0.6, alpha=math.pi / 2), rtb.RevoluteDH(a=0.43, alpha=0.3),
                         rtb.RevoluteDH(a=0.02, d=0.15, alpha=-math.pi / 2),
                         rtb.RevoluteDH(d=0.43, alpha=math.pi / 2),
                         rtb.RevoluteDH(alpha=-math.pi / 2), rtb.RevoluteDH()], name="skewed")
    arm = DecoupledArm(robot_from_toolbox(model))
    rng = np.random.default_rng(2105)
    for q in rng.uniform(-math.pi, math.pi, (6, 6)):
        _, _, J21, _ = reference(toolbox_frames(model, q))
        u1, u2, u3 = J21.T
        n = unit(np.cross(u2, u3))
        s = arm.singularity(q)
        assert s["shoulder_distance"] == pytest.approx(abs(u1 @ n), rel=1e-10)
        assert s["elbow_distance"] == pytest.approx(np.linalg.norm(np.cross(u2, u3)) / 0.43, rel=1e-10)
        assert abs(s["det_J21"]) == pytest.approx(
            0.43 * s["elbow_distance"] * s["shoulder_distance"], rel=1e-10)


# -- the one threshold ----------------------------------------------------------------------
def test_one_threshold_for_general_planar_and_decoupled(puma):
    """WARN_COND decides everywhere: general's solves warn above it; the planar 3R arm's
    relative distance |det J| / (a1 a2) = |sin theta2| is singular below 1/WARN_COND; the
    decoupled wrist (cond J12 = cot(q5/2)) is named above it."""
    J = np.eye(6)
    J[5, 5] = 1 / (1.01 * WARN_COND)
    with pytest.warns(SingularityWarning):
        analysis.joint_rates(J, np.ones(6))
    J[5, 5] = 1 / (0.99 * WARN_COND)
    no_warning(analysis.joint_rates, J, np.ones(6))
    arm = Planar3R((0.7, 0.5, 0.3))
    with pytest.raises(SingularPoseError):
        arm.joint_rates([0.3, math.asin(0.99 / WARN_COND), 0.2], [1, 0, 0])
    no_warning(arm.joint_rates, [0.3, math.asin(1.01 / WARN_COND), 0.2], [1, 0, 0])
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.0, 0.6])
    assert puma.singularity(np.r_[q[:4], 2 * math.atan(1 / (1.01 * WARN_COND)), q[5]])["kind"] == "wrist"
    assert puma.singularity(np.r_[q[:4], 2 * math.atan(1 / (0.99 * WARN_COND)), q[5]])["kind"] == "none"
