"""Decoupled 6R arms (Puma type): rate and static problems as two 3x3 systems.

When the axes of the last three (revolute) joints meet at one point C, the wrist centre,
the geometric Jacobian written for the twist [omega; cdot] of C (base-frame axes) has the
block form

    J = [[J11, J12],        J11, J21: the arm joints 1-3 (3x3 each)
         [J21, 0  ]]        J12: the wrist joints 4-6, the unit axes e4, e5, e6

because the wrist joints do not move C. Hence det J = -det J12 det J21 and
  rate problem:   J21 qd_a = cdot,  then  J12 qd_w = omega - J11 qd_a;
  static problem: J12^T n = tau_w,  then  J21^T f = tau_a - J11^T n,
with the wrench [n; f] acting at C (n its moment about C). Twists and wrenches given at
another point P of the last link (`point`, e.g. the tool/flange origin with d6 != 0) are
carried to C: cdot = pdot + omega x (c - p), and back n_P = n_C + (c - p) x f.

Singularities (`DecoupledArm.singularity`): J is singular when J12 is (the wrist) or J21
is; J21's columns u1, u2, u3 (u_j = e_j x (c - o_j) for a revolute joint, e_j for a
prismatic one) give det J21 = (u2 x u3) . u1, which splits J21's singularity in two:
  elbow:     u2, u3 dependent: the arm stretched or folded;
  shoulder:  u1 in the plane of u2, u3: C on the axis of joint 1, or, for an arm with a
             shoulder offset (the Puma, the Stanford arm), in the plane through axis 1
             parallel to axis 2.
Both may hold at once. The one near-singularity threshold is general.WARN_COND.

Numbers come from eomgen.derive.analysis.frames (the symbolic chain, evaluated).
"""

from __future__ import annotations

import itertools

import numpy as np

from ..errors import warn
from .frames import Kinematics
from .general import WARN_COND, SingularityWarning
from ..tables.robot import Robot

# Lines closer than this (relative to the arm's size) intersect.
INTERSECT_TOL = 1e-9
# A block at least this ill-conditioned is rank deficient by numpy's matrix_rank
# tolerance (smallest singular value <= 3 eps times the largest): a solve is meaningless.
_RANK_COND = 1 / (3 * np.finfo(float).eps)
KINDS = ("shoulder", "elbow", "wrist")


class NotDecoupledError(ValueError):
    """The arm is not decoupled (its last three axes do not meet)."""


def _line_distance(e1, o1, e2, o2) -> float:
    n = np.cross(e1, e2)
    if np.linalg.norm(n) < 1e-12:                     # parallel: distance between the lines
        d = o2 - o1
        return float(np.linalg.norm(d - e1 * (e1 @ d)))
    return float(abs((o2 - o1) @ n) / np.linalg.norm(n))


