"""An independent numeric reference: plain numpy rigid-body algorithms on a Robot.

Nothing here shares code with the symbolic derivation: frames are multiplied out
numerically, M comes from the composite-rigid-body algorithm (spatial inertias summed
in the base frame), tau from the recursive Newton-Euler algorithm (velocities and
accelerations outward, forces and moments inward). `eomgen check` and the tests use it
as one of the oracles for the generated code.

Shapes: q, qd, qdd (n,); frames 4x4 in the base frame; Jacobians 6 x n, rows [omega; v].
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ..tables.robot import Robot


def _number(e: sp.Expr, values: dict[sp.Symbol, float]) -> float:
    if e.free_symbols:
        e = e.xreplace({s: sp.Float(values[s]) for s in e.free_symbols})
    return float(e)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class NumericRobot:
    """A Robot with numbers for all its parameters (`params`: name -> value)."""

    def __init__(self, robot: Robot, params: dict[str, float] | None = None):
        params = params or {}
        missing = [p for p in robot.params if p not in params]
        if missing:
            raise ValueError(f"values needed for the table's symbols: {', '.join(missing)}")
        vals = {sp.Symbol(k, real=True): float(v) for k, v in params.items()}

        def num(e):
            return _number(e, vals)
        self.value = num                # a table expression as a number

        self.n = robot.n
        self.standard = robot.convention == "standard"
        self.revolute = np.array([link.revolute for link in robot.links])
        self.geometry = np.array([[num(link.a), num(link.alpha), num(link.d), num(link.theta)]
                                  for link in robot.links])
        self.origins = [None if link.origin is None else
                        np.r_[np.c_[np.array([num(x) for x in link.origin[:9]]).reshape(3, 3),
                                    [num(x) for x in link.origin[9:]]], [[0, 0, 0, 1.0]]]
                        for link in robot.links]
        self.mass = np.array([num(link.mass) for link in robot.links])
        self.com = np.array([[num(x) for x in link.com] for link in robot.links])
        self.inertia = np.array([[[num(x) for x in row] for row in link.inertia_matrix().tolist()]
                                 for link in robot.links])
        G = np.array([num(link.gear_ratio) for link in robot.links])
        self.armature = np.array([num(link.motor_inertia) for link in robot.links]) * G ** 2
        self.viscous = np.array([num(link.viscous) for link in robot.links]) * G ** 2
        self.coulomb = np.array([[num(c) for c in link.coulomb] for link in robot.links]) \
            * np.abs(G)[:, None]
        # base and tool as numpy 4x4 (their own rpy code: independent of the table's);
        # the dynamics run in base axes, g_0 = R_base^T g_world
        world = robot.world_gravity if robot.world_gravity is not None else robot.gravity
        self.base = _placement([num(x) for x in robot.base[0]], [num(x) for x in robot.base[1]])
        self.tool = _placement([num(x) for x in robot.tool[0]], [num(x) for x in robot.tool[1]])
        self.g = self.base[:3, :3].T @ np.array([num(x) for x in world])
        if robot.payload is not None:
            self._add_payload(*robot.payload, num)

    # -- kinematics -------------------------------------------------------------------
    def _link(self, i: int, qi: float) -> np.ndarray:
        origin = self.origins[i]
        if origin is not None:            # ^{i-1}T_{J_i}, then the motion about/along z
            M = np.eye(4)
            if self.revolute[i]:
                M[:2, :2] = [[np.cos(qi), -np.sin(qi)], [np.sin(qi), np.cos(qi)]]
            else:
                M[2, 3] = qi
            return origin @ M
        a, alpha, d, theta = self.geometry[i]
        if self.revolute[i]:
            theta = theta + qi
        else:
            d = d + qi
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        Rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        Rx = np.array([[1.0, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        Tz, Tx = np.eye(4), np.eye(4)
        Tz[2, 3], Tx[0, 3] = d, a
        return Rz @ Tz @ Tx @ Rx if self.standard else Rx @ Tx @ Rz @ Tz

    def frames(self, q) -> list[np.ndarray]:
        """^0T_i for i = 0..n, each 4x4."""
        out = [np.eye(4)]
        for i in range(self.n):
            out.append(out[-1] @ self._link(i, q[i]))
        return out

    def axes(self, frames) -> list[tuple[np.ndarray, np.ndarray]]:
        """(e_j, o_j) of each joint axis in the base frame."""
        k = 0 if self.standard else 1
        return [(frames[j + k][:3, 2], frames[j + k][:3, 3]) for j in range(self.n)]

    def _add_payload(self, mass, com, inertia, num) -> None:
        """The payload (at the tool frame) as part of the last link: masses add, centres
        of mass average, inertias shift to the common centre (Huygens-Steiner)."""
        m_p = num(mass)
        R, t = self.tool[:3, :3], self.tool[:3, 3]
        c_p = t + R @ np.array([num(x) for x in com])
        xx, yy, zz, xy, yz, xz = (num(x) for x in inertia)
        I_p = R @ np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) @ R.T
        m_n, c_n, I_n = self.mass[-1], self.com[-1], self.inertia[-1]
        m = m_n + m_p
        c = (m_n * c_n + m_p * c_p) / m if m > 0 else c_n

        def steiner(mass, d):
            return mass * (d @ d * np.eye(3) - np.outer(d, d))
        self.inertia[-1] = I_n + steiner(m_n, c_n - c) + I_p + steiner(m_p, c_p - c)
        self.mass[-1], self.com[-1] = m, c

    def fk(self, q) -> np.ndarray:
        """Pose of the tool frame in the world, 4x4 (frame {n} in {0} without base and
        tool)."""
        return self.base @ self.frames(q)[-1] @ self.tool

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian of the tool frame's origin, 6 x n, rows [omega; v], world
        axes."""
        F = self.frames(q)
        p = (F[-1] @ self.tool)[:3, 3]
        J = np.zeros((6, self.n))
        for j, (e, o) in enumerate(self.axes(F)):
            if self.revolute[j]:
                J[:3, j], J[3:, j] = e, np.cross(e, p - o)
            else:
                J[3:, j] = e
        R = self.base[:3, :3]
        return np.vstack([R @ J[:3], R @ J[3:]])

    # -- dynamics ---------------------------------------------------------------------
    def _bodies(self, F):
        """Per link: centre of mass (3,) and inertia about it (3x3), base axes."""
        c = [F[i + 1][:3, :3] @ self.com[i] + F[i + 1][:3, 3] for i in range(self.n)]
        Ic = [F[i + 1][:3, :3] @ self.inertia[i] @ F[i + 1][:3, :3].T for i in range(self.n)]
        return c, Ic

    def M(self, q) -> np.ndarray:
        """Composite-rigid-body algorithm in base-frame Plucker coordinates [omega; v]:
        M_jk = S_j^T (sum of spatial inertias of links >= max(j, k)) S_k."""
        F = self.frames(q)
        c, Ic = self._bodies(F)
        S = np.zeros((6, self.n))
        for j, (e, o) in enumerate(self.axes(F)):
            S[:, j] = np.r_[e, np.cross(o, e)] if self.revolute[j] else np.r_[np.zeros(3), e]
        composite = np.zeros((6, 6))
        M = np.zeros((self.n, self.n))
        for i in reversed(range(self.n)):
            C = _skew(c[i])
            m = self.mass[i]
            composite += np.block([[Ic[i] + m * C @ C.T, m * C], [m * C.T, m * np.eye(3)]])
            for j in range(i + 1):
                M[j, i] = M[i, j] = S[:, j] @ composite @ S[:, i]
        return M + np.diag(self.armature)

    def friction(self, qd) -> np.ndarray:
        """Joint friction torque (n,): G^2 B qd + |G| Tc(sign qd)."""
        qd = np.asarray(qd, dtype=float)
        coul = np.where(qd > 0, self.coulomb[:, 0], np.where(qd < 0, self.coulomb[:, 1], 0.0))
        return self.viscous * qd + coul

    def rnea(self, q, qd, qdd, *, gravity: bool = True, friction: bool = True) -> np.ndarray:
        """Recursive Newton-Euler: joint torques (n,) for the motion (q, qd, qdd)."""
        F = self.frames(q)
        c, Ic = self._bodies(F)
        axes = self.axes(F)
        p = [f[:3, 3] for f in F]
        w, dw = np.zeros(3), np.zeros(3)
        a = -self.g if gravity else np.zeros(3)      # acceleration of frame origin p_i
        acc, omega, alpha = [], [], []
        for i in range(self.n):
            e = axes[i][0]
            r = p[i + 1] - p[i]
            if self.standard:
                # joint i sits at p_i-1 (a point of link i-1 on the axis); r moves with link i
                if self.revolute[i]:
                    dw = dw + e * qdd[i] + np.cross(w, e * qd[i])
                    w = w + e * qd[i]
                    a = a + np.cross(dw, r) + np.cross(w, np.cross(w, r))
                else:
                    a = (a + np.cross(dw, r) + np.cross(w, np.cross(w, r))
                         + e * qdd[i] + 2 * np.cross(w, e * qd[i]))
            else:
                # joint i sits at p_i; r is fixed in link i-1 (plus the slide along e)
                a = a + np.cross(dw, r) + np.cross(w, np.cross(w, r))
                if self.revolute[i]:
                    dw = dw + e * qdd[i] + np.cross(w, e * qd[i])
                    w = w + e * qd[i]
                else:
                    a = a + e * qdd[i] + 2 * np.cross(w, e * qd[i])
            rc = c[i] - p[i + 1]
            acc.append(a + np.cross(dw, rc) + np.cross(w, np.cross(w, rc)))
            omega.append(w)
            alpha.append(dw)
        tau = np.zeros(self.n)
        f_next, n_next, o_next = np.zeros(3), np.zeros(3), np.zeros(3)
        for i in reversed(range(self.n)):
            e, o = axes[i]
            fc = self.mass[i] * acc[i]
            f = fc + f_next
            n = (Ic[i] @ alpha[i] + np.cross(omega[i], Ic[i] @ omega[i])
                 + np.cross(c[i] - o, fc) + n_next + np.cross(o_next - o, f_next))
            tau[i] = e @ n if self.revolute[i] else e @ f
            f_next, n_next, o_next = f, n, o
        tau = tau + self.armature * np.asarray(qdd, dtype=float)
        return tau + self.friction(qd) if friction else tau

    def gravity(self, q) -> np.ndarray:
        """Gravity torque dV/dq (n,), by RNEA at zero velocity and acceleration."""
        z = np.zeros(self.n)
        return self.rnea(q, z, z, friction=False)

    def kinetic_energy(self, q, qd) -> float:
        """Sum over links of 1/2 m v_c^2 + 1/2 omega^T I omega, plus the rotors'."""
        F = self.frames(q)
        c, Ic = self._bodies(F)
        T = 0.5 * self.armature @ np.square(qd)
        for i in range(self.n):
            Jw, Jv = np.zeros(3), np.zeros(3)
            for j, (e, o) in enumerate(self.axes(F)[: i + 1]):
                if self.revolute[j]:
                    Jw = Jw + e * qd[j]
                    Jv = Jv + np.cross(e, c[i] - o) * qd[j]
                else:
                    Jv = Jv + e * qd[j]
            T += 0.5 * self.mass[i] * Jv @ Jv + 0.5 * Jw @ Ic[i] @ Jw
        return float(T)

    def potential_energy(self, q) -> float:
        """V = -sum_i m_i g . c_i (J), zero with every mass at the base origin."""
        c, _ = self._bodies(self.frames(q))
        return float(-sum(m * self.g @ ci for m, ci in zip(self.mass, c)))


def _placement(xyz, rpy) -> np.ndarray:
    """4x4 of translation xyz and rotation Rz(yaw) Ry(pitch) Rx(roll) (URDF's rpy)."""
    r, p, y = rpy
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rz @ Ry @ Rx, xyz
    return T
