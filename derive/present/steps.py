"""Readable symbolic terms, and the lecture's derivation step by step.

For small robots the terms of a Model are printed as formulas in sin and cos of the joint
angles: the straight-line program is inlined, the atoms s_i, c_i become sin(q_i),
cos(q_i), each entry is simplified with trigsimp, and the table's exact numbers read back
exactly (`exact`: 1/12, pi/2, 4 rather than 0.0833333, 1.5708, 4.0). Expressions grow
quickly with the number of joints, so this is limited to MAX_JOINTS.

`steps(model)` follows the lecture's Euler-Lagrange derivation with its names: angular
velocities, mass-centre velocities, T and the generalized inertia matrix M, V, the
Lagrangian L = T - V, the generalized momentum p = dT/dqd = M qd, Mdot, d/dt(dT/dqd),
dT/dq, dV/dq, the dissipation function Delta and dDelta/dqd, the power supplied Pi,
ending in d/dt(dT/dqd) - dT/dq + dV/dq + dDelta/dqd (+ Coulomb) = tau. With a model
derived by the natural orthogonal complement (method "noc") it shows that derivation
instead: T, Tdot, the system dyads MM and WW, M = T^T MM T, C = T^T (MM Tdot + WW MM T).
"""

from __future__ import annotations

import math

import sympy as sp

from .. import symbols
from ..core.kinematics import com_position, point_jacobian
from ..dynamics.energy import power
from ..dynamics.lagrange import coulomb
from ..model import Model

MAX_JOINTS = 3
TERMS = ("M", "Mdot", "dTdq", "dVdq", "C", "tau", "friction", "Delta", "dtau_dq", "dtau_dqd",
         "dg_dq")
DERIVATIVE_TERMS = ("dtau_dq", "dtau_dqd", "dg_dq")    # need derive_model(derivatives=True)
# A float is read back as p/q (or p/q pi) when within this relative distance of it and q
# is at most MAX_DENOMINATOR: what a table's "1/12" or "pi/2" became in float64.
EXACT_TOL = 1e-14
MAX_DENOMINATOR = 360


class TooLarge(ValueError):
    """The robot has too many joints for printed formulas."""


def check_size(robot) -> None:
    """TooLarge unless `robot` is small enough for printed formulas."""
    if robot.n > MAX_JOINTS:
        raise TooLarge(f"{robot.file}: symbolic terms are printed for robots of at most "
                       f"{MAX_JOINTS} joints, this one has {robot.n} (use --ops)")


def exact_number(x: float) -> sp.Expr:
    """The float x as a reader wrote it, exactly: an Integer when integral; p/q or p/q pi
    when x is that value to round-off (EXACT_TOL) with q <= MAX_DENOMINATOR; otherwise the
    decimal of its 15 significant digits. 0.08333333333333333 -> 1/12,
    1.5707963267948966 -> pi/2, 4.0 -> 4, 0.672 -> 84/125 (printed 0.672 by `decimals`)."""
    x = float(x)
    if not math.isfinite(x):
        return sp.Float(x)
    if abs(x) >= 2 ** 53:                 # beyond float64's integers: its 15 digits
        return sp.Rational(f"{x:.15g}")
    if x == int(x):
        return sp.Integer(int(x))
    for factor, unit in ((1.0, sp.S.One), (math.pi, sp.pi)):
        r = sp.Rational(x / factor).limit_denominator(MAX_DENOMINATOR)
        if abs(float(r) * factor - x) <= EXACT_TOL * abs(x):
            return r * unit
    return sp.Rational(f"{x:.15g}")


def exact(expr):
    """`expr` (an expression or matrix) with each Float replaced by exact_number, so
    that simplification runs in exact arithmetic."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(exact)
    expr = sp.sympify(expr)
    floats = expr.atoms(sp.Float)
    return expr.xreplace({f: exact_number(f) for f in floats}) if floats else expr


def decimals(expr, halves: bool = False):
    """`expr` with each rational whose denominator is 2^a 5^b (a terminating decimal
    such as 0.672 or 14.715, and with `halves` 0.5 and 0.25, else 1/2 and 1/4 as in a
    formula) printed as that decimal: the table's decimals read back as written, its
    fractions (1/12) as fractions."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: decimals(e, halves))
    expr = sp.sympify(expr)
    # not the coefficients of pi (pi/10, not 0.1 pi) nor exponents (x**(1/5))
    keep = {a for m in expr.atoms(sp.Mul) if m.has(sp.pi) for a in m.args if a.is_Rational}
    keep |= {p.exp for p in expr.atoms(sp.Pow) if p.exp.is_Rational}
    swap = {r: sp.Float(f"{float(r):.15g}", 15)     # printed short by render
            for r in expr.atoms(sp.Rational) - keep
            if _terminating(r.q) or (halves and r.q in (2, 4))}
    return expr.xreplace(swap) if swap else expr


