"""Lowering: one common-subexpression elimination per function, over all its outputs.

A LoweredFunction is straight-line code: the locals it needs (e.g. s1 = sin(q1)), then its
definitions and temporaries _t0, _t1, ... in dependency order, then the output entries.
Nodes are rebuilt without re-evaluation (SymPy's own `cse` re-evaluates every node it
rebuilds, which dominated the run time); integer powers 2..4 become products. A second
pass (eomgen.codegen.common_args) then shares the common arguments of sums and products that
are different nodes, in up to ROUNDS rounds, each kept only if shorter. The operation
count is stored with the function, and eomgen.codegen.schedule's order of the statements, in
which few values are live at once (for the single-state C functions).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .common_args import inline_single_use, rebuild, share_common_arguments
from .ir import (CompositeSpec, Contract, Factor, FunctionSpec, Let, ModuleSpec, Solve,
                 SolveSpec, needed_locals, value_shapes)
from .schedule import schedule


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
    """A function after CSE: its locals, temporaries, output entries (every output's,
    concatenated, in CSE's order), OpCount, and eomgen.codegen.schedule's order of them
    (`steps`)."""
    spec: FunctionSpec
    locals: tuple[tuple[sp.Symbol, sp.Expr], ...]
    temporaries: tuple[tuple[sp.Symbol, sp.Expr], ...]
    entries: tuple[sp.Expr, ...]
    ops: OpCount
    order: tuple[int, ...] = ()
    stores: tuple[int, ...] = ()

    def steps(self) -> list[tuple]:
        """The temporaries and the output entries in eomgen.codegen.schedule's order (`order`:
        positions in `temporaries`; `stores`: per entry, the statements before it):
        ("let", symbol, expression) and ("out", output number, entry number,
        expression), each entry after the last temporary it reads (right after, but for
        ties). Without a schedule, the temporaries in order, then the entries."""
        order = self.order or tuple(range(len(self.temporaries)))
        at: dict[int, list] = {}
        k = 0
        for r, o in enumerate(self.spec.outputs):
            for j in range(len(o.entries)):
                place = self.stores[k] if self.stores else len(order)
                at.setdefault(place, []).append(("out", r, j, self.entries[k]))
                k += 1
        out: list[tuple] = []
        for n, t in enumerate(order):
            out += at.get(n, [])
            s, e = self.temporaries[t]
            out.append(("let", s, e))
        return out + at.get(len(order), [])

    def outputs(self):
        """[(Output, its lowered entries)] in order."""
        out, k = [], 0
        for o in self.spec.outputs:
            out.append((o, self.entries[k:k + len(o.entries)]))
            k += len(o.entries)
        return out


def ops_table(spec: ModuleSpec, lowered: dict[str, LoweredFunction]) -> list[str]:
    """Text lines tabulating each function's operation count (`module_ops`), for file
    headers."""
    counts = module_ops(spec, lowered)
    width = max([18] + [len(name) for name in counts])
    lines = ["Operations after common-subexpression elimination:",
             f"  {'function':<{width}} {'adds':>6} {'muls':>6} {'divs':>5} {'funcs':>5} {'total':>6}"]
    for name, o in counts.items():
        lines.append(f"  {name:<{width}} {o.adds:>6} {o.muls:>6} {o.divs:>5} {o.functions:>5} "
                     f"{o.total:>6}")
    solved = [f.name for f in spec.functions if not isinstance(f, FunctionSpec)]
    contracts = any(isinstance(step, Contract) for f in spec.functions
                    if isinstance(f, CompositeSpec) for step in f.steps)
    if solved:
        lines.append(f"  ({', '.join(solved)}: the functions called, then the LDL^T")
        lines.append("   factorisation, the substitutions and the contractions)" if contracts
                     else "   factorisation and the substitutions)")
    return lines


def module_ops(spec: ModuleSpec, lowered: dict[str, LoweredFunction]) -> dict[str, OpCount]:
    """{function name: OpCount} in module order: a FunctionSpec's from its lowering; a
    SolveSpec's or CompositeSpec's is the functions it calls plus its own arithmetic
    (factorisation, substitutions, right-hand sides, as the emitted code performs it)."""
    functions = {f.name: f for f in spec.functions}
    memo: dict[str, OpCount] = {}

    def count(name: str) -> OpCount:
        if name in memo:
            return memo[name]
        f = functions[name]
        if isinstance(f, FunctionSpec):
            memo[name] = lowered[name].ops
            return memo[name]
        total = OpCount()
        if isinstance(f, SolveSpec):
            n = f.shape[0]
            calls = list(f.calls)
            own = _plus(_factor_ops(n), _solve_ops(n, 1), OpCount(adds=n * (len(f.rhs) - 1)))
        else:
            shapes = value_shapes(f, functions)
            calls = [step.call for step in f.steps if isinstance(step, Let)]
            own = OpCount()
            for step in f.steps:
                if isinstance(step, Factor):
                    own = _plus(own, _factor_ops(shapes[step.matrix][0]))
                elif isinstance(step, Solve):
                    shape = shapes[step.name]
                    cols = shape[1] if len(shape) == 2 else 1
                    size = shape[0] * cols
                    extra = size * (len(step.rhs) - 1) + size * (step.rhs[0][0] < 0)
                    own = _plus(own, _solve_ops(shape[0], cols), OpCount(adds=extra))
                elif isinstance(step, Contract):
                    rows, inner, cols = shapes[step.tensor]
                    own = _plus(own, OpCount(adds=rows * cols * (inner - 1),
                                             muls=rows * cols * inner))
        for c in calls:
            total = _plus(total, count(c.function))
        memo[name] = _plus(total, own)
        return memo[name]

    return {f.name: count(f.name) for f in spec.functions}


def _plus(*counts: OpCount) -> OpCount:
    return OpCount(sum(c.adds for c in counts), sum(c.muls for c in counts),
                   sum(c.divs for c in counts), sum(c.functions for c in counts))


def _factor_ops(n: int) -> OpCount:
    """LDL^T of the lower triangle without pivoting, reciprocal pivots: n divisions; per
    pivot k and row i > k one multiplier and i - k multiply-subtracts."""
    rows = sum(n - k - 1 for k in range(n))
    updates = sum(i - k for k in range(n) for i in range(k + 1, n))
    return OpCount(adds=updates, muls=rows + updates, divs=n)


def _solve_ops(n: int, cols: int) -> OpCount:
    """Forward and back substitution of `cols` right-hand sides: n(n - 1) multiply-
    subtracts and n multiplications by the reciprocal pivots per column."""
    return OpCount(adds=cols * n * (n - 1), muls=cols * (n * (n - 1) + n))


def count_ops(exprs) -> OpCount:
    """Arithmetic operations in the (already CSE'd) trees `exprs`, as the emitted code
    performs them (and as SymPy's `count_ops` counts): an n-ary sum is n-1 adds or
    subtractions; an n-ary product n-1 muls, its reciprocal factors making one division
    (a b / (c d): 2 muls, 1 division); a factor -1 is no multiplication: a sum absorbs
    it as a subtraction, elsewhere (or when every term of a sum is negative) it is one
    negation, counted with the adds; sin, cos, sqrt, other powers and branches are
    functions."""
    adds = muls = divs = funcs = 0
    stack = [(e, False) for e in exprs]
    while stack:
        e, term = stack.pop()
        if e.is_Atom:
            continue
        if e.is_Add:
            adds += len(e.args) - 1 + all(_negative(a) for a in e.args)
            stack.extend((a, True) for a in e.args)
            continue
        if e.is_Mul:
            args = e.args
            if args[0] == -1:
                args = args[1:]
                adds += not term
            # reciprocal factors print as one denominator: a*b/(c*d) is 2 muls, 1 div
            rf = sum(1 for a in args if a.is_Pow and a.args[1] == -1)
            nf = len(args) - rf
            if rf:
                divs += 1
                muls += max(nf - 1, 0) + rf - 1
            else:
                muls += nf - 1
            stack.extend((a.args[0] if a.is_Pow and a.args[1] == -1 else a, False)
                         for a in args)
            continue
        if e.is_Pow and e.args[1] == -1:
            divs += 1
        elif isinstance(e, sp.Expr):
            funcs += 1
        stack.extend((a, False) for a in e.args)
    return OpCount(adds, muls, divs, funcs)


def _negative(e: sp.Basic) -> bool:
    """A term printed with a leading minus: a negative number or coefficient."""
    if e.is_Number:
        return bool(e < 0)
    return e.is_Mul and e.args[0].is_Number and bool(e.args[0] < 0)


def _is_cheap(e: sp.Basic) -> bool:
    """Not worth a temporary: an atom, or a negated atom (-x, free in a sum)."""
    return e.is_Atom or (e.is_Mul and len(e.args) == 2 and e.args[0] == -1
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
        if e.is_Add or e.is_Mul or e.is_Pow or any(a is not b for a, b in zip(args, e.args)):
            return rebuild(e.func, args)
        return e


def lower(spec: FunctionSpec) -> LoweredFunction:
    """CSE over the output entries and the definitions they reach, together.

    Definitions come in dependency order and stay named assignments; a node used more
    than once anywhere becomes a temporary _t<k>, emitted just before its first use.
    """
    entries = list(spec.entries)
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
    first = len(rebuild.temps)
    total = count_ops([e for _, e in body] + outputs).total
    for _ in range(ROUNDS):
        body, outputs, first, total, changed = _common_arguments(body, outputs, first, total)
        body, outputs, total = _inline(body, outputs, first, total)
        if not changed:
            break
    body = _used(body, outputs)
    order, stores = schedule(body, outputs)
    local_defs = needed_locals(spec, [e for _, e in body] + outputs)
    ops = count_ops([e for _, e in local_defs] + [e for _, e in body] + outputs)
    return LoweredFunction(spec, local_defs, tuple(body), tuple(outputs), ops, order, stores)


def _placed(new: list, end: int) -> dict[int, list]:
    """{statement index: the new temporaries to emit just before it, in an order where
    each follows those it reads}. A temporary goes before its first reader; one that
    another reads goes no later than that one (a product named inside a shared sum
    after the sum was)."""
    slot = {sym: min(k, end) for sym, _, k in new}
    reads = {sym: [d for d in e.free_symbols if d in slot] for sym, e, _ in new}
    changed = True
    while changed:
        changed = False
        for sym, _, _ in new:
            for d in reads[sym]:
                if slot[d] > slot[sym]:
                    slot[d], changed = slot[sym], True
    before: dict[int, list] = {}
    done: set = set()
    pending = [(sym, e) for sym, e, _ in new]
    while pending:                                # stable topological order
        rest = []
        for sym, e in pending:
            if all(d in done for d in reads[sym]):
                before.setdefault(slot[sym], []).append((sym, e))
                done.add(sym)
            else:
                rest.append((sym, e))
        if len(rest) == len(pending):
            raise AssertionError("eomgen.codegen.common_args: temporaries read each other")
        pending = rest
    return before


def _inline(body: list, outputs: list, count: int, total: int) -> tuple[list, list, int]:
    """Temporaries _t0 .. _t{count - 1} read once, written into their reader
    (eomgen.codegen.common_args.inline_single_use), if that is not longer than the program's
    `total` operations: (body, outputs, their operations). (It can be longer: t1 = -0.5 a,
    t2 = -0.3 b, t1 + t2 is three operations, -0.5 a - 0.3 b four, a negation more.)"""
    temps = {s for s, _ in body if s.name.startswith("_t") and s.name[2:].isdigit()
             and int(s.name[2:]) < count}
    new_body, new_outputs = inline_single_use(body, outputs, temps)
    if new_body is body:
        return body, outputs, total
    ops = count_ops([e for _, e in new_body] + new_outputs).total
    if ops > total:
        return body, outputs, total
    return new_body, new_outputs, ops


def _used(body: list, outputs: list) -> list:
    """`body` without the statements nothing reads (aliases the second pass read
    through)."""
    need = set().union(*(sp.sympify(e).free_symbols for e in outputs)) if outputs else set()
    kept = []
    for sym, e in reversed(body):
        if sym in need:
            kept.append((sym, e))
            need |= e.free_symbols
    return kept[::-1]


# Rounds of the second pass: a product shared in one round can make two sums equal in the
# next (c1 s2 named, then -c1 s2 - c2 s1 and t + c2 s1 share it).
ROUNDS = 3


def _common_arguments(body: list, outputs: list, first: int, total: int):
    """One round of the second pass (eomgen.codegen.common_args), each new temporary placed just
    before the first statement that uses it: (body, outputs, the next temporary's number,
    the operations, whether it changed anything); the program as it was, of `total`
    operations, if that is not shorter."""
    new, rewritten = share_common_arguments(body, outputs, first)
    if not new:
        return body, outputs, first, total, False
    before = _placed(new, len(body))
    out = []
    for k, (sym, _) in enumerate(body):
        out += before.get(k, [])
        out.append((sym, rewritten[k]))
    out += before.get(len(body), [])
    outputs2 = rewritten[len(body):]
    ops = count_ops([e for _, e in out] + outputs2).total
    if ops >= total:
        return body, outputs, first, total, False
    return out, outputs2, first + len(new), ops, True


def lower_module(spec: ModuleSpec) -> dict[str, LoweredFunction]:
    """{function name: LoweredFunction} of every FunctionSpec of `spec`."""
    return {f.name: lower(f) for f in spec.functions if isinstance(f, FunctionSpec)}
