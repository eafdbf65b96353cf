"""Inertial parameters of the links in barycentric form, numeric or symbolic.

The dynamics is linear in ten parameters per link i, all in frame-{i} axes and about the
frame's origin o_i (not about the centre of mass):

    m_i,   h_i = m_i c_i = (mx_i, my_i, mz_i),
    I_i = I_c,i - m_i [c_i x]^2   (parallel-axis theorem: about o_i)
        = [[Ixx_i, Ixy_i, Ixz_i], [Ixy_i, Iyy_i, Iyz_i], [Ixz_i, Iyz_i, Izz_i]],

where the table's `com` is c_i and its `inertia` is I_c,i, about the centre of mass.
Ixy etc. are tensor entries (the products of inertia with a minus sign), as in the
table. With `symbolic(robot)` these become the symbols m1, mx1, ..., Izz1, m2, ...
(PARAMETER_NAMES order per link), so that M and tau come out linear in them.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .. import symbols
from ..errors import TableError
from ..tables.robot import Link, Robot

PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")


@dataclass(frozen=True)
class Body:
    """One link's mass m, first moment h = m c (3x1) and inertia I about o_i (3x3),
    frame-{i} axes; for a numeric table also its centre of mass c and inertia Ic about
    it, which give Newton-Euler a shorter form (fewer nonzero entries than I)."""

    m: sp.Expr
    h: sp.Matrix
    I: sp.Matrix
    c: sp.Matrix | None = None
    Ic: sp.Matrix | None = None


def skew(v: sp.Matrix) -> sp.Matrix:
    """The cross-product matrix [v x], 3x3."""
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def carry(body: Body, R: sp.Matrix, p: sp.Matrix, program=None, tag: str = "",
          products: bool = True, diagonal: bool = True) -> Body:
    """`body` (about o_b, frame-{b} axes) about o_a in frame-{a} axes, where
    ^{a}T_b = (R, p), by the parallel-axis theorem with first moments:
        h' = R h + m p,
        I' = R I R^T + m (|p|^2 E - p p^T) + 2 (p . Rh) E - (p Rh^T + Rh p^T),
    whose diagonal is (R I R^T)_kk + sum over l != k of t_l, t_l = p_l (m p_l + 2 Rh_l).

    With a `program` (eomgen.derive.core.program), `products` names R I and R h there (_RI{tag}_rc,
    _Rh{tag}_r: expanding R I R^T at once would repeat the products of R I, which pays
    when R holds sines and cosines) and `diagonal` the t_l (_dI{tag}_l, which the three
    diagonal entries share: pays for parameter combinations)."""
    m = body.m
    RI, Rh = sp.expand(R * body.I), sp.expand(R * body.h)
    if program is not None and products:
        RI = program.bind_matrix(f"_RI{tag}", RI)
        Rh = program.bind_matrix(f"_Rh{tag}", Rh)
    t = [sp.expand(p[k] * (m * p[k] + 2 * Rh[k])) for k in range(3)]
    if program is not None and diagonal:
        t = [program.bind(f"_dI{tag}_{k}", e) for k, e in enumerate(t)]
    I = sp.Matrix(sp.expand(RI * R.T))
    for k in range(3):
        for c in range(3):
            if k == c:
                I[k, k] += sum(t[l] for l in range(3) if l != k)
            else:
                I[k, c] -= sp.expand(p[k] * Rh[c] + p[c] * Rh[k] + m * p[k] * p[c])
    return Body(m, sp.expand(Rh + m * p), I)


def from_com(m: sp.Expr, c: sp.Matrix, Ic: sp.Matrix) -> Body:
    """The Body of mass m, centre of mass c and inertia Ic about it (parallel-axis
    theorem: I = Ic - m [c x]^2 about the origin)."""
    return Body(m, m * c, sp.expand(Ic - m * skew(c) * skew(c)), c, Ic)


def from_link(link: Link) -> Body:
    """The table's CoM-based values in barycentric form (parallel-axis theorem)."""
    return from_com(link.mass, sp.Matrix(link.com), link.inertia_matrix())


