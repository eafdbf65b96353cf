"""Readable symbolic terms, and the lecture's worked example step by step.

For small robots the terms of a Model are printed as formulas in sin and cos of the joint
angles: the straight-line program is inlined, the atoms s_i, c_i become sin(q_i),
cos(q_i), and each entry is simplified with trigsimp. Expressions grow quickly with the
number of joints, so this is limited to MAX_JOINTS.

`steps(model)` follows the lecture's Euler-Lagrange example (planar 2R/3R arm):
angular velocities, mass-centre velocities and their squared magnitudes, T, the
generalized inertia matrix, V, the power supplied, Mdot, dT/dq, dV/dq and the final
equations of motion  M qdd + Mdot qd - dT/dq + dV/dq = tau (+ friction).
"""

from __future__ import annotations

import sympy as sp

from .. import symbols
from ..core.kinematics import com_position, point_jacobian
from ..dynamics.energy import power
from ..model import Model

MAX_JOINTS = 3
TERMS = ("M", "Mdot", "dTdq", "dVdq", "C", "tau", "dtau_dq", "dtau_dqd", "dg_dq")
DERIVATIVE_TERMS = ("dtau_dq", "dtau_dqd", "dg_dq")    # need derive_model(derivatives=True)


class TooLarge(ValueError):
    """The robot has too many joints for printed formulas."""


def check_size(robot) -> None:
    """TooLarge unless `robot` is small enough for printed formulas."""
    if robot.n > MAX_JOINTS:
        raise TooLarge(f"{robot.file}: symbolic terms are printed for robots of at most "
                       f"{MAX_JOINTS} joints, this one has {robot.n} (use --ops)")


def readable(model: Model, expr) -> sp.Expr | sp.Matrix:
    """`expr` (an expression or matrix of the model) in sin/cos of the joint angles,
    inlined and simplified."""
    n = model.robot.n
    q, _, _ = symbols.joint_symbols(n)
    s, c = symbols.trig_atoms(n)
    trig = {**{s[i]: sp.sin(q[i]) for i in range(n)}, **{c[i]: sp.cos(q[i]) for i in range(n)}}

    def one(e):
        e = model.program.inline(e).xreplace(trig)
        return sp.factor_terms(sp.trigsimp(sp.expand(e)))
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(one)
    return one(sp.sympify(expr))


def term(model: Model, name: str) -> sp.Matrix:
    """One of TERMS, readable (n x n or n x 1); a derivative term needs a model derived
    with derivatives (ValueError otherwise)."""
    check_size(model.robot)
    if name in DERIVATIVE_TERMS and not model.derivatives:
        raise ValueError(f"{name}: derive the model with derivatives=True")
    value = {"M": model.M, "Mdot": model.Mdot, "dTdq": model.dTdq, "dVdq": model.dVdq,
             "C": model.C, "tau": model.tau, "dtau_dq": model.dtau_dq,
             "dtau_dqd": model.dtau_dqd, "dg_dq": model.dg_dq}[name]
    return readable(model, value)


def steps(model: Model) -> list[tuple[str, object]]:
    """The lecture's steps, in order, as (title, readable value) pairs."""
    check_size(model.robot)
    robot, ch = model.robot, model.chain
    n = robot.n
    _, qd, _ = symbols.joint_symbols(n)
    v = sp.Matrix(qd)
    tau = sp.Matrix(sp.symbols(f"tau1:{n + 1}", real=True))
    twists = []
    for i in range(1, n + 1):
        J = point_jacobian(ch, i, com_position(ch, i))
        twists.append((J[0:3, :] * v, J[3:6, :] * v))
    out = [(f"1) angular velocity of link {i}, omega_{i} (base frame)", readable(model, w))
           for i, (w, _) in enumerate(twists, start=1)]
    out += [(f"2) velocity of the mass centre of link {i}, cdot_{i}", readable(model, cd))
            for i, (_, cd) in enumerate(twists, start=1)]
    out += [(f"3) |cdot_{i}|^2", readable(model, cd.dot(cd)))
            for i, (_, cd) in enumerate(twists, start=1)]
    out.append(("4) kinetic energy T = 1/2 qd^T M qd", readable(model, model.T)))
    out.append(("   generalized inertia matrix M (its components)", readable(model, model.M)))
    out.append(("5) potential energy V", readable(model, model.V)))
    out.append(("6) power supplied Pi = tau^T qd", power(tau, v)))
    out.append(("7) time derivative of M, Mdot", readable(model, model.Mdot)))
    out.append(("8) partial derivative dT/dq", readable(model, model.dTdq)))
    out.append(("9) Mdot qd - dT/dq = C qd", readable(model, model.Mdot * v - model.dTdq)))
    out.append(("10) partial derivative dV/dq", readable(model, model.dVdq)))
    out.append(("11) equations of motion: M qdd + Mdot qd - dT/dq + dV/dq + friction = tau",
                readable(model, model.tau)))
    return out


def render(value, latex: bool = False) -> str:
    """A value as Unicode pretty-print text, or as LaTeX."""
    if latex:
        return sp.latex(value)
    return sp.pretty(value, use_unicode=True, wrap_line=False)
