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
        """`expr` with every intermediate replaced by its definition (memoized), for
        printing small models; large ones grow quickly when inlined."""
        memo: dict[sp.Basic, sp.Basic] = {}

        def go(e):
            hit = memo.get(e)
            if hit is None:
                if e in self.definitions:
                    hit = go(self.definitions[e])
                elif not e.args:
                    hit = e
                else:
                    hit = e.func(*[go(a) for a in e.args])
                memo[e] = hit
            return hit
        return go(sp.sympify(expr))


    def inlined_size(self, expr: sp.Expr, limit: int) -> int:
        """The number of nodes of `expr` once inlined (as a tree), counted without
        inlining it; any count above `limit` is returned as limit + 1."""
        memo: dict[sp.Basic, int] = {}

        def go(e):
            hit = memo.get(e)
            if hit is None:
                hit = go(self.definitions[e]) if e in self.definitions else \
                    1 + sum(go(a) for a in e.args)
                memo[e] = hit = min(hit, limit + 1)
            return hit
        try:
            return go(sp.sympify(expr))
        except RecursionError:            # a program deeper than Python's stack
            return limit + 1

    def term(self, matrix: sp.MatrixBase) -> Term:
        """`matrix` (in this program's intermediates) as a Term, which prints written out."""
        out = Term(matrix)
        out.program = self
        return out


# A term is printed written out when its entries have at most this many nodes in all:
# the planar arms' M, C and tau, not a 6-joint arm's (which would print for minutes).
MAX_SHOWN_NODES = 20_000


class Term(sp.MutableDenseMatrix):
    """A matrix of a model, written in the program's intermediates (_Ic1_22, ...),
    printed (str, repr, pprint, LaTeX, Jupyter) in the named atoms: the joint symbols, s_i
    = sin q_i, c_i = cos q_i and the parameters. A term whose written-out form would be
    larger than MAX_SHOWN_NODES prints in the intermediates, as does what arithmetic
    makes of a term; `written_out()` gives the expanded matrix whatever its size."""

    program: Program | None = None

    def written_out(self) -> sp.Matrix:
        """The matrix with every intermediate replaced by its definition."""
        plain = sp.Matrix(self)
        return plain if self.program is None else plain.applyfunc(self.program.inline)

    def _shown(self) -> sp.Matrix:
        plain = sp.Matrix(self)
        if self.program is None or not self.program.definitions:
            return plain
        size = 0
        for e in plain:
            size += self.program.inlined_size(e, MAX_SHOWN_NODES)
            if size > MAX_SHOWN_NODES:
                return plain
        return self.written_out()

    def __str__(self) -> str:                # (Matrix's own __str__ skips the printers)
        return str(self._shown())

    # the printers' hooks (sympy.printing.printer.Printer._print looks for them)
    def _sympystr(self, printer):
        return printer._print(self._shown())

    def _pretty(self, printer):
        return printer._print(self._shown())

    def _latex(self, printer):
        return printer._print(self._shown())


def _trivial(e: sp.Expr) -> bool:
    if e.is_Atom:
        return True
    # -x, 2*x: a single multiply, not worth a name.
    return e.is_Mul and len(e.args) == 2 and e.args[0].is_Number and e.args[1].is_Atom