def plain(value) -> str:
    """A table's number as one line of text, exactly as a reader wrote it: 1/12, π/2,
    0.672, 4 (not 0.0833333, 1.5708, 4.0)."""
    e = exact(value)
    text = sp.sstr(decimals(e, halves=not e.has(sp.pi)), full_prec=False)
    return text.replace("pi", "π").replace("*", "·")


def _terminating(q: int) -> bool:
    """Whether 1/q is a terminating decimal other than 1, 1/2 and 1/4."""
    if q in (1, 2, 4):
        return False
    while q % 2 == 0:
        q //= 2
    while q % 5 == 0:
        q //= 5
    return q == 1


def _denominator(expr) -> int:
    return max((r.q for r in expr.atoms(sp.Rational)), default=1)


def readable(model: Model, expr) -> sp.Expr | sp.Matrix:
    """`expr` (an expression or matrix of the model) in sin/cos of the joint angles,
    inlined, simplified and with the table's exact numbers read back (`exact`)."""
    n = model.robot.n
    q, _, _ = symbols.joint_symbols(n)
    s, c = symbols.trig_atoms(n)
    trig = {**{s[i]: sp.sin(q[i]) for i in range(n)}, **{c[i]: sp.cos(q[i]) for i in range(n)}}

    def one(e):
        e = sp.trigsimp(sp.expand(exact(model.program.inline(e).xreplace(trig))))
        factored = sp.factor_terms(e)
        # a common factor only where it does not raise the denominators (not 1/600) and
        # is no decimal, which `decimals` would multiply back in (not 1/20)
        df, de = _denominator(factored), _denominator(e)
        return decimals(factored if df < de or (df == de and not _terminating(df)) else e)
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(one)
    return one(sp.sympify(expr))


def term(model: Model, name: str) -> sp.Matrix:
    """One of TERMS, readable (n x n, n x 1 or a scalar Delta); a derivative term needs a
    model derived with derivatives (ValueError otherwise). C is the Christoffel matrix,
    or with method "noc" the NOC's C = T^T (MM Tdot + WW MM T) (the two differ; both
    give the same C qd)."""
    check_size(model.robot)
    if name in DERIVATIVE_TERMS and not model.derivatives:
        raise ValueError(f"{name}: derive the model with derivatives=True")
    C = model.noc.C if model.noc is not None else model.forms.C
    value = {"M": model.forms.M, "Mdot": model.forms.Mdot, "dTdq": model.forms.dTdq, "dVdq": model.forms.dVdq,
             "C": C, "tau": model.forms.tau, "friction": model.forms.friction, "Delta": model.forms.Delta,
             "dtau_dq": model.forms.dtau_dq, "dtau_dqd": model.forms.dtau_dqd, "dg_dq": model.forms.dg_dq}[name]
    return readable(model, value)


def term_title(model: Model, name: str) -> str:
    """The heading `eomgen show --term` prints above a term."""
    what = {"C": ("Coriolis matrix C, by the natural orthogonal complement: "
                  "T^T (MM Tdot + WW MM T)" if model.noc is not None else
                  "Coriolis matrix C, from the Christoffel symbols of M"),
            "Delta": "Rayleigh's dissipation function Delta = 1/2 qd^T D qd",
            "friction": "friction torque dDelta/dqd + Coulomb"}.get(name)
    return f"{name} of {model.robot.name}" + (f" ({what})" if what else "")