class DecoupledArm:
    """A 6-joint arm whose last three joint axes meet at a point (robot: a Robot)."""

    def __init__(self, robot: Robot, params: dict[str, float] | None = None,
                 kin: Kinematics | None = None):
        """`kin`: the robot's Kinematics with `params`, if already built (else built)."""
        if robot.n != 6:
            raise NotDecoupledError(f"{robot.file}: a decoupled arm has 6 joints, this one {robot.n}")
        self.robot = robot
        self.kin = kin or Kinematics(robot, params)
        wrist = [j for j in (3, 4, 5) if not self.kin.revolute[j]]
        if wrist:
            raise NotDecoupledError(f"{robot.file}: joint {wrist[0] + 1} is prismatic; the wrist "
                                    "joints 4-6 of a decoupled arm are revolute")
        scale = max(1.0, float(np.abs(self.kin.geometry[:, [0, 2]]).sum()))
        self.scale = scale
        rng = np.random.default_rng(0)
        samples = (np.zeros(6), *rng.uniform(-np.pi, np.pi, (3, 6)))
        for q in samples:
            axes = self.kin.axes(q)
            for j, k in itertools.combinations((3, 4, 5), 2):
                dist = _line_distance(*axes[j], *axes[k])
                if dist > INTERSECT_TOL * scale:
                    raise NotDecoupledError(
                        f"{robot.file}: the axes of joints {j + 1} and {k + 1} do not intersect "
                        f"(distance {dist:.4g} m at q = {np.round(q, 3).tolist()}): not a "
                        "decoupled arm")
            wrist_axes = [e for e, _ in axes[3:]]
            if all(np.linalg.norm(np.cross(a, b)) < INTERSECT_TOL
                   for a, b in itertools.combinations(wrist_axes, 2)):
                raise NotDecoupledError(
                    f"{robot.file}: the axes of joints 4, 5 and 6 are one line (at q = "
                    f"{np.round(q, 3).tolist()}): no wrist centre, not a decoupled arm")
        # |u2 x u3| / elbow_length is the elbow distance: for revolute joints 2, 3 the
        # distance between their axes (then, for parallel axes, the elbow distance is C's
        # distance from the plane of the two axes); 1 for a prismatic joint (unit column)
        e2, o2 = self.kin.axes(np.zeros(6))[1]
        e3, o3 = self.kin.axes(np.zeros(6))[2]
        length = _line_distance(e2, o2, e3, o3) if self.kin.revolute[1:3].all() else 1.0
        self.elbow_length = length if length > INTERSECT_TOL * scale else scale
        # The plane of u2, u3 has a fixed normal for the common arms: e2 (revolute joint 2
        # with joint 3 parallel, or prismatic perpendicular, to it); then the shoulder
        # distance stays defined at an elbow singularity, where u2 x u3 vanishes.
        self._fixed_normal = all(
            np.abs(self._plane_normal(axes) @ J[3:, 1:3]).max() <= INTERSECT_TOL * scale
            for J, axes in map(self._columns, samples))

    def _plane_normal(self, axes) -> np.ndarray:
        """The candidate normal of the plane of u2, u3 (3,): e2 if joint 2 is revolute,
        else e3 if joint 3 is, else e2 x e3 normalized."""
        (e2, _), (e3, _) = axes[1], axes[2]
        if self.kin.revolute[1]:
            return e2
        if self.kin.revolute[2]:
            return e3
        n = np.cross(e2, e3)
        size = np.linalg.norm(n)
        return n / size if size > INTERSECT_TOL else e2   # parallel slides: no fixed plane

    def wrist_center(self, q) -> np.ndarray:
        """The point C where the axes of joints 4, 5, 6 meet (3,), base frame: the least-
        squares point of the three lines."""
        axes = self.kin.axes(np.asarray(q, float))[3:]
        A = sum(np.eye(3) - np.outer(e, e) for e, _ in axes)
        b = sum((np.eye(3) - np.outer(e, e)) @ o for e, o in axes)
        return np.linalg.solve(A, b)

    def jacobian(self, q) -> np.ndarray:
        """The 6x6 Jacobian for the twist [omega; cdot] of the wrist centre (rows: angular
        velocity first, then the wrist centre's velocity cdot), base axes."""
        return self._columns(q)[0]

    def _columns(self, q) -> tuple[np.ndarray, list]:
        """(J, axes): the 6x6 Jacobian of `jacobian` and the joint axes (e_j, o_j) it is
        made of, base frame."""
        q = np.asarray(q, float)
        c = self.wrist_center(q)
        axes = self.kin.axes(q)
        J = np.zeros((6, 6))
        for j, (e, o) in enumerate(axes):
            if self.kin.revolute[j]:
                J[:3, j], J[3:, j] = e, np.cross(e, c - o)
            else:
                J[3:, j] = e
        return J, axes

    def blocks(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J11, J12, J21), each 3x3, of `jacobian`; its lower-right block is zero."""
        J = self.jacobian(q)
        return J[:3, :3], J[:3, 3:], J[3:, :3]

    def _to_center(self, q, point):
        if point is None:
            return None
        if isinstance(point, str):
            if point != "tool":
                raise ValueError(f"point: expected 'tool', None or a 3-vector, got {point!r}")
            point = self.kin.fk(np.asarray(q, float))[:3, 3]
        return self.wrist_center(q) - np.asarray(point, float)

    def joint_rates(self, q, twist, point=None) -> np.ndarray:
        """Joint rates (6,) giving `twist` = [omega; v] (6,), v the velocity of the wrist
        centre, or of `point` ("tool": the origin of the last frame; or a base-frame
        point of the last link). Near a singularity a SingularityWarning, at one a
        LinAlgError (see `singularity`)."""
        J11, J12, J21 = self._regular(q)
        twist = np.asarray(twist, float)
        omega, v = twist[:3], twist[3:]
        offset = self._to_center(q, point)
        if offset is not None:
            v = v + np.cross(omega, offset)
        qa = np.linalg.solve(J21, v)
        qw = np.linalg.solve(J12, omega - J11 @ qa)
        return np.r_[qa, qw]

    def wrench(self, q, tau, point=None) -> np.ndarray:
        """The wrench [n; f] (6,) the end effector exerts on its environment while the
        joint torques `tau` hold the arm statically
        (J^T w = tau), n its moment about the wrist centre, or about `point`. Near a
        singularity a SingularityWarning, at one a LinAlgError (see `singularity`)."""
        J11, J12, J21 = self._regular(q)
        tau = np.asarray(tau, float)
        n = np.linalg.solve(J12.T, tau[3:])
        f = np.linalg.solve(J21.T, tau[:3] - J11.T @ n)
        offset = self._to_center(q, point)
        if offset is not None:
            n = n + np.cross(offset, f)
        return np.r_[n, f]

    def singularity(self, q) -> dict:
        """Which singularities the arm is at or near at `q` (6,), and how far from each.

        det_J12, cond_J12: det and 2-norm condition number of J12 = [e4 e5 e6] (the wrist;
            |det J12| = |sin q5| for a wrist of orthogonal axes); cond_J12 is the wrist's
            distance, scale-free (J12's columns are unit vectors).
        det_J21, cond_J21: the same of J21 = [u1 u2 u3] (the arm, metres for revolute
            joints); det J21 = (u2 x u3) . u1 = +-(elbow_length elbow_distance)
            shoulder_distance.
        elbow_distance: |u2 x u3| / elbow_length, metres; zero when the arm is stretched
            or folded. For revolute joints 2, 3 with parallel axes (Puma, IRB 140) it is the
            distance of C from the plane of axes 2 and 3 (elbow_length: the distance
            between them, a2; `scale` if they meet); for a prismatic joint 3 perpendicular
            to axis 2 (Stanford arm; elbow_length 1) it is C's distance from the plane
            through axis 2 normal to the slide, the slide's reach past axis 2, zero when C
            is on axis 2.
        shoulder_distance: the distance of u1 from the plane of u2, u3 (metres; |u1 . n|,
            n its unit normal, e2 for the arms above, or the distance from their span where
            the plane has no fixed normal). With axis 1 perpendicular to axis 2 it is C's
            distance from the plane through axis 1 parallel to axis 2: C's distance from
            axis 1 for an arm without shoulder offset (IRB 140); an offset arm (Puma,
            Stanford) never has C on axis 1, its shoulder singularity is C in that plane,
            at the offset from the axis. (A prismatic joint 1: u1 = e1, the distance is a
            cosine.)
        kinds: the singularities present, a tuple in the order of KINDS ("shoulder",
            "elbow", "wrist"); kind: "none" or those names joined by " and ".

        A block is near singular when its condition number exceeds general.WARN_COND,
        the threshold shared with general and planar: J12 names "wrist"; J21 names
        "shoulder" and/or "elbow", each whose relative distance is below
        1/sqrt(WARN_COND): shoulder_distance / s1 and |u2 x u3| / s1^2, s1 the largest
        singular value of J21. Their product is |det J21| / s1^3 <= 1/cond J21, so a near-
        singular J21 names at least one, and a kind is never named while J21 is regular.
        """
        J, axes = self._columns(q)
        J12, J21 = J[:3, 3:], J[3:, :3]
        u1, u2, u3 = J21.T
        area = float(np.linalg.norm(np.cross(u2, u3)))
        if self._fixed_normal:
            shoulder = abs(float(self._plane_normal(axes) @ u1))
        else:                                    # the residual of u1 on span(u2, u3)
            A = J21[:, 1:]
            shoulder = float(np.linalg.norm(u1 - A @ np.linalg.lstsq(A, u1, rcond=None)[0]))
        elbow = area / self.elbow_length
        cond12, cond21 = float(np.linalg.cond(J12)), float(np.linalg.cond(J21))
        named = set()
        if cond12 > WARN_COND:
            named.add("wrist")
        if cond21 > WARN_COND:
            # 1/cond >= |det J21| / top^3 = (area / top^2)(shoulder / top): one factor
            # at least is below 1/sqrt(WARN_COND); each such is named
            top = float(np.linalg.norm(J21, 2))
            rel = {"shoulder": shoulder / top, "elbow": area / top ** 2}
            named |= {k for k, r in rel.items() if r < WARN_COND ** -0.5}
        kinds = tuple(k for k in KINDS if k in named)
        return {"det_J12": float(np.linalg.det(J12)), "det_J21": float(np.linalg.det(J21)),
                "cond_J12": cond12, "cond_J21": cond21, "shoulder_distance": shoulder,
                "elbow_distance": elbow, "kinds": kinds,
                "kind": " and ".join(kinds) if kinds else "none"}

    def _regular(self, q):
        """The blocks of `blocks` after the singularity check: LinAlgError naming the kind
        when a block is rank deficient, a SingularityWarning when only near singular."""
        s = self.singularity(q)
        if s["kind"] != "none":
            where = (f"{s['kind']} singularity at q = {np.round(q, 4).tolist()} (det J12 = "
                     f"{s['det_J12']:.3g}, cond {s['cond_J12']:.3g}; det J21 = "
                     f"{s['det_J21']:.3g}, cond {s['cond_J21']:.3g})")
            if max(s["cond_J12"], s["cond_J21"]) >= _RANK_COND:
                raise np.linalg.LinAlgError(f"{self.robot.name}: {where}")
            # stacklevel 3: the caller of joint_rates / wrench
            warn(f"{self.robot.name}: near a {where}; solved anyway",
                 SingularityWarning)
        return self.blocks(q)
