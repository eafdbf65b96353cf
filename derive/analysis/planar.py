"""The planar 3R manipulator of the lecture: displacement, velocity, acceleration and
static analysis, numerically (numpy), in the lecture's planar conventions.

Joint angles theta = (theta1, theta2, theta3) are relative, in radians; link lengths
a = (a1, a2, a3) in metres. The end-effector pose is (x, y, phi) with
phi = theta1 + theta2 + theta3. Planar twists are ordered t = (phidot, xdot, ydot),
planar wrenches w = (n, f_x, f_y) (a scalar moment, then the force), so that the power is
t . w. With E = [[0, -1], [1, 0]] (the 2-D cross-product matrix) and r_i the vector from
joint i to the end-effector point, the Jacobian has columns [1; E r_i]:

    t = J thetadot,    tdot = J thetaddot + Jdot thetadot,    tau = J^T w.

det J = a1 a2 sin(theta2): the arm is singular when stretched or folded.
"""

from __future__ import annotations

import math

import numpy as np

from .general import WARN_COND

E = np.array([[0.0, -1.0], [1.0, 0.0]])

# |cos theta2| may exceed 1 by this much through round-off and still count as the
# boundary (one, tangent solution); beyond it the pose is out of reach.
BOUNDARY_TOL = 1e-9


class SingularPoseError(ValueError):
    """The Jacobian is singular at this pose (theta2 = 0 or pi)."""


def _wrap(angle: float) -> float:
    """angle in (-pi, pi]."""
    a = math.remainder(angle, 2 * math.pi)
    return math.pi if a == -math.pi else a


