"""`eomgen analyze`: the lecture's rate, acceleration, static and singularity problems
of an arm at one configuration, as text.

Given q it prints the geometric Jacobian J of the origin of frame n (rows [omega; v],
base axes), its rank, singular values, conditioning and manipulability, and then solves
what was asked:
    qd          -> the twist t = J qd                     (rate problem, forward)
    twist       -> the joint rates qd with J qd = t       (rate problem, inverse)
    qdd (+ qd)  -> the twist rate tdot = J qdd + Jdot qd  (acceleration, forward)
    twist_rate (+ qd) -> qdd with J qdd = tdot - Jdot qd  (acceleration, inverse)
    tau         -> the wrench w with J^T w = tau          (statics)
    wrench      -> the joint torques tau = J^T w          (statics)
The wrench w = [n; f] is the one the end effector exerts on its environment (the joint
torques hold it statically), n its moment about the origin of frame n. A planar arm is
written in its plane (eomgen.derive.analysis.plane): twists (omega, v_u, v_w), wrenches
(n, f_u, f_w) and the lecture's 3 x n Jacobian with columns [1; E r_i]. A decoupled arm
is solved as the lecture's two 3 x 3 systems (eomgen.derive.analysis.decoupled) and its
singularities are named. With `deg`, revolute joint values and angular rates (input
and output) are in degrees.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analysis
from ..analysis.decoupled import DecoupledArm, NotDecoupledError
from ..analysis.frames import Kinematics
from ..analysis.general import WARN_COND
from ..analysis.plane import plane


class ProblemError(ValueError):
    """A problem's input does not fit the arm (wrong count, a rate problem without qd)."""


# closed_form looks for x = (p + r sqrt(k)) / d with these k and |r|, d up to SMALL
ROOTS = (2, 3)
SMALL = 12
CLOSED_TOL = 1e-12


def closed_form(x: float) -> str | None:
    """A short exact form of x with a square root, (p + r sqrt(k)) / d with k in ROOTS and
    small integers ("1 - √2" for -0.41421356..., "√2/2", "(1 + √3)/2"), or None: printed
    beside a number so that a worked example reads as on paper. A direct search: the
    smallest d, then the smallest |r|, within CLOSED_TOL relative."""
    if not math.isfinite(x) or abs(x) > 1e6 or abs(x - round(x)) < CLOSED_TOL * max(1.0, abs(x)):
        return None
    tol = CLOSED_TOL * max(1.0, abs(x))
    for d in range(1, SMALL + 1):
        for size in range(1, SMALL + 1):
            for r in (size, -size):
                for k in ROOTS:
                    p = x * d - r * math.sqrt(k)
                    if abs(p - round(p)) < tol * d and abs(round(p)) <= SMALL * d:
                        return _root_text(round(p), r, k, d)
    return None


def _root_text(p: int, r: int, k: int, d: int) -> str:
    root = f"{'' if abs(r) == 1 else abs(r)}√{k}"
    if p == 0:
        top = ("-" if r < 0 else "") + root
        return top if d == 1 else f"{top}/{d}"
    top = f"{p} {'-' if r < 0 else '+'} {root}"
    return top if d == 1 else f"({top})/{d}"


def _number(x: float) -> str:
    x = float(x) + 0.0                          # no -0
    exact = closed_form(x)
    return f"{x:.6g}" + (f" (= {exact})" if exact else "")


def _vector(values, units: list[str] | None = None) -> str:
    """(v1 unit, v2 unit, ...); entries below 1e-14 of the largest are round-off of a
    zero and print as 0."""
    values = np.asarray(values, float)
    size = float(np.abs(values).max()) if values.size else 0.0
    values = np.where(np.abs(values) < 1e-14 * size, 0.0, values)
    parts = [_number(v) + (f" {u}" if u else "") for v, u in
             zip(values, units or [""] * len(values))]
    return "(" + ", ".join(parts) + ")"


