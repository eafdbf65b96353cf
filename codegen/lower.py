"""Lowering: one common-subexpression elimination per function, over all its outputs.

A LoweredFunction is straight-line code: the locals it needs (e.g. s1 = sin(q1)), then its
definitions and temporaries _t0, _t1, ... in dependency order, then the output entries.
Nodes are rebuilt without re-evaluation (SymPy's own `cse` re-evaluates every node it
rebuilds, which dominated the run time); integer powers 2..4 become products. The
operation count is stored with the function.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from .ir import FunctionSpec, needed_locals


@dataclass(frozen=True)
class OpCount:
    """Arithmetic operations of lowered code: adds, muls, divisions, function calls."""
    adds: int = 0
    muls: int = 0
    divs: int = 0
    functions: int = 0

    @property
    def total(self) -> int:
        return self.adds + self.muls + self.divs + self.functions

    def __str__(self) -> str:
        return (f"{self.total} ops ({self.adds} add, {self.muls} mul, "
                f"{self.divs} div, {self.functions} function)")


@dataclass(frozen=True)
class LoweredFunction:
    """A function after CSE: its locals, temporaries, output entries and OpCount."""
    spec: FunctionSpec
    locals: tuple[tuple[sp.Symbol, sp.Expr], ...]
    temporaries: tuple[tuple[sp.Symbol, sp.Expr], ...]
    entries: tuple[sp.Expr, ...]
    ops: OpCount


def ops_table(lowered: dict[str, LoweredFunction]) -> list[str]:
    """Text lines tabulating each lowered function's operation count, for file headers."""
    lines = ["Operations after common-subexpression elimination:",
             f"  {'function':<18} {'adds':>6} {'muls':>6} {'divs':>5} {'funcs':>5} {'total':>6}"]
    for name, f in lowered.items():
        o = f.ops
        lines.append(f"  {name:<18} {o.adds:>6} {o.muls:>6} {o.divs:>5} {o.functions:>5} {o.total:>6}")
    return lines


def count_ops(exprs) -> OpCount:
    """Arithmetic operations in the (already CSE'd) trees `exprs`: an n-ary sum is n-1
    adds (subtractions included), an n-ary product n-1 muls (negations included), a
    reciprocal one division; sin, cos, sqrt, other powers and branches are functions."""
    adds = muls = divs = funcs = 0
    stack = list(exprs)
    while stack:
        e = stack.pop()
        if e.is_Atom:
            continue
        if e.is_Add:
            adds += len(e.args) - 1
        elif e.is_Mul:
            muls += len(e.args) - 1
        elif e.is_Pow and e.args[1] == -1:
            divs += 1
        elif isinstance(e, sp.Expr):
            funcs += 1
        stack.extend(e.args)
    return OpCount(adds, muls, divs, funcs)


def _is_cheap(e: sp.Basic) -> bool:
    """Not worth a temporary: an atom, or a number times an atom (-x, 2*x)."""
    return e.is_Atom or (e.is_Mul and len(e.args) == 2 and e.args[0].is_Number
                         and e.args[1].is_Atom)


def _count_uses(exprs) -> dict:
    """How often each composite node is used, counting each node's children once."""
    uses: dict[sp.Basic, int] = {}
    for root in exprs:
        stack = [root]
        while stack:
            e = stack.pop()
            if e.is_Atom:
                continue
            seen = uses.get(e, 0)
            uses[e] = seen + 1
            if not seen:
                stack.extend(e.args)
    return uses


class _Rebuilder:
    """Rewrites nodes bottom-up without re-evaluating them (so no assumption queries):
    repeated nodes become temporaries, small integer powers become products."""

    def __init__(self, uses: dict):
        self.uses = uses
        self.memo: dict[sp.Basic, sp.Basic] = {}
        self.temps: list[tuple[sp.Symbol, sp.Expr]] = []

    def __call__(self, root: sp.Basic) -> sp.Basic:
        stack = [(root, False)]
        while stack:
            e, ready = stack.pop()
            if e in self.memo:
                continue
            if e.is_Atom:
                self.memo[e] = e
                continue
            if not ready:
                stack.append((e, True))
                stack.extend((a, False) for a in reversed(e.args) if a not in self.memo)
                continue
            new = self._node(e, [self.memo[a] for a in e.args])
            if self.uses.get(e, 0) > 1 and isinstance(e, sp.Expr) and not _is_cheap(e):
                sym = sp.Symbol(f"_t{len(self.temps)}", real=True)
                self.temps.append((sym, new))
                new = sym
            self.memo[e] = new
        return self.memo[root]

    @staticmethod
    def _node(e: sp.Basic, args: list) -> sp.Basic:
        if e.is_Pow and args[1].is_Integer and 2 <= args[1] <= 4:
            return sp.Mul(*([args[0]] * int(args[1])), evaluate=False)
        if e.is_Add or e.is_Mul or e.is_Pow:
            return e.func(*args, evaluate=False)
        return e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e


def lower(spec: FunctionSpec) -> LoweredFunction:
    """CSE over the output entries and the definitions they reach, together.

    Definitions come in dependency order and stay named assignments; a node used more
    than once anywhere becomes a temporary _t<k>, emitted just before its first use.
    """
    entries = list(spec.output.entries)
    defs = needed_locals(spec, entries, spec.definitions)
    rebuild = _Rebuilder(_count_uses([e for _, e in defs] + entries))
    body: list[tuple[sp.Symbol, sp.Expr]] = []
    emitted = 0
    for sym, e in defs:
        new = rebuild(e)
        body.extend(rebuild.temps[emitted:])
        emitted = len(rebuild.temps)
        body.append((sym, new))
    outputs = [rebuild(e) for e in entries]
    body.extend(rebuild.temps[emitted:])
    local_defs = needed_locals(spec, [e for _, e in body] + outputs)
    ops = count_ops([e for _, e in local_defs] + [e for _, e in body] + outputs)
    return LoweredFunction(spec, local_defs, tuple(body), tuple(outputs), ops)
