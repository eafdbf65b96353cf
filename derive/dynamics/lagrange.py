"""The Euler-Lagrange terms of a serial manipulator, in the lecture's alternative form

    d/dt(dT/dqd) - dT/dq + dV/dq + dDelta/dqd = tau - tau_Coulomb,    i.e.
    tau = M(q) qdd + Mdot qd - dT/dq + dV/dq + tau_friction
        = M(q) qdd + C(q, qd) qd + g(q) + tau_friction

with d/dt(dT/dqd) = d/dt(M qd) = M qdd + Mdot qd, Delta = 1/2 qd^T D qd Rayleigh's
dissipation function of the viscous friction and tau_friction = dDelta/dqd + tau_Coulomb
(`friction`). With Pi = tau^T qd the power supplied, the equation gives the power
balance Pi = d(T + V)/dt + 2 Delta + qd^T tau_Coulomb.

Derivatives are taken with the memoized chain-rule operator of eomgen.derive.core.calculus on
the shared graph of M, never on expanded expressions and never with `simplify`:
  dM/dq_k  once per joint; Mdot = d/dt M in forward mode along the motion (the same
  value as sum_k qd_k dM/dq_k, in fewer operations); (dT/dq)_k = 1/2 qd^T dM/dq_k qd;
  C_kj = sum_i Gamma_ijk qd_i with the Christoffel symbols
  Gamma_ijk = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k),
so that Mdot - 2C is skew-symmetric and C qd = Mdot qd - dT/dq.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .. import symbols
from ..core.calculus import Derivative
from ..core.kinematics import Chain
from ..core.program import Program
from ..tables.robot import Robot
from .energy import mass_matrix, potential_energy, rayleigh


def partials(robot: Robot, program: Program) -> list[Derivative]:
    """d/dq_k for each joint, acting on expressions in the trigonometric atoms and the
    intermediates of `program` (derivatives named <symbol>_q<k>)."""
    q, _, _ = symbols.joint_symbols(robot.n)
    s, c = symbols.trig_atoms(robot.n)
    return [Derivative({s[k]: c[k], c[k]: -s[k]} if link.revolute else {q[k]: sp.S.One},
                       program, f"q{k + 1}")
            for k, link in enumerate(robot.links)]


def time_derivative(robot: Robot, program: Program) -> Derivative:
    """d/dt along the motion, acting on expressions in q (prismatic), s, c and the
    intermediates of `program` (derivatives named <symbol>_t)."""
    q, qd, _ = symbols.joint_symbols(robot.n)
    s, c = symbols.trig_atoms(robot.n)
    rules = {}
    for k, link in enumerate(robot.links):
        if link.revolute:
            rules[s[k]] = c[k] * qd[k]
            rules[c[k]] = -s[k] * qd[k]
        else:
            rules[q[k]] = qd[k]
    return Derivative(rules, program, "t")


def coulomb(robot: Robot) -> sp.Matrix:
    """Coulomb friction as a generalized force, (n, 1): |G| Tc(sign qd), Tc = Tc+ for
    qd > 0, Tc- for qd < 0, 0 at rest. It has no dissipation function (its power
    |G| Tc qd is not a quadratic form in qd), so it enters the equations beside dDelta/dqd."""
    _, qd, _ = symbols.joint_symbols(robot.n)
    out = []
    for v, link in zip(qd, robot.links):
        tp, tn = link.coulomb
        if tp != 0 or tn != 0:    # |G| inside the branches: no multiplication at run time
            g = sp.Abs(link.gear_ratio)
            out.append(sp.Piecewise((g * tp, v > 0), (g * tn, v < 0), (0, True)))
        else:
            out.append(sp.S.Zero)
    return sp.Matrix(out)


def friction(robot: Robot) -> sp.Matrix:
    """Joint friction torque, (n, 1): dDelta/dqd + Coulomb, with Delta = 1/2 qd^T D qd
    Rayleigh's dissipation function of the viscous friction (D = diag(G_i^2 B_i),
    eomgen.derive.dynamics.energy.rayleigh), so that the Euler-Lagrange equation reads
    d/dt(dT/dqd) - dT/dq + dV/dq + dDelta/dqd = tau - Coulomb; this is
    G^2 B qd + |G| Tc(sign qd), the Robotics Toolbox's model referred to the joint."""
    _, qd, _ = symbols.joint_symbols(robot.n)
    Delta = rayleigh(robot, qd)
    return sp.Matrix([sp.diff(Delta, v) for v in qd]) + coulomb(robot)


@dataclass(frozen=True)
class Terms:
    """The Euler-Lagrange terms of a given M: the operators d/dq_k (`dq`) and d/dt
    (`ddt`), Mdot, C (n, n), dTdq, dVdq (n, 1) and V."""

    dq: list[Derivative]
    ddt: Derivative
    Mdot: sp.Matrix
    dTdq: sp.Matrix
    V: sp.Expr
    dVdq: sp.Matrix
    C: sp.Matrix


# The fewest joints for which C reads named half velocities (terms).
HALVED_FROM = 4


def terms(robot: Robot, ch: Chain, program: Program, M: sp.Matrix, bodies) -> Terms:
    """Mdot, dT/dq, V, dV/dq and the Christoffel C of M (n, n), by the rules above;
    `bodies` are the links' inertias (eomgen.derive.core.inertia) for V."""
    n = robot.n
    _, qd, _ = symbols.joint_symbols(n)
    dq = partials(robot, program)
    dM = [d.matrix(M) for d in dq]
    ddt = time_derivative(robot, program)
    Mdot = ddt.matrix(M)   # forward mode along the motion: cheaper than sum_k qd_k dM/dq_k
    v = sp.Matrix(qd)
    dTdq = sp.Matrix([(v.T * dM[k] * v)[0, 0] / 2 for k in range(n)])
    V = potential_energy(ch, bodies)
    dVdq = sp.Matrix([d(V) for d in dq])
    # From 4 joints on, the halved velocities are named once, so that each entry of C
    # needs no halving of its own (measured: Stanford 571 -> 551 operations, Puma 560
    # 816 -> 793, Panda 2 228 -> 2 193, a 4-joint chain 470 -> 462). Below, the halving
    # mostly folds into numeric coefficients for free and the names cost more (planar
    # 2R 7 -> 9, 3R 50 -> 53).
    half = [program.bind(f"_hqd{i + 1}", qd[i] / 2, always=True) if n >= HALVED_FROM
            else qd[i] / 2 for i in range(n)]
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sp.Add(*[(dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * half[i]
                               for i in range(n)])
    return Terms(dq, ddt, Mdot, dTdq, V, dVdq, C)


def lagrange_form(robot: Robot, ch: Chain, dq: list[Derivative], ddt: Derivative,
                  dVdq: sp.Matrix, fr: sp.Matrix):
    """(M, tau(qdd = 0), tau) in the Lagrange form with M from the link Jacobians."""
    n = robot.n
    _, qd, qdd = symbols.joint_symbols(n)
    v = sp.Matrix(qd)
    ML = mass_matrix(ch, name="_ML")
    dTdq = sp.Matrix([(v.T * d.matrix(ML) * v)[0, 0] / 2 for d in dq])
    nonlinear = ddt.matrix(ML) * v - dTdq + dVdq + fr
    return ML, nonlinear, ML * sp.Matrix(qdd) + nonlinear