def steps(model: Model) -> list[tuple[str, object]]:
    """The lecture's steps, in order, as (title, readable value) pairs: the
    Euler-Lagrange derivation, or with method "noc" the natural orthogonal complement."""
    check_size(model.robot)
    if model.noc is not None:
        return noc_steps(model)
    robot, ch = model.robot, model.chain
    n = robot.n
    _, qd, qdd = symbols.joint_symbols(n)
    v, a = sp.Matrix(qd), sp.Matrix(qdd)
    tau = sp.Matrix(sp.symbols(f"tau1:{n + 1}", real=True))
    twists = []
    for i in range(1, n + 1):
        J = point_jacobian(ch, i, com_position(ch, i))
        twists.append((J[0:3, :] * v, J[3:6, :] * v))
    out = [(f"1) angular velocity of link {i}, ω{i} (base frame)", readable(model, w))
           for i, (w, _) in enumerate(twists, start=1)]
    out += [(f"2) velocity of the mass centre of link {i}, ċ{i}", readable(model, cd))
            for i, (_, cd) in enumerate(twists, start=1)]
    out += [(f"3) |ċ{i}|²", readable(model, cd.dot(cd)))
            for i, (_, cd) in enumerate(twists, start=1)]
    p = model.forms.M * v
    ddt_p = model.forms.M * a + model.forms.Mdot * v
    dDelta = sp.Matrix([sp.diff(model.forms.Delta, x) for x in qd])
    fc = coulomb(robot)
    out.append(("4) kinetic energy T = ½ q̇ᵀ M q̇", readable(model, model.forms.T)))
    out.append(("   generalized inertia matrix M = ∂²T/∂q̇²", readable(model, model.forms.M)))
    out.append(("5) potential energy V", readable(model, model.forms.V)))
    out.append(("6) Lagrangian L = T − V", readable(model, model.forms.T - model.forms.V)))
    out.append(("7) generalized momentum p = ∂T/∂q̇ = M q̇", readable(model, p)))
    out.append(("8) time derivative of M, Ṁ", readable(model, model.forms.Mdot)))
    out.append(("9) d/dt(∂T/∂q̇) = M q̈ + Ṁ q̇", readable(model, ddt_p)))
    out.append(("10) ∂T/∂q", readable(model, model.forms.dTdq)))
    out.append(("11) ∂V/∂q", readable(model, model.forms.dVdq)))
    out.append(("12) dissipation function Δ = ½ q̇ᵀ D q̇ (viscous friction)",
                readable(model, model.forms.Delta)))
    out.append(("13) ∂Δ/∂q̇", readable(model, dDelta)))
    coulomb_note = ""
    if any(e != 0 for e in fc):
        out.append(("    Coulomb friction τ_C, a generalized force (it has no Δ)",
                    decimals(exact(fc))))
        coulomb_note = " + τ_C"
    out.append(("14) power supplied Π = τᵀ q̇ (τ = ∂Π/∂q̇)", power(tau, v)))
    lhs = ddt_p - model.forms.dTdq + model.forms.dVdq + dDelta + fc
    out.append((f"15) equations of motion: d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q + ∂Δ/∂q̇{coulomb_note} = τ",
                readable(model, lhs)))
    return out


def noc_steps(model: Model) -> list[tuple[str, object]]:
    """The natural orthogonal complement's steps (eomgen.derive.dynamics.noc), in order; a
    model derived with method "noc" (ValueError otherwise)."""
    noc, n = model.noc, model.robot.n
    if noc is None:
        raise ValueError(f"noc_steps: derive the model with method 'noc', not {model.method!r}")
    _, _, qdd = symbols.joint_symbols(n)
    a = sp.Matrix(qdd)
    delta = -model.forms.friction
    return [
        ("1) twist-shaping matrix T (6n × n): the stacked twists t = T q̇", readable(model, noc.T)),
        ("2) its time derivative Ṫ", readable(model, noc.Tdot)),
        ("3) system mass dyad 𝕄 = diag(M_i), M_i = diag(I_i, m_i 1) (6n × 6n)",
         readable(model, noc.MM)),
        ("4) system angular-velocity dyad 𝕎 = diag(W_i), W_i = diag(Ω_i, O) (6n × 6n)",
         readable(model, noc.WW)),
        ("5) kinetic energy T = ½ tᵀ 𝕄 t = ½ q̇ᵀ M q̇", readable(model, model.forms.T)),
        ("6) generalized inertia matrix M = Tᵀ 𝕄 T (+ rotors)", readable(model, noc.M)),
        ("7) Coriolis matrix C = Tᵀ (𝕄 Ṫ + 𝕎 𝕄 T)", readable(model, noc.C)),
        ("8) gravity γ = Tᵀ w^G", readable(model, noc.gamma)),
        ("9) dissipation δ = −∂Δ/∂q̇ (− Coulomb)", readable(model, delta)),
        ("10) equations of motion: M q̈ + C q̇ − γ − δ = τ",
         readable(model, noc.M * a + noc.Cqd - noc.gamma - delta)),
    ]


def render(value, latex: bool = False) -> str:
    """A value as Unicode pretty-print text, or as LaTeX."""
    if latex:
        return sp.latex(value, full_prec=False)
    return sp.pretty(value, use_unicode=True, wrap_line=False, full_prec=False)