class Problems:
    """The arm of `robot` (with `params` for its symbols) at configuration q, in the
    units the user reads: `deg` for revolute joint values and angular rates."""

    def __init__(self, robot, params, q, deg: bool = False):
        self.robot, self.deg = robot, deg
        self.kin = Kinematics(robot, params)
        self.n = robot.n
        self.revolute = self.kin.revolute
        self.scale = np.where(self.revolute, math.pi / 180 if deg else 1.0, 1.0)
        self.q = self._count(q, self.n, "--q") * self.scale
        self.J = self.kin.jacobian(self.q)
        self.plane = plane(self.kin, self.q)
        self.arm: DecoupledArm | None
        try:
            self.arm = DecoupledArm(robot, params, kin=self.kin)   # the same chain, once
        except NotDecoupledError as exc:
            self.arm, self.not_decoupled = None, str(exc)
        angle = "deg" if deg else "rad"
        self.joint_units = [angle if r else "m" for r in self.revolute]
        self.torque_units = ["N·m" if r else "N" for r in self.revolute]

    # -- units ------------------------------------------------------------------
    def _count(self, values, count: int, option: str) -> np.ndarray:
        values = np.asarray(values, float)
        if values.shape != (count,):
            raise ProblemError(f"{option}: expected {count} values for {self.robot.name}, "
                               f"got {values.size}")
        return values

    @property
    def _angular(self) -> float:
        return math.pi / 180 if self.deg else 1.0

    def _screw_in(self, values, option: str) -> np.ndarray:
        """A user's twist or wrench, 6 values ([omega; v], [n; f]) or for a planar arm 3
        (in its plane), as the spatial 6-vector."""
        values = np.asarray(values, float)
        if self.plane is not None and values.size == 3:
            return self.plane.S.T @ values
        if values.size != 6:
            sizes = "3 (in the plane) or 6" if self.plane is not None else "6"
            raise ProblemError(f"{option}: expected {sizes} values for {self.robot.name}, "
                               f"got {values.size}")
        return values

    def _twist_in(self, values, option: str) -> np.ndarray:
        """A user's twist as [omega; v] (6,) in SI (angular part from deg/s with --deg)."""
        out = self._screw_in(values, option).copy()
        out[:3] *= self._angular
        return out

    def _twist_out(self, t, rate: str) -> str:
        t = np.array(t, float)
        t[:3] /= self._angular
        angle = "deg" if self.deg else "rad"
        ang, lin = f"{angle}/s{rate}", f"m/s{rate}"
        if self.plane is not None:
            tp = self.plane.S @ t
            return f"ω = {_number(tp[0])} {ang}, v = {_vector(tp[1:])} {lin}"
        return f"ω = {_vector(t[:3])} {ang}, v = {_vector(t[3:])} {lin}"

    def _wrench_out(self, w) -> str:
        if self.plane is not None:
            wp = self.plane.S @ w
            return f"n = {_number(wp[0])} N·m, f = {_vector(wp[1:])} N"
        return f"n = {_vector(w[:3])} N·m, f = {_vector(w[3:])} N"

    def _joints_out(self, x, rate: str | None = None) -> str:
        """Joint values (rate None), rates ("") or accelerations ("²") with their units."""
        units = self.joint_units if rate is None else [f"{u}/s{rate}" for u in self.joint_units]
        return _vector(np.asarray(x, float) / self.scale, units)

    # -- the report -----------------------------------------------------------------
    def jacobian_lines(self) -> list[str]:
        J = self.J
        np.set_printoptions(precision=6, suppress=True, linewidth=120)
        lines = [f"{self.robot.name} at q = {self._joints_out(self.q)}"]
        placed = [name for name in ("base", "tool")
                  if any(v != 0 for part in getattr(self.robot, name) for v in part)]
        if placed:
            lines.append(f"note: the arm is analysed at the origin of frame {self.n} in its base "
                         f"frame; the table's {' and '.join(placed)} (which the generated "
                         "jacobian includes) are not applied")
        if self.plane is not None:
            p = self.plane
            Jp = p.S @ J
            u, w = "xyz"[p.u], "xyz"[p.w]
            # [1; E r_i] where a revolute axis points along the normal, [-1; -E r_i] against
            along = Jp[0, self.revolute] > 0
            columns = "[1; E r_i]" if along.all() else "[±1; ±E r_i] (− for axes against it)"
            lines.append(f"planar arm in {p.name}: twists (ω, v_{u}, v_{w}), "
                         f"wrenches (n, f_{u}, f_{w}); J (3 x {self.n}, "
                         f"columns {columns} for revolute joints, E = [[0, -1], [1, 0]]):")
            lines.append(str(Jp))
            if Jp.shape == (3, 3):
                lines.append(f"det J = {self._planar_det()}{np.linalg.det(Jp):.6g}")
            info = analysis.summary(Jp)
        else:
            lines.append("Jacobian (origin of frame n, rows [omega; v], base axes):")
            lines.append(str(J))
            info = analysis.summary(J)
        lines.append(f"rank {info['rank']} of {min(info['singular_values'].size, self.n)}; "
                     f"singular values {info['singular_values']}")
        lines.append(f"condition number {info['condition']:.6g}; manipulability "
                     f"{info['manipulability']:.6g}")
        return lines

    def _planar_det(self) -> str:
        """The lecture's closed form of det J for a DH planar 3R arm, as a prefix."""
        g = self.kin.geometry
        planar_dh = self.revolute.all() and bool(np.all(g[:, [1, 2, 3]] == 0))
        return "a1 a2 sin θ2 = " if planar_dh else ""

    def decoupled_lines(self) -> list[str]:
        if self.arm is None:
            return [f"not decoupled: {self.not_decoupled}"]
        arm, q = self.arm, self.q
        J11, J12, J21 = arm.blocks(q)
        s = arm.singularity(q)
        lines = [f"decoupled: wrist centre {arm.wrist_center(q)}"]
        for label, B in (("J11", J11), ("J12", J12), ("J21", J21)):
            lines.append(f"{label}:\n{B}")
        lines.append(f"det J12 = {s['det_J12']:.6g} (cond {s['cond_J12']:.6g}), det J21 = "
                     f"{s['det_J21']:.6g} (cond {s['cond_J21']:.6g}); singularity: {s['kind']}")
        lines.append(f"distance to each: shoulder {s['shoulder_distance']:.4g} m (wrist centre "
                     f"from the plane through axis 1 parallel to axis 2), elbow "
                     f"{s['elbow_distance']:.4g} m (arm stretched or folded), wrist cond J12 "
                     f"{s['cond_J12']:.4g}; a block is near singular above cond {WARN_COND:g}")
        return lines

    def _matrix(self):
        return self.plane.S @ self.J if self.plane is not None else self.J

    def rates(self, qd) -> str:
        qd = self._count(qd, self.n, "--qd") * self.scale
        return f"twist t = J q̇: {self._twist_out(self.J @ qd, '')}"

    def joint_rates(self, twist) -> str:
        t = self._twist_in(twist, "--twist")
        if self.arm is not None:
            qd = self.arm.joint_rates(self.q, t, point="tool")   # the lecture's two 3x3 systems
        else:
            qd = analysis.joint_rates(self._matrix(), self._reduce(t))
        return f"joint rates q̇ with J q̇ = t{self._least_squares()}: {self._joints_out(qd, '')}"

    def _least_squares(self, transposed: bool = False) -> str:
        """How a non-square system is solved: least squares when it has more equations
        than unknowns, the minimum-norm solution when fewer."""
        rows, cols = self._matrix().shape
        if rows == cols:
            return ""
        how = "least squares" if (rows > cols) != transposed else "minimum norm"
        return f" ({how}: J is {rows} x {cols})"

    def _reduce(self, t):
        return self.plane.S @ t if self.plane is not None else t

    def twist_rate(self, qd, qdd) -> str:
        qd = self._count(qd, self.n, "--qd") * self.scale
        qdd = self._count(qdd, self.n, "--qdd") * self.scale
        tdot = analysis.twist_rate(self.J, self.kin.jacobian_dot(self.q, qd), qd, qdd)
        return f"twist rate ṫ = J q̈ + J̇ q̇: {self._twist_out(tdot, '²')}"

    def joint_accelerations(self, qd, tdot) -> str:
        qd = self._count(qd, self.n, "--qd") * self.scale
        tdot = self._twist_in(tdot, "--twist-rate")
        Jdot = self.kin.jacobian_dot(self.q, qd)
        if self.arm is not None:     # J qdd = tdot - Jdot qd, frame n's origin: two 3x3 systems
            qdd = self.arm.joint_rates(self.q, tdot - Jdot @ qd, point="tool")
        elif self.plane is not None:
            qdd = analysis.joint_accelerations(self._matrix(), self.plane.S @ Jdot, qd,
                                               self.plane.S @ tdot)
        else:
            qdd = analysis.joint_accelerations(self.J, Jdot, qd, tdot)
        return (f"joint accelerations q̈ with J q̈ = ṫ − J̇ q̇{self._least_squares()}: "
                f"{self._joints_out(qdd, '²')}")

    def wrench(self, tau) -> str:
        tau = self._count(tau, self.n, "--tau")
        if self.arm is not None:
            w = self.arm.wrench(self.q, tau, point="tool")
        else:
            w = analysis.wrench(self._matrix(), tau)
            if self.plane is not None:
                w = self.plane.S.T @ w
        return (f"statics: the wrench the end effector exerts (about the origin of frame "
                f"{self.n}) with Jᵀ w = τ{self._least_squares(True)}: {self._wrench_out(w)}")

    def torques(self, wrench) -> str:
        w = self._screw_in(wrench, "--wrench")
        tau = analysis.torques(self.J, w)
        return f"statics: joint torques τ = Jᵀ w: {_vector(tau, self.torque_units)}"
