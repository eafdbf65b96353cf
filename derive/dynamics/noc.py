"""The natural orthogonal complement (NOC): the equations of motion from the bodies'
Newton-Euler equations, with the constraint wrenches eliminated.

Stack the twists of the n bodies (eomgen.derive.dynamics.screws) as t = [t_1; ...; t_n] (6n x 1). For a
serial chain t = T(q) qd, with the twist-shaping matrix T (6n x n) whose block i is the
geometric Jacobian of body i's mass centre, rows [omega; cdot]. Constraint wrenches do
no work on any admissible motion, T^T w^C = 0: T is an orthogonal complement of the
constraints. With the system dyads MM = diag(M_i) and WW = diag(W_i) (6n x 6n), the
stacked Newton-Euler equations MM tdot = -WW MM t + w^W + w^C, multiplied by T^T,
give

    M(q) qdd + C(q, qd) qd = tau + gamma + delta,
    M = T^T MM T,   C = T^T (MM Tdot + WW MM T),
    gamma = T^T w^G (gravity wrenches [0; m_i g]),  delta = dissipation (-friction),

plus the rotors' inertia Jm G^2 qdd on the diagonal of M. All in base-frame axes;
Tdot is the time derivative over the straight-line program (forward mode).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .. import symbols
from ..core.calculus import Derivative
from ..core.kinematics import Chain, com_position, point_jacobian
from . import screws


@dataclass(frozen=True)
class NOC:
    """T, Tdot (6n x n), the system dyads MM, WW (6n x 6n), and the terms of the
    equations of motion: M, C (n x n), Cqd = C qd, gamma (n x 1)."""

    T: sp.Matrix
    Tdot: sp.Matrix
    MM: sp.Matrix
    WW: sp.Matrix
    M: sp.Matrix
    C: sp.Matrix
    Cqd: sp.Matrix
    gamma: sp.Matrix


def natural_orthogonal_complement(ch: Chain, ddt: Derivative) -> NOC:
    """The NOC terms of the chain `ch` (numeric inertial parameters); intermediates
    are named _noc_* in the chain's program; `ddt` is the time derivative over it."""
    robot, program = ch.robot, ch.program
    n = ch.n
    _, qd, _ = symbols.joint_symbols(n)
    v = sp.Matrix(qd)
    g = sp.Matrix(robot.gravity)
    blocks, dots, Ms, Ws = [], [], [], []
    M = sp.zeros(n, n)
    Cqd = sp.zeros(n, 1)
    C = sp.zeros(n, n)
    gamma = sp.zeros(n, 1)
    for i in range(1, n + 1):
        link = robot.links[i - 1]
        Ti = point_jacobian(ch, i, com_position(ch, i))
        Tdi = ddt.matrix(Ti)
        R = ch.frames[i].R
        RI = program.bind_matrix(f"_noc_RI{i}", sp.expand(R * link.inertia_matrix()))
        I_base = program.bind_matrix(f"_noc_I{i}", sp.expand(RI * R.T))   # about c_i, base axes
        t = program.bind_matrix(f"_noc_t{i}", sp.expand(Ti * v))          # twist of body i
        Mi = screws.inertia_dyad(I_base, link.mass)
        Wi = screws.angular_velocity_dyad(t[0:3, 0])
        mu = program.bind_matrix(f"_noc_mu{i}", sp.expand(screws.momentum(Mi, t)))
        # T_i^T (M_i Tdot_i qd + W_i mu_i): body i's share of C qd
        rate = program.bind_matrix(f"_noc_r{i}", sp.expand(Mi * (Tdi * v) + Wi * mu))
        Cqd += Ti.T * rate
        MT = Mi * Ti
        M += Ti.T * MT
        C += Ti.T * (Mi * Tdi + Wi * MT)
        gamma += Ti.T * screws.wrench(sp.zeros(3, 1), link.mass * g)
        blocks.append(Ti)
        dots.append(Tdi)
        Ms.append(Mi)
        Ws.append(Wi)
    for j, link in enumerate(robot.links):
        M[j, j] += link.motor_inertia * link.gear_ratio ** 2
    for j in range(n):
        for k in range(j, n):
            M[j, k] = program.bind(f"_noc_M{j + 1}_{k + 1}", sp.expand(M[j, k]))
        for k in range(j):
            M[j, k] = M[k, j]
    Cqd = program.bind_matrix("_noc_Cqd", sp.expand(Cqd))
    return NOC(T=sp.Matrix.vstack(*blocks), Tdot=sp.Matrix.vstack(*dots),
               MM=sp.diag(*Ms), WW=sp.diag(*Ws), M=M, C=C, Cqd=Cqd, gamma=gamma)
