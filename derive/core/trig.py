"""s_i² + c_i² = 1 inside sums, the one trigonometric identity the derivations apply.

The derivations work with the atoms s_i = sin q_i and c_i = cos q_i as plain symbols
(eomgen.derive.symbols), so polynomial arithmetic never sees that identity. A link whose inertia
is symmetric about its joint axis (Ixx = Iyy: a rotor, a cylinder, the Puma's wrist)
contributes I (s² + c²) to its composite inertia when rotated into the previous frame;
without the identity, the generated code computes that sum, and the sine and cosine of
the angle, to get 1. `sp.trigsimp` would find it but takes far too long on a program;
this rule is linear in the terms of each sum and changes nothing else. It is applied
where the sum arises, to the composite inertias of eomgen.derive.dynamics.newton_euler.crba
(on every bound expression it cost a 12-joint chain 16 % of its derivation time for
nothing more); M's derivatives, C and T inherit it.
"""

from __future__ import annotations

import re

import sympy as sp

_ATOM = re.compile(r"([sc])(\d+)\Z")     # eomgen.derive.symbols.trig_atoms; no table symbol is so named


def pythagoras(expr: sp.Expr) -> sp.Expr:
    """`expr` with every pair of terms r·s_i² + r·c_i² of a sum (the same factor r, the
    same joint i) replaced by r, in every sum of the tree, until no pair is left (the
    terms a replacement leaves may pair again: a s1² s2² + a c1² s2² + a s1² c2² +
    a c1² c2² is a). Subtrees without such a pair are returned as they are."""
    expr = sp.sympify(expr)
    if not any(_square(p) for p in expr.atoms(sp.Pow)):
        return expr
    memo: dict[sp.Basic, sp.Basic] = {}

    def go(e):
        hit = memo.get(e)
        if hit is None:
            args = [go(a) for a in e.args]
            hit = e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e
            while hit.is_Add:
                fewer = _in_sum(hit)
                if fewer is hit:
                    break
                hit = fewer
            memo[e] = hit
        return hit

    return go(expr)


def _square(f) -> tuple[str, str] | None:
    """("s" or "c", joint digits) when f is s_i² or c_i², else None."""
    if f.is_Pow and f.exp == 2 and f.base.is_Symbol:
        m = _ATOM.match(f.base.name)
        if m:
            return m.group(1), m.group(2)
    return None


def _in_sum(e: sp.Add) -> sp.Expr:
    """One round: the terms paired in order (each with the first unused partner), or e
    itself when no pair is found."""
    waiting: dict[tuple, list[int]] = {}     # (joint, r, "s" or "c") -> unpaired terms
    used: set[int] = set()
    ones: list[sp.Expr] = []
    for k, term in enumerate(e.args):
        factors = sp.Mul.make_args(term)
        keys = []
        for j, f in enumerate(factors):
            square = _square(f)
            if square is not None:
                kind, joint = square
                keys.append((joint, sp.Mul(*factors[:j], *factors[j + 1:]), kind))
        for joint, rest, kind in keys:
            partners = waiting.get((joint, rest, "c" if kind == "s" else "s"), [])
            while partners and partners[0] in used:
                partners.pop(0)
            if partners:
                used.update((partners.pop(0), k))
                ones.append(rest)
                break
        else:
            for key in keys:
                waiting.setdefault(key, []).append(k)
    if not ones:
        return e
    return sp.Add(*(t for k, t in enumerate(e.args) if k not in used), *ones)
