"""A straight-line program: named intermediate quantities of a derivation.

Instead of one growing expression tree per output, the derivation names each
intermediate quantity (a frame entry, a centre of mass, an entry of M, a derivative of
one of these) with a symbol and records its definition in terms of earlier symbols.
Expressions stay small, differentiation works entry by entry (forward mode over the
program), and the generated code reads as the derivation does.

Names begin with an underscore, which table symbols may not, so they never clash.
"""

from __future__ import annotations

import sympy as sp


class Program:
    """An ordered list of definitions symbol := expression (topologically sorted)."""

    def __init__(self) -> None:
        self.definitions: dict[sp.Symbol, sp.Expr] = {}

    def bind(self, name: str, expr: sp.Expr, always: bool = False) -> sp.Expr:
        """A symbol standing for `expr`, or `expr` itself when it is too small to name
        (unless `always`: a small value read many times, such as q̇_i / 2 in C)."""
        expr = sp.sympify(expr)
        if _trivial(expr) and not (always and not expr.is_Atom):
            return expr
        sym = sp.Symbol(name, real=True)
        if sym in self.definitions:
            raise ValueError(f"intermediate {name} defined twice")
        self.definitions[sym] = expr
        return sym

    def bind_matrix(self, name: str, m: sp.Matrix) -> sp.Matrix:
        """Bind each entry as name + its row and column digits."""
        rows, cols = m.shape
        out = sp.zeros(rows, cols)
        for r in range(rows):
            for c in range(cols):
                suffix = f"{r}{c}" if cols > 1 else f"{r}"
                out[r, c] = self.bind(f"{name}_{suffix}", m[r, c])
        return out

    def items(self):
        return self.definitions.items()

    def inline(self, expr: sp.Expr) -> sp.Expr:
        """`expr` with every intermediate replaced by its definition (write_out of one
        expression)."""
        return self.write_out(sp.sympify(expr))

    def write_out(self, value):
        """`value` (an expression, a matrix, a tuple of them, or None) with every
        intermediate replaced by its definition: in the atoms q, qd, qdd, s, c and the
        parameters. One memo serves all its entries; iterative, for programs deeper than
        Python's stack."""
        if value is None:
            return None
        if isinstance(value, tuple):
            return tuple(self.write_out(v) for v in value)
        memo: dict[sp.Basic, sp.Basic] = {}

        def one(e: sp.Basic) -> sp.Basic:
            stack = [e]
            while stack:
                node = stack[-1]
                if node in memo:
                    stack.pop()
                    continue
                parts = (self.definitions[node],) if node in self.definitions else node.args
                waiting = [a for a in parts if a not in memo]
                if waiting:
                    stack.extend(waiting)
                    continue
                stack.pop()
                if node in self.definitions:
                    memo[node] = memo[parts[0]]
                elif not node.args:
                    memo[node] = node
                else:
                    memo[node] = node.func(*[memo[a] for a in node.args])
            return memo[e]
        if isinstance(value, sp.MatrixBase):
            return sp.Matrix(value.rows, value.cols, [one(x) for x in value])
        return one(sp.sympify(value))


def _trivial(e: sp.Expr) -> bool:
    if e.is_Atom:
        return True
    # -x, 2*x: a single multiply, not worth a name.
    return e.is_Mul and len(e.args) == 2 and e.args[0].is_Number and e.args[1].is_Atom
