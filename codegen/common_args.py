"""Common arguments of sums and products: the second pass of lowering.

After codegen.lower's pass every repeated node is a temporary, but two sums that share
some of their terms (a + b + c and a + b + d) or two products that share some factors
(x y z and x y w) are different nodes. This pass, a greedy one like the `opt_cse` step of
SymPy's `cse`, takes each sum (then each product) in program order, finds the later one
that shares the most of its arguments, and names the shared ones a new temporary
(t = a + b), which every sum holding all of them then uses: k shared arguments save k - 1
operations at each use after the first. Nodes are handled as mutable lists, never
re-evaluated by SymPy, so the first pass's coefficient grouping stays as it was.

Only atoms can be shared (every composite argument is already unique: a repeated one is a
temporary), and of those in a product only symbols (numeric coefficients and reciprocals
are the printer's). A sum whose shared terms are all negated would need one negation more
and is left alone. Deterministic: every choice follows program order.
"""

from __future__ import annotations

import sympy as sp


class _Node:
    """A composite expression with its arguments as a list: atoms, cheap SymPy terms
    (-x, 2*x) or _Nodes; `stmt` is the statement it belongs to."""

    __slots__ = ("expr", "op", "args", "stmt")

    def __init__(self, expr: sp.Basic, args: list, stmt: int):
        self.expr, self.op, self.args, self.stmt = expr, expr.func, args, stmt


def _convert(e: sp.Basic, stmt: int, nodes: list[_Node], alias: dict):
    """`e` as a _Node tree (atoms and cheap terms stay SymPy), nodes collected; a sum of
    negated terms becomes -(their sum) (the same operations), so that it can share
    terms with the sum itself (as SymPy's cse does)."""
    if e.is_Atom:
        return alias.get(e, e)
    if _cheap(e):
        return e.func(e.args[0], alias.get(e.args[1], e.args[1]), evaluate=False)
    if e.is_Add and all(_negated(a) for a in e.args):
        e = sp.Mul(sp.S.NegativeOne, sp.Add(*map(_negate, e.args), evaluate=False),
                   evaluate=False)
    node = _Node(e, [_convert(a, stmt, nodes, alias) for a in e.args], stmt)
    nodes.append(node)
    return node


def _negate(e: sp.Basic) -> sp.Basic:
    """-e for a term with a negative numeric coefficient (`_negated`)."""
    c, rest = -e.args[0], e.args[1:]
    if c != 1:
        return sp.Mul(c, *rest, evaluate=False)
    return rest[0] if len(rest) == 1 else sp.Mul(*rest, evaluate=False)


def _cheap(e: sp.Basic) -> bool:
    return e.is_Mul and len(e.args) == 2 and e.args[0].is_Number and e.args[1].is_Atom


def _rebuild(x) -> sp.Basic:
    if not isinstance(x, _Node):
        return x
    args = [_rebuild(a) for a in x.args]
    if x.op in (sp.Add, sp.Mul):
        if len(args) == 1:
            return args[0]
        return x.op(*args, evaluate=False)
    if all(a is b for a, b in zip(args, x.expr.args)):
        return x.expr
    return x.op(*args, evaluate=False) if x.op is sp.Pow else x.op(*args)


def _shareable(op, a) -> bool:
    if op is sp.Add:
        return not isinstance(a, _Node)
    return isinstance(a, sp.Symbol)


def _negated(a) -> bool:
    return isinstance(a, sp.Basic) and a.is_Mul and a.args[0].is_Number and a.args[0] < 0


def _share(op, nodes: list[_Node], fresh, defs: list) -> None:
    """Greedy matching of the `op` nodes' shareable arguments (module docstring); new
    temporaries go to `defs` as (symbol, _Node) in creation order."""
    cands = [nd for nd in nodes if nd.op is op]
    posting: dict = {}
    for k, nd in enumerate(cands):
        for a in dict.fromkeys(a for a in nd.args if _shareable(op, a)):
            posting.setdefault(a, []).append(k)
    for i, nd in enumerate(cands):
        while True:
            own = [a for a in dict.fromkeys(nd.args) if _shareable(op, a)]
            if len(own) < 2:
                break
            counts: dict[int, int] = {}
            for a in own:
                for j in posting.get(a, ()):
                    if j > i:
                        counts[j] = counts.get(j, 0) + 1
            best = None
            for j, c in sorted(counts.items(), key=lambda jc: (-jc[1], jc[0])):
                if c < 2 or (best is not None and c <= len(best[1])):
                    break
                other = set(cands[j].args)
                common = [a for a in own if a in other]
                if op is sp.Add and all(_negated(a) for a in common):
                    continue
                if len(common) >= 2 and (best is None or len(common) > len(best[1])):
                    best = (j, common)
            if best is None:
                break
            j, common = best
            shared = set(common)
            users = [i] + [k for k in sorted(set.intersection(*(set(posting[a]) for a in common)))
                           if k > i and shared <= set(cands[k].args)]
            t = fresh()
            body = _Node(op(*common, evaluate=False), list(common), min(cands[k].stmt for k in users))
            defs.append((t, body))
            for k in users:
                u = cands[k]
                u.args = [a for a in u.args if a not in shared] + [t]
                posting.setdefault(t, []).append(k)
            nd = cands[i]


def share_common_arguments(body: list[tuple[sp.Symbol, sp.Basic]], outputs: list[sp.Basic],
                           first: int):
    """The pass over `body` (the temporaries' definitions, in order) and `outputs`:
    (new temporaries as (symbol, expression, index of the statement they precede), the
    statements' expressions rewritten, the outputs last). A symbol defined as another
    symbol is read as that one (aliases would hide shared terms). New symbols are
    _t{first}, _t{first + 1}, ..."""
    alias: dict = {}
    for sym, e in body:
        if isinstance(e, sp.Symbol):
            alias[sym] = alias.get(e, e)
    nodes: list[_Node] = []
    statements = [e for _, e in body] + list(outputs)
    trees = [_convert(e, k, nodes, alias) for k, e in enumerate(statements)]
    count = [first]

    def fresh():
        sym = sp.Symbol(f"_t{count[0]}", real=True)
        count[0] += 1
        return sym

    defs: list = []
    _share(sp.Add, nodes, fresh, defs)
    _share(sp.Mul, nodes, fresh, defs)
    new = [(sym, _rebuild(body), body.stmt) for sym, body in defs]
    return new, [_rebuild(t) for t in trees]
