"""Chain-rule differentiation on the shared expression graph.

SymPy's `diff` walks an expression as a tree, so a subexpression shared by many
entries (a link frame reused by every later link) is differentiated once per use. The
operator here memoizes on the subexpression itself, so each distinct node of the
graph is differentiated once, and the result keeps the sharing for CSE.

A `Derivative` is defined by a chain rule: how each atom changes,
``D = sum_k (d/d atom_k) * rules[atom_k]``. With ``rules = {s_k: c_k, c_k: -s_k}`` it is
the partial derivative by a revolute q_k; with ``{s_k: c_k*qd_k, ...}`` the time derivative.
A Piecewise (Coulomb friction) is differentiated branch by branch, valid away from its
switching points: constant branches give 0.
"""

from __future__ import annotations

from typing import Mapping

import sympy as sp

from .program import Program


class Derivative:
    """A linear derivation on expressions polynomial in the rule atoms.

    With a `program`, a symbol it defines is differentiated through its definition,
    and the result is itself bound in the program as `<symbol>_<tag>` (forward mode).
    """

    def __init__(self, rules: Mapping[sp.Symbol, sp.Expr], program: Program | None = None,
                 tag: str = "d"):
        self.rules = {k: v for k, v in rules.items() if v != 0}
        self._atoms = frozenset(self.rules)
        self._memo: dict[sp.Basic, sp.Expr] = {}
        self._deps: dict[sp.Basic, bool] = {}
        self.program = program
        self.tag = tag

    def depends(self, e: sp.Basic) -> bool:
        """True when `e` contains one of the rule atoms (also through definitions)."""
        hit = self._deps.get(e)
        if hit is None:
            if e.is_Symbol:
                hit = e in self._atoms
                if not hit and self.program is not None and e in self.program.definitions:
                    hit = self.depends(self.program.definitions[e])
            else:
                hit = any(self.depends(a) for a in e.args)
            self._deps[e] = hit
        return hit

    def __call__(self, e: sp.Basic) -> sp.Expr:
        if not self.depends(e):
            return sp.S.Zero
        hit = self._memo.get(e)
        if hit is None:
            hit = self._derive(e)
            self._memo[e] = hit
        return hit

    def matrix(self, m: sp.Matrix) -> sp.Matrix:
        """The derivative of every entry of `m`."""
        return m.applyfunc(self)

    def _derive(self, e: sp.Basic) -> sp.Expr:
        if e.is_Symbol:
            if e in self.rules:
                return self.rules[e]
            # depends(e) holds for a symbol of no rule only through the program
            assert self.program is not None
            d = self(self.program.definitions[e])
            return self.program.bind(f"{e.name}_{self.tag}", d)
        if e.is_Add:
            return sp.Add(*[self(a) for a in e.args])
        if e.is_Mul:
            args = e.args
            terms = []
            for i, a in enumerate(args):
                da = self(a)
                if da != 0:
                    terms.append(sp.Mul(*args[:i], da, *args[i + 1:]))
            return sp.Add(*terms)
        if e.is_Pow:
            base, exp = e.args
            if self.depends(exp):
                raise NotImplementedError(f"exponent depends on a joint variable: {e}")
            return exp * base ** (exp - 1) * self(base)
        if isinstance(e, sp.Piecewise):
            # away from the switching points a branch's derivative is its value's: a
            # constant branch (Coulomb friction) has none
            pieces = [(self(value), cond) for value, cond in e.args]
            if all(d == 0 for d, _ in pieces):
                return sp.S.Zero
            return sp.Piecewise(*pieces)
        raise NotImplementedError(f"cannot differentiate {type(e).__name__}: {e}")
