"""Partial derivatives of the dynamics, for optimal control, MPC and linearisation.

    dtau_dq  (n, n): d tau / d q,   column k = d tau / d q_k at (q, qd, qdd)
    dtau_dqd (n, n): d tau / d qd,  column k = d tau / d qd_k
    dg_dq    (n, n): d g / d q of the gravity torque g = dV/dq (the Hessian of V: symmetric)

tau is the inverse dynamics as the model's method writes it (motor inertia and friction
included), so these are the derivatives of exactly what the generated inverse_dynamics
computes. Each column is one forward-mode pass of the chain-rule operator of
derive.core.calculus over the shared program: the recursion's sharing carries over, and
a joint's motion reaches only the quantities that depend on it. d tau / d qdd is M(q).

Friction: the viscous term contributes G^2 B on the diagonal of dtau_dqd; Coulomb
friction is piecewise constant in qd, so its derivative is 0 away from qd = 0 (and does
not exist at qd = 0, where the generated code also returns 0).

The forward dynamics' derivatives need no symbols of their own: at qdd = FD(q, qd, tau),
d qdd / d x = -M^-1 d tau / d x for x = q, qd and d qdd / d tau = M^-1 (the generated
forward_dynamics_derivatives solves with the factored M).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .. import symbols
from ..core.calculus import Derivative
from ..core.program import Program
from ..tables.robot import Robot


@dataclass(frozen=True)
class Derivatives:
    """dtau_dq, dtau_dqd and dg_dq, each (n, n): row i is output i, column k the
    variable k."""

    dtau_dq: sp.Matrix
    dtau_dqd: sp.Matrix
    dg_dq: sp.Matrix


def velocity_partials(robot: Robot, program: Program) -> list[Derivative]:
    """d/dqd_k for each joint (derivatives named <symbol>_qd<k>)."""
    _, qd, _ = symbols.joint_symbols(robot.n)
    return [Derivative({v: sp.S.One}, program, f"qd{k + 1}") for k, v in enumerate(qd)]


def jacobian_by(partials: list[Derivative], f: sp.Matrix) -> sp.Matrix:
    """(len(f), len(partials)): column k the derivative of the vector f by partials[k]."""
    return sp.Matrix([[d(e) for d in partials] for e in f])


def derivatives(robot: Robot, program: Program, dq: list[Derivative], tau: sp.Matrix,
                gravity: sp.Matrix) -> Derivatives:
    """The partial derivatives of `tau` (n, 1) and `gravity` (n, 1); `dq` are the
    operators d/dq_k of derive.dynamics.lagrange.partials on `program`."""
    return Derivatives(dtau_dq=jacobian_by(dq, tau),
                       dtau_dqd=jacobian_by(velocity_partials(robot, program), tau),
                       dg_dq=jacobian_by(dq, gravity))
