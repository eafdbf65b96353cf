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

Numbers come from derive.analysis.frames (the symbolic chain, evaluated).
"""

from __future__ import annotations

import itertools

import numpy as np

from .frames import Kinematics
from ..tables.robot import Robot

# Lines closer than this (relative to the arm's size) intersect.
INTERSECT_TOL = 1e-9
# |det| of a block, relative to its scale, below this is singular.
SINGULAR_TOL = 1e-9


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

    def __init__(self, robot: Robot, params: dict[str, float] | None = None):
        if robot.n != 6:
            raise NotDecoupledError(f"{robot.file}: a decoupled arm has 6 joints, this one {robot.n}")
        self.robot = robot
        self.kin = Kinematics(robot, params)
        wrist = [j for j in (3, 4, 5) if not self.kin.revolute[j]]
        if wrist:
            raise NotDecoupledError(f"{robot.file}: joint {wrist[0] + 1} is prismatic; the wrist "
                                    "joints 4-6 of a decoupled arm are revolute")
        scale = max(1.0, float(np.abs(self.kin.geometry[:, [0, 2]]).sum()))
        self.scale = scale
        rng = np.random.default_rng(0)
        for q in (np.zeros(6), *rng.uniform(-np.pi, np.pi, (3, 6))):
            axes = self.kin.axes(q)
            for j, k in itertools.combinations((3, 4, 5), 2):
                dist = _line_distance(*axes[j], *axes[k])
                if dist > INTERSECT_TOL * scale:
                    raise NotDecoupledError(
                        f"{robot.file}: the axes of joints {j + 1} and {k + 1} do not intersect "
                        f"(distance {dist:.4g} m at q = {np.round(q, 3).tolist()}): not a "
                        "decoupled arm")

    def wrist_center(self, q) -> np.ndarray:
        """The point C where the axes of joints 4, 5, 6 meet (3,), base frame: the least-
        squares point of the three lines."""
        axes = self.kin.axes(np.asarray(q, float))[3:]
        A = sum(np.eye(3) - np.outer(e, e) for e, _ in axes)
        b = sum((np.eye(3) - np.outer(e, e)) @ o for e, o in axes)
        return np.linalg.solve(A, b)

    def jacobian(self, q) -> np.ndarray:
        """The 6x6 Jacobian for the twist [omega; cdot] of the wrist centre."""
        q = np.asarray(q, float)
        c = self.wrist_center(q)
        J = np.zeros((6, 6))
        for j, (e, o) in enumerate(self.kin.axes(q)):
            if self.kin.revolute[j]:
                J[:3, j], J[3:, j] = e, np.cross(e, c - o)
            else:
                J[3:, j] = e
        return J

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
        point of the last link)."""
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
        """The wrench [n; f] (6,) that balances the joint torques `tau` statically
        (J^T w = tau), n its moment about the wrist centre, or about `point`."""
        J11, J12, J21 = self._regular(q)
        tau = np.asarray(tau, float)
        n = np.linalg.solve(J12.T, tau[3:])
        f = np.linalg.solve(J21.T, tau[:3] - J11.T @ n)
        offset = self._to_center(q, point)
        if offset is not None:
            n = n + np.cross(offset, f)
        return np.r_[n, f]

    def singularity(self, q, tol: float = SINGULAR_TOL) -> dict:
        """det and 2-norm condition number of J12 (wrist) and J21 (arm), and `kind`:
        "none", "wrist", "arm" or "arm and wrist" (|det| below tol times its scale)."""
        _, J12, J21 = self.blocks(q)
        d12, d21 = float(np.linalg.det(J12)), float(np.linalg.det(J21))
        wrist = abs(d12) < tol
        arm = abs(d21) < tol * self.scale ** 3
        kind = {(False, False): "none", (True, False): "arm", (False, True): "wrist",
                (True, True): "arm and wrist"}[(arm, wrist)]
        return {"det_J12": d12, "det_J21": d21, "cond_J12": float(np.linalg.cond(J12)),
                "cond_J21": float(np.linalg.cond(J21)), "kind": kind}

    def _regular(self, q):
        s = self.singularity(q)
        if s["kind"] != "none":
            raise np.linalg.LinAlgError(
                f"{self.robot.name}: {s['kind']} singularity at q = {np.round(q, 4).tolist()} "
                f"(det J12 = {s['det_J12']:.3g}, det J21 = {s['det_J21']:.3g})")
        return self.blocks(q)
