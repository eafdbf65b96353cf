"""Kinetic and potential energy and the generalized inertia matrix.

M is built from the link Jacobians, not by differentiating T twice (the lecture's
impractical route):

    M = sum_i  m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i  +  diag(Jm_i G_i^2)

with Jv_i the Jacobian of link i's centre of mass, Jw_i its angular part, R_i the
orientation of frame {i} and I_i the inertia about the centre of mass in frame-{i}
axes. The rotational term is evaluated in frame {i}: (R_i^T e_j)^T I_i (R_i^T e_k).
"""

from __future__ import annotations

import sympy as sp

from ..core.kinematics import Chain, com_position, point_jacobian


def mass_matrix(ch: Chain, name: str = "_M") -> sp.Matrix:
    """Generalized inertia matrix M(q), shape (n, n), joint space, motor inertia included.

    Entries of the upper triangle are named {name}{j}_{k} in the chain's program."""
    n, links = ch.n, ch.robot.links
    M = sp.zeros(n, n)
    for i in range(1, n + 1):
        link = links[i - 1]
        R = ch.frames[i].R
        Jc = point_jacobian(ch, i, com_position(ch, i))
        w = [R.T * Jc[0:3, j] for j in range(i)]          # joint axes in frame {i}
        I = link.inertia_matrix()
        for j in range(i):
            for k in range(j, i):
                term = link.mass * Jc[3:6, j].dot(Jc[3:6, k])
                if links[j].revolute and links[k].revolute:
                    term += (w[j].T * I * w[k])[0, 0]
                M[j, k] += term
    for j, link in enumerate(links):
        M[j, j] += link.motor_inertia * link.gear_ratio ** 2
    for j in range(n):
        for k in range(j, n):
            M[j, k] = ch.program.bind(f"{name}{j + 1}_{k + 1}", M[j, k])
        for k in range(j):
            M[j, k] = M[k, j]
    return M


def kinetic_energy(M: sp.Matrix, qd: tuple[sp.Symbol, ...]) -> sp.Expr:
    """T = 1/2 qd^T M qd, a scalar."""
    v = sp.Matrix(qd)
    return (v.T * M * v)[0, 0] / 2


def potential_energy(ch: Chain, bodies=None) -> sp.Expr:
    """V = -sum_i m_i g^T c_i, a scalar; g is the gravity vector in base-frame axes.

    With `bodies` (eomgen.derive.core.inertia) it is written in their first moments instead,
    m_i c_i = m_i p_i + R_i h_i, so that it is linear in the inertial parameters."""
    g = sp.Matrix(ch.robot.gravity)
    if bodies is None:
        return -sp.Add(*[ch.robot.links[i - 1].mass * g.dot(com_position(ch, i))
                         for i in range(1, ch.n + 1)])
    return -sp.Add(*[g.dot(b.m * ch.frames[i].p + ch.frames[i].R * b.h)
                     for i, b in enumerate(bodies, start=1)])


def power(tau, qd) -> sp.Expr:
    """Power supplied to the system by the joint torques, Pi = tau^T qd, a scalar."""
    return (sp.Matrix(tau).T * sp.Matrix(qd))[0, 0]


def rayleigh(robot, qd) -> sp.Expr:
    """Rayleigh's dissipation function of the viscous friction,
    Delta = 1/2 sum_i G_i^2 B_i qd_i^2, a scalar: its gradient by qd is the viscous
    friction torque, and 2 Delta the power it dissipates (Coulomb friction, not
    derivable from such a function, enters the equations as a generalized force)."""
    return sp.Add(*[link.gear_ratio ** 2 * link.viscous * v ** 2
                    for link, v in zip(robot.links, qd)]) / 2