def numeric(robot: Robot) -> tuple[Body, ...]:
    """Every link's Body from the table's numbers (parallel-axis theorem)."""
    return tuple(from_link(link) for link in robot.links)


def parameter_names(robot: Robot) -> tuple[str, ...]:
    """m1, mx1, ..., Izz1, m2, ...: 10 per link."""
    return tuple(f"{p}{i + 1}" for i in range(robot.n) for p in PARAMETER_NAMES)


def symbolic(robot: Robot) -> tuple[tuple[Body, ...], tuple[sp.Symbol, ...]]:
    """Bodies whose parameters are the symbols of `parameter_names`, and those symbols.

    Raises TableError if one of those names is already a symbol of the table."""
    names = parameter_names(robot)
    clash = sorted(set(names) & set(robot.params))
    if clash:
        raise TableError(f"{robot.file}: symbol {clash[0]!r} is also the name of an inertial "
                         "parameter of --symbolic-inertia; rename it in the table")
    syms = tuple(symbols.param(p) for p in names)
    bodies = []
    for i in range(robot.n):
        m, hx, hy, hz, xx, xy, xz, yy, yz, zz = syms[10 * i: 10 * i + 10]
        bodies.append(Body(m, sp.Matrix([hx, hy, hz]),
                           sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])))
    return tuple(bodies), syms


def values(robot: Robot, params: dict[str, float] | None = None) -> dict[str, float]:
    """The table's inertial parameters as numbers, name -> value (`parameter_names`);
    `params` gives values to the table's own symbols."""
    subs = {symbols.param(k): v for k, v in (params or {}).items()}
    out = {}
    for i, body in enumerate(numeric(with_payload(robot))):
        entries = (body.m, *body.h, body.I[0, 0], body.I[0, 1], body.I[0, 2], body.I[1, 1],
                   body.I[1, 2], body.I[2, 2])
        for p, e in zip(PARAMETER_NAMES, entries):
            out[f"{p}{i + 1}"] = float(sp.sympify(e).xreplace(subs))
    return out


def with_payload(robot: Robot) -> Robot:
    """`robot` with its payload (carried at the tool frame) added to the last link: one
    rigid body of mass m_n + m_p, centre of mass the mass-weighted mean, and inertia about
    it by the parallel-axis theorem, in frame-{n} axes; `robot` itself without a payload.
    The last link must then be numeric (a TableError otherwise)."""
    if robot.payload is None:
        return robot
    import dataclasses
    last = robot.links[-1]
    if not all(sp.sympify(v).is_number for v in (last.mass, *last.com, *last.inertia)):
        raise TableError("a payload needs a numeric last link (mass, com, inertia)",
                         file=robot.file, link=robot.n, field="payload")
    m_p, c_p, I_p = robot.payload
    T = robot.tool_transform()
    R, t = T[:3, :3], T[:3, 3]
    c_p = t + R * sp.Matrix(c_p)                        # frame {n}
    Ic_p = R * _tensor(I_p) * R.T
    m = last.mass + m_p
    c_n = sp.Matrix(last.com)
    c = (last.mass * c_n + m_p * c_p) / m if m != 0 else c_n
    E = sp.eye(3)

    def shift(mass, d):                                 # mass (|d|^2 E - d d^T)
        return mass * ((d.T * d)[0] * E - d * d.T)
    Ic = _tensor(last.inertia) + shift(last.mass, c_n - c) + Ic_p + shift(m_p, c_p - c)
    Ic = Ic.applyfunc(lambda e: sp.Float(float(e)) if e != 0 else sp.Integer(0))
    merged = dataclasses.replace(
        last, mass=sp.Float(float(m)), com=tuple(sp.Float(float(x)) for x in c),
        inertia=(Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[1, 2], Ic[0, 2]))
    return dataclasses.replace(robot, links=robot.links[:-1] + (merged,), payload=None)


def _tensor(v) -> sp.Matrix:
    xx, yy, zz, xy, yz, xz = v
    return sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
