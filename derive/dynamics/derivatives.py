"""Partial derivatives of the dynamics, for optimal control, MPC and linearisation.

    dtau_dq  (n, n): d tau / d q,   column k = d tau / d q_k at (q, qd, qdd)
    dtau_dqd (n, n): d tau / d qd,  column k = d tau / d qd_k
    dg_dq    (n, n): d g / d q of the gravity torque g = dV/dq (the Hessian of V: symmetric)

tau is the inverse dynamics as the model's method writes it (motor inertia and friction
included), so these are the derivatives of exactly what the generated inverse_dynamics
computes. Each column of dtau_dq and dg_dq is one forward-mode pass of the chain-rule
operator of eomgen.derive.core.calculus over the shared program: the recursion's sharing carries
over, and a joint's motion reaches only the quantities that depend on it. d tau / d qdd
is M(q).

dtau_dqd needs no pass of its own: tau = M qdd + h(q, qd) + g + friction, where h =
C(q, qd) qd is a quadratic form in qd: in eomgen.derive.dynamics.lagrange's notation,
h_k = sum_ij Gamma_ijk qd_i qd_j with Christoffel symbols symmetric in i and j, so
dh_k/dqd_j = 2 sum_i Gamma_ijk qd_i = 2 C_kj, C the Christoffel Coriolis matrix the model
already has (Panda: 6 823 -> 5 877 operations for both results, against forward mode on
qd). Motor inertia adds G^2 Jm qdd, nothing in qd. Friction: the viscous term adds D = G^2 B, the
Hessian of Rayleigh's dissipation function, on the diagonal; Coulomb friction is piecewise
constant in qd, so its derivative is 0 away from qd = 0 (and does not exist at qd = 0,
where the generated code also returns 0).

The forward dynamics' derivatives: at qdd = FD(q, qd, tau), d qdd / d x = -M^-1 d tau / d x
for x = q, qd and d qdd / d tau = M^-1. There qdd is known only after M is factored, so
the generated forward_dynamics_derivatives does not call inverse_dynamics_derivatives
(a second program from sin q up): it splits d tau / d q = dh_dq + dM_dq . qdd, with

    dh_dq  (n, n):    d h / d q of the nonlinear effects h = tau(qdd = 0)
    dM_dq  (n, n, n): dM_dq[i, j, k] = d M_ij / d q_k (the d/dq_k operators on M, which
                      the Christoffel C already applies: shared)

and takes M, h, dh_dq, dh_dqd = dtau_dqd and dM_dq from one program (the generated
dynamics_derivatives), then (dM_dq . qdd)[i, k] = sum_j dM_dq[i, j, k] qdd_j after the
solve. Panda: 5 917 operations for the five, against 7 112 for dynamics and
inverse_dynamics_derivatives, and 343 multiply-adds for the product.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .. import symbols
from ..core.calculus import Derivative
from ..tables.robot import Robot
from .energy import rayleigh


@dataclass(frozen=True)
class Derivatives:
    """dtau_dq, dtau_dqd, dg_dq and dh_dq, each (n, n): row i is output i, column k the
    variable k; dM_dq: n matrices, dM_dq[k] = d M / d q_k."""

    dtau_dq: sp.Matrix
    dtau_dqd: sp.Matrix
    dg_dq: sp.Matrix
    dh_dq: sp.Matrix
    dM_dq: tuple[sp.Matrix, ...]


def jacobian_by(partials: list[Derivative], f: sp.Matrix) -> sp.Matrix:
    """(len(f), len(partials)): column k the derivative of the vector f by partials[k]."""
    return sp.Matrix([[d(e) for d in partials] for e in f])


def velocity_jacobian(robot: Robot, coriolis: sp.Matrix) -> sp.Matrix:
    """d tau / d qd (n, n) from the Christoffel Coriolis matrix C: 2 C + D, D = diag(G^2 B)
    the viscous friction's (the Hessian of Rayleigh's dissipation function)."""
    _, qd, _ = symbols.joint_symbols(robot.n)
    delta = rayleigh(robot, qd)
    return 2 * coriolis + sp.Matrix(robot.n, robot.n,
                                    lambda i, j: sp.diff(delta, qd[i], qd[j]))


def derivatives(robot: Robot, dq: list[Derivative], tau: sp.Matrix, gravity: sp.Matrix,
                coriolis: sp.Matrix, M: sp.Matrix, nonlinear: sp.Matrix) -> Derivatives:
    """The partial derivatives of `tau` (n, 1), `gravity` (n, 1), `M` (n, n) and
    `nonlinear` (n, 1: tau at qdd = 0); `dq` are the operators d/dq_k of
    eomgen.derive.dynamics.lagrange.partials on the program they are written in, `coriolis` the
    Christoffel C (n, n) of the same model (eomgen.derive.dynamics.lagrange.terms)."""
    return Derivatives(dtau_dq=jacobian_by(dq, tau),
                       dtau_dqd=velocity_jacobian(robot, coriolis),
                       dg_dq=jacobian_by(dq, gravity),
                       dh_dq=jacobian_by(dq, nonlinear),
                       dM_dq=tuple(d.matrix(M) for d in dq))
