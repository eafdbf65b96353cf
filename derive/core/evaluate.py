"""Direct numeric evaluation of the symbolic model, without generating code.

Used by `eomgen check` to compare the generated code with the expressions it was
generated from: each node of the expression graph (and each program definition) is
evaluated once, in double precision, with the math module.
"""

from __future__ import annotations

import math
from typing import Mapping

import sympy as sp

_FUNCS = {sp.sin: math.sin, sp.cos: math.cos, sp.Abs: abs}


def state_values(n: int, q, qd, qdd) -> dict[sp.Symbol, float]:
    """Values of the joint symbols and trigonometric atoms of an n-joint model at the
    state (q, qd, qdd), each (n,); revolute or not, s_i = sin q_i and c_i = cos q_i."""
    from .. import symbols
    qs, qds, qdds = symbols.joint_symbols(n)
    s, c = symbols.trig_atoms(n)
    out: dict[sp.Symbol, float] = {}
    for syms, vals in ((qs, q), (qds, qd), (qdds, qdd), (s, map(math.sin, q)),
                       (c, map(math.cos, q))):
        out.update(zip(syms, (float(v) for v in vals)))
    return out


class Evaluator:
    """Evaluates expressions in the given symbol values and program definitions."""

    def __init__(self, values: Mapping[sp.Symbol, float],
                 definitions: Mapping[sp.Symbol, sp.Expr] | None = None):
        self.values = dict(values)
        self.definitions = dict(definitions or {})
        self.memo: dict[sp.Basic, float] = {}

    def __call__(self, e: sp.Basic) -> float:
        hit = self.memo.get(e)
        if hit is None:
            hit = self._eval(e)
            self.memo[e] = hit
        return hit

    def _eval(self, e):
        if e.is_Symbol:
            if e in self.values:
                return float(self.values[e])
            return self(self.definitions[e])
        if e.is_Number or e.is_NumberSymbol:
            return float(e)
        if e is sp.true:
            return True
        if e is sp.false:
            return False
        if e.is_Add:
            return math.fsum(self(a) for a in e.args)
        if e.is_Mul:
            out = 1.0
            for a in e.args:
                out *= self(a)
            return out
        if e.is_Pow:
            return self(e.args[0]) ** self(e.args[1])
        if isinstance(e, sp.Piecewise):
            for value, cond in e.args:
                if self(cond):
                    return self(value)
            return math.nan
        if isinstance(e, sp.StrictGreaterThan):
            return self(e.args[0]) > self(e.args[1])
        if isinstance(e, sp.StrictLessThan):
            return self(e.args[0]) < self(e.args[1])
        if e.func in _FUNCS:
            return _FUNCS[e.func](self(e.args[0]))
        raise NotImplementedError(f"cannot evaluate {type(e).__name__}")

    def matrix(self, m: sp.MatrixBase):
        """Every entry of `m` evaluated, as a float array of its shape."""
        import numpy as np
        return np.array([[self(x) for x in row] for row in m.tolist()], dtype=float)
