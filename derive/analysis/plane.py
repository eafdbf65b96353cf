"""Planar arms: the plane of motion, and the lecture's three-row form of J.

An arm is planar when every revolute axis is parallel to one base axis k and every
joint moves its end point within the plane normal to it: the columns of the geometric
Jacobian (rows [omega; v]) then have omega along k and v normal to k. With (u, w, k) a
right-handed cycle of the base axes (x0, y0, z0) the twist reduces to (omega_k, v_u,
v_w), the wrench to (n_k, f_u, f_w), and J to 3 x n with columns [1; E r_i] for a
revolute joint (r_i from its axis to the end point, E = [[0, -1], [1, 0]]) and [0; e_i]
for a prismatic one. Reduction is a row selection S (3 x 6): J_p = S J, w = S^T w_p.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import Kinematics

# Components below this, relative to the arm's size, are zero.
PLANAR_TOL = 1e-9
NAMES = ("x0", "y0", "z0")


@dataclass(frozen=True)
class Plane:
    """The plane of a planar arm: its normal is `sign` times base axis `k` (the direction
    of the revolute axes), spanned by the base axes u, w with (u, w, normal) right-handed,
    so that a revolute joint's column is [1; E r_i] whichever way the axes point."""

    k: int
    sign: int = 1

    @property
    def u(self) -> int:
        return (self.k + 1) % 3 if self.sign > 0 else (self.k + 2) % 3

    @property
    def w(self) -> int:
        return (self.k + 2) % 3 if self.sign > 0 else (self.k + 1) % 3

    @property
    def name(self) -> str:
        a, b = sorted((self.u, self.w))
        normal = ("" if self.sign > 0 else "-") + NAMES[self.k]
        return f"the {NAMES[a]}-{NAMES[b]} plane (revolute axes along {normal})"

    @property
    def S(self) -> np.ndarray:
        """The reduction, 3 x 6: J_p = S J, t_p = S t, w_p = S w and back w = S^T w_p
        (rows: omega about the normal, v_u, v_w)."""
        S = np.zeros((3, 6))
        S[0, self.k] = self.sign
        S[1, 3 + self.u] = S[2, 3 + self.w] = 1.0
        return S


def plane(kin: Kinematics, q) -> Plane | None:
    """The plane of motion of `kin`'s arm, or None if it is not planar (tested at q and
    at two seeded random configurations, so that a pose cannot fake it)."""
    if not kin.revolute.any():
        return None
    rng = np.random.default_rng(0)
    configurations = [np.asarray(q, float), *rng.uniform(-np.pi, np.pi, (2, kin.n))]
    J = kin.jacobian(configurations[0])
    scale = max(1.0, float(np.abs(J).max()))
    first = int(np.flatnonzero(kin.revolute)[0])
    k = int(np.argmax(np.abs(J[:3, first])))
    sign = 1 if J[k, first] > 0 else -1
    for x in configurations:
        J = kin.jacobian(x)
        off = [i for i in range(3) if i != k]
        if np.abs(J[off]).max() > PLANAR_TOL * scale or np.abs(J[3 + k]).max() > PLANAR_TOL * scale:
            return None
    return Plane(k, sign)