class Planar3R:
    """A planar 3R arm with link lengths `a` = (a1, a2, a3) > 0 (metres)."""

    def __init__(self, a):
        a = tuple(float(x) for x in a)
        if len(a) != 3 or not all(math.isfinite(x) and x > 0 for x in a):
            raise ValueError(f"Planar3R: expected three positive link lengths, got {a}")
        self.a = a

    @classmethod
    def from_robot(cls, robot) -> "Planar3R":
        """The planar 3R arm of a DH table (3 revolute joints, alpha = d = 0)."""
        if robot.params:
            raise ValueError(f"{robot.file}: a planar 3R arm needs a numeric table")
        geometry = np.array([[float(x) for x in (link.a, link.alpha, link.d, link.theta)]
                             for link in robot.links])
        a, alpha, d, _ = geometry.T
        if robot.n != 3 or not all(link.revolute for link in robot.links) \
                or np.any(alpha != 0) or np.any(d != 0):
            raise ValueError(f"{robot.file}: not a planar 3R arm (expected 3 revolute joints "
                             "with alpha = 0 and d = 0)")
        if np.any(geometry[:, 3] != 0):
            raise ValueError(f"{robot.file}: planar 3R with theta offsets is not supported")
        return cls(a)

    # -- displacement ---------------------------------------------------------------
    def points(self, theta) -> np.ndarray:
        """Joint 1, 2, 3 and the end-effector point, (4, 2)."""
        theta = self._angles(theta)
        phis = np.cumsum(theta)
        steps = np.array(self.a)[:, None] * np.c_[np.cos(phis), np.sin(phis)]
        return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])

    def fk(self, theta) -> tuple[float, float, float]:
        """End-effector pose (x, y, phi); phi wrapped to (-pi, pi]."""
        theta = self._angles(theta)
        x, y = self.points(theta)[-1]
        return float(x), float(y), _wrap(float(theta.sum()))

    def ik(self, x: float, y: float, phi: float) -> list[tuple[float, float, float]]:
        """Joint angles reaching the pose: the lecture's three cases for the wrist point
        p = (x, y) - a3 (cos phi, sin phi) and the circle it must lie on: two solutions
        (elbow up and down) when inside the annulus the first two links sweep, one on its
        boundary (within BOUNDARY_TOL), none outside. Angles in (-pi, pi]."""
        a1, a2, a3 = self.a
        px, py = x - a3 * math.cos(phi), y - a3 * math.sin(phi)
        r2 = px * px + py * py
        if r2 < (BOUNDARY_TOL * max(a1, a2)) ** 2 and abs(a1 - a2) <= BOUNDARY_TOL * max(a1, a2):
            raise SingularPoseError("Planar3R.ik: the wrist point is at joint 1 with a1 = a2: "
                                    "every theta1 is a solution")
        c2 = (r2 - a1 * a1 - a2 * a2) / (2 * a1 * a2)
        if abs(c2) > 1 + BOUNDARY_TOL:
            return []
        if abs(c2) >= 1 - BOUNDARY_TOL:
            branches = [0.0 if c2 > 0 else math.pi]
        else:
            t2 = math.acos(c2)
            branches = [t2, -t2]
        out = []
        for t2 in branches:
            t1 = math.atan2(py, px) - math.atan2(a2 * math.sin(t2), a1 + a2 * math.cos(t2))
            out.append((_wrap(t1), _wrap(t2), _wrap(phi - t1 - t2)))
        return out

    # -- velocity and acceleration -----------------------------------------------------
    def jacobian(self, theta) -> np.ndarray:
        """J (3x3), rows (omega, v_x, v_y) (angular first, as the spatial [omega; v]):
        column i = [1; E r_i], r_i from joint i to the end effector."""
        pts = self.points(theta)
        r = pts[-1] - pts[:3]
        return np.vstack([np.ones(3), (E @ r.T)])

    def jacobian_dot(self, theta, theta_dot) -> np.ndarray:
        """dJ/dt (3x3), rows (omega, v_x, v_y): column i = [0; E rdot_i] with rdot_i = sum_{k>=i} a_k phidot_k
        E (cos phi_k, sin phi_k), phi_k = theta_1 + ... + theta_k."""
        theta, theta_dot = self._angles(theta), self._angles(theta_dot)
        phis, rates = np.cumsum(theta), np.cumsum(theta_dot)
        v = (np.array(self.a) * rates)[:, None] * (E @ np.c_[np.cos(phis), np.sin(phis)].T).T
        rdot = np.cumsum(v[::-1], axis=0)[::-1]           # rdot_i = sum over k >= i
        return np.vstack([np.zeros(3), E @ rdot.T])

    def twist(self, theta, theta_dot) -> np.ndarray:
        """(phidot, xdot, ydot) = J thetadot."""
        return self.jacobian(theta) @ self._angles(theta_dot)

    def joint_rates(self, theta, twist) -> np.ndarray:
        """thetadot with J thetadot = twist; SingularPoseError at a singular pose."""
        return np.linalg.solve(self._regular(theta), np.asarray(twist, float))

    def joint_accelerations(self, theta, theta_dot, twist_dot) -> np.ndarray:
        """thetaddot with J thetaddot = tdot - Jdot thetadot."""
        J = self._regular(theta)
        rhs = np.asarray(twist_dot, float) - self.jacobian_dot(theta, theta_dot) @ self._angles(theta_dot)
        return np.linalg.solve(J, rhs)

    # -- statics --------------------------------------------------------------------
    def torques(self, theta, wrench) -> np.ndarray:
        """tau = J^T w for the wrench w = (n, f_x, f_y) the end effector exerts on its
        environment."""
        return self.jacobian(theta).T @ np.asarray(wrench, float)

    def wrench(self, theta, tau) -> np.ndarray:
        """The wrench w = (n, f_x, f_y) the end effector exerts on its environment while
        the joint torques tau hold the arm: J^T w = tau; SingularPoseError at a singular
        pose."""
        return np.linalg.solve(self._regular(theta).T, np.asarray(tau, float))

    # -- helpers --------------------------------------------------------------------
    def _angles(self, theta) -> np.ndarray:
        theta = np.asarray(theta, float)
        if theta.shape != (3,):
            raise ValueError(f"Planar3R: expected 3 joint values, got shape {theta.shape}")
        return theta

    def _regular(self, theta) -> np.ndarray:
        theta = self._angles(theta)
        a1, a2, _ = self.a
        det = a1 * a2 * math.sin(theta[1])
        # |det J| / (a1 a2) = |sin theta2|, the relative distance to the singular pose,
        # against the package's one threshold
        if abs(det) < a1 * a2 / WARN_COND:
            raise SingularPoseError(f"Planar3R: singular pose, theta2 = {theta[1]:.6g} rad (the "
                                    f"arm is stretched or folded), det J = {det:.3g}")
        return self.jacobian(theta)
