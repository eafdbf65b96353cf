"""s_i² + c_i² = 1 inside sums, the one trigonometric identity the derivations apply.

The derivations work with the atoms s_i = sin q_i and c_i = cos q_i as plain symbols
(derive.symbols), so polynomial arithmetic never sees that identity. A link whose inertia
is symmetric about its joint axis (Ixx = Iyy: a rotor, a cylinder, the Puma's wrist)
contributes I (s² + c²) to its composite inertia when rotated into the previous frame;
without the identity, the generated code computes that sum, and the sine and cosine of
the angle, to get 1. `sp.trigsimp` would find it but takes far too long on a program;
this rule is linear in the terms of each sum and changes nothing else.
"""

from __future__ import annotations

import re

import sympy as sp

_ATOM = re.compile(r"([sc])(\d+)\Z")     # derive.symbols.trig_atoms; no table symbol is so named


def pythagoras(expr: sp.Expr) -> sp.Expr:
    """`expr` with every pair of terms r·s_i² + r·c_i² of a sum (the same factor r, the
    same joint i) replaced by r, in every sum of the tree."""
    memo: dict[sp.Basic, sp.Basic] = {}

    def go(e):
        hit = memo.get(e)
        if hit is None:
            hit = e if not e.args else e.func(*[go(a) for a in e.args])
            if hit.is_Add:
                hit = _in_sum(hit)
            memo[e] = hit
        return hit

    return go(sp.sympify(expr))


def _square(f) -> tuple[str, str] | None:
    """("s" or "c", joint digits) when f is s_i² or c_i², else None."""
    if f.is_Pow and f.exp == 2 and f.base.is_Symbol:
        m = _ATOM.match(f.base.name)
        if m:
            return m.group(1), m.group(2)
    return None


def _in_sum(e: sp.Add) -> sp.Expr:
    found: dict[tuple, int] = {}       # (joint, r, "s" or "c") -> its first term's index
    used: set[int] = set()
    ones: list[sp.Expr] = []
    for k, term in enumerate(e.args):
        factors = sp.Mul.make_args(term)
        for j, f in enumerate(factors):
            square = _square(f)
            if square is None:
                continue
            kind, joint = square
            rest = sp.Mul(*factors[:j], *factors[j + 1:])
            other = found.get((joint, rest, "c" if kind == "s" else "s"))
            if other is not None and other not in used and k not in used:
                used.update((other, k))
                ones.append(rest)
                break
            found.setdefault((joint, rest, kind), k)
    if not ones:
        return e
    return sp.Add(*(t for k, t in enumerate(e.args) if k not in used), *ones)
