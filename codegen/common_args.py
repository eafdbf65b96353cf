"""Common arguments of sums and products: the second pass of lowering.

After eomgen.codegen.lower's first pass every repeated node is a temporary, but two sums that
share some of their terms (a + b + c and a + b + d) or two products that share some
factors (x y z and x y w) are different nodes. This pass, a greedy one like the
`opt_cse` step of SymPy's `cse`, takes each sum (then each product) in program order,
weighs the later ones that share the most of its arguments (TRIES of them) by the
operations naming the shared ones would save, (k - 1)(users - 1) for k arguments, and
names the best a new temporary (t = a + b), which every node holding all of them then
reads. Nodes are handled as mutable lists, never re-evaluated by SymPy (whose Mul would
distribute 0.5 (a + b) again); rewritten sums regroup their coefficients
(`group_coefficients`).

Shared are atoms and number-times-atom terms (2 x) in sums (every other composite
argument is unique: a repeated one is already a temporary), symbols and coefficients
other than +-1 in products. A sum of negated terms is read as -(their sum), the same
operations, so that it can share terms with the sum itself; a shared set of only negated
terms is left alone. A symbol defined as another is read as that one (aliases hide shared
terms). `inline_single_use` then writes each temporary read once into its reader, where a
negation folds into a subtraction. Deterministic: every choice follows program order.
"""

from __future__ import annotations

import sympy as sp


def rebuild(func, args: list) -> sp.Basic:
    """func(*args) as the lowering writes a node whose arguments it rewrote: a sum through
    group_coefficients, a product or power unevaluated (no reordering, no assumption
    queries), anything else (sin, cos, Piecewise, ...) evaluated. The one rule of every
    rewrite in eomgen.codegen.lower and here."""
    if func is sp.Add:
        return group_coefficients(args)
    if func is sp.Mul or func is sp.Pow:
        return func(*args, evaluate=False)
    return func(*args)


def group_coefficients(terms: list) -> sp.Expr:
    """A sum with the terms that share a numeric coefficient (up to sign, other than 1)
    grouped: 0.43*a - 0.43*b + c becomes 0.43*(a - b) + c, one multiplication fewer (and
    -0.43*a - 0.43*b becomes -0.43*(a + b)). The first pass (eomgen.codegen.lower) and the second
    use it."""
    groups: dict[sp.Number, list] = {}
    for t in terms:
        if t.is_Mul and t.args[0].is_Number and abs(t.args[0]) != 1:
            groups.setdefault(abs(t.args[0]), []).append(t)
    if all(len(g) < 2 for g in groups.values()):
        return sp.Add(*terms, evaluate=False)
    out, done = [], set()
    for t in terms:
        g = groups.get(abs(t.args[0])) if t.is_Mul and t.args[0].is_Number else None
        if g is None or len(g) < 2:
            out.append(t)
            continue
        if id(g) in done:
            continue
        done.add(id(g))
        c = abs(t.args[0])
        if all(u.args[0] < 0 for u in g):      # -0.5 a - 0.5 b: -0.5 (a + b), no negation
            c = -c
        inner = []
        for u in g:
            rest = u.args[1:]
            core = rest[0] if len(rest) == 1 else sp.Mul(*rest, evaluate=False)
            inner.append(core if (u.args[0] > 0) == (c > 0) else sp.Mul(-1, core, evaluate=False))
        out.append(sp.Mul(c, sp.Add(*inner, evaluate=False), evaluate=False))
    return out[0] if len(out) == 1 else sp.Add(*out, evaluate=False)


class _Node:
    """A composite expression with its arguments as a list: atoms, negated atoms (-x, as
    SymPy) or _Nodes; `stmt` is the statement it belongs to. A number times an atom (2 x)
    has a `key` by which sums match it; `dead` once a sum gave it away; `touched` when
    its arguments are no longer the expression's own (then it is rebuilt)."""

    __slots__ = ("expr", "op", "args", "stmt", "key", "dead", "touched", "keys")

    def __init__(self, expr: sp.Basic, args: list, stmt: int, key=None, touched=False):
        self.expr, self.op, self.args, self.stmt = expr, expr.func, args, stmt
        self.key, self.dead, self.touched = key, False, touched
        self.keys: dict | None = None


def _number(n: sp.Number):
    """A hashable stand-in for a SymPy number (hashing Floats is slow)."""
    return ("f", n._mpf_) if n.is_Float else ("q", n.p, n.q)


def _convert(e: sp.Basic, stmt: int, nodes: list[_Node], alias: dict):
    """`e` as a _Node tree, nodes collected; a sum of negated terms becomes -(their sum)
    (the same operations), so that it can share terms with the sum itself (as SymPy's
    cse does)."""
    if e.is_Atom:
        return alias.get(e, e)
    if _cheap(e):
        c, atom = e.args[0], alias.get(e.args[1], e.args[1])
        if c == -1:
            return e if atom is e.args[1] else sp.Mul(c, atom, evaluate=False)
        node = _Node(e, [c, atom], stmt, (_number(c), atom), atom is not e.args[1])
        nodes.append(node)
        return node
    touched = False
    if e.is_Add and all(_negated(a) for a in e.args):
        e = sp.Mul(sp.S.NegativeOne, sp.Add(*map(_negate, e.args), evaluate=False),
                   evaluate=False)
        touched = True
    args = [_convert(a, stmt, nodes, alias) for a in e.args]
    if touched:                        # the new sum: its coefficients may group now
        args[1].touched = True
    touched = touched or any(a is not b if not isinstance(a, _Node) else a.touched
                             for a, b in zip(args, e.args))
    node = _Node(e, args, stmt, touched=touched)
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
    if not x.touched and all(a is b for a, b in zip(args, x.expr.args)):
        return x.expr
    if x.op in (sp.Add, sp.Mul):
        return args[0] if len(args) == 1 else rebuild(x.op, args)
    if all(a is b for a, b in zip(args, x.expr.args)):
        return x.expr
    return rebuild(x.op, args)


def _key(op, a):
    """What `a`, an argument of an `op` node, is matched by; None: not shareable. A sum
    shares atoms and terms a number times an atom (unchanged); a product shares symbols
    and coefficients (0.5 c2 c3 reads t = 0.5 c3) other than -1 (free in a sum) and 1."""
    if op is sp.Add:
        if not isinstance(a, _Node):
            return a
        if a.key is not None and not a.dead and len(a.args) == 2 and a.args[1] is a.key[1]:
            return a.key
        return None
    if isinstance(a, sp.Symbol):
        return a
    if isinstance(a, sp.Number) and a != 1 and a != -1:
        return _number(a)
    return None


def _negated(a) -> bool:
    if isinstance(a, _Node):
        return a.key is not None and a.args[0] < 0
    return isinstance(a, sp.Basic) and a.is_Mul and a.args[0].is_Number and a.args[0] < 0


def _arg_keys(op, nd: _Node) -> list:
    """The key of each argument of `nd` (None: not shareable), with the occurrence of an
    argument that repeats: x x y has (x, 0), (x, 1), (y, 0), so that it shares x x with
    x x z (a square, which the first pass wrote as a product)."""
    seen: dict = {}
    out = []
    for a in nd.args:
        k = _key(op, a)
        if k is not None:
            n = seen.get(k, 0)
            seen[k] = n + 1
            k = (k, n)
        out.append(k)
    return out


def _keys(op, nd: _Node) -> dict:
    """The shareable arguments of `nd` by key (`_arg_keys`), in order; cached until its
    arguments change."""
    if nd.keys is not None:
        return nd.keys
    out = {k: a for k, a in zip(_arg_keys(op, nd), nd.args) if k is not None}
    nd.keys = out
    return out


# How many partners of a node (those sharing the most arguments with it) the greedy
# matching weighs, by the operations each shared set would save.
TRIES = 4


def _share(op, nodes: list[_Node], fresh, defs: list) -> None:
    """Greedy matching of the `op` nodes' shareable arguments (module docstring); new
    temporaries go to `defs` as (symbol, _Node) in creation order."""
    cands = [nd for nd in nodes if nd.op is op and not nd.dead]
    for nd in cands:
        nd.keys = None
    posting: dict = {}
    for k, nd in enumerate(cands):
        for key in _keys(op, nd):
            posting.setdefault(key, []).append(k)
    for i, nd in enumerate(cands):
        while True:
            own = _keys(op, nd)
            if len(own) < 2:
                break
            counts: dict[int, int] = {}
            for key in own:
                for j in posting.get(key, ()):
                    if j > i:
                        counts[j] = counts.get(j, 0) + 1
            best = None          # the shared set that saves the most: (k - 1)(users - 1)
            for j, c in sorted(counts.items(), key=lambda jc: (-jc[1], jc[0]))[:TRIES]:
                if c < 2:
                    break
                other = _keys(op, cands[j])
                common = [key for key in own if key in other]
                if len(common) < 2 or (op is sp.Add and all(_negated(own[key]) for key in common)):
                    continue
                shared = set(common)
                users = [i] + [k for k in sorted(set.intersection(*(set(posting[key]) for key in common)))
                               if k > i and shared <= _keys(op, cands[k]).keys()]
                gain = (len(common) - 1) * (len(users) - 1)
                if best is None or gain > best[0]:
                    best = (gain, common, shared, users)
            if best is None:
                break
            _, common, shared, users = best
            t = fresh()
            parts = [own[key] for key in common]          # user i's objects
            body = _Node(op(*map(_rebuild, parts), evaluate=False), parts,
                         min(cands[k].stmt for k in users), touched=True)
            defs.append((t, body))
            for k in users:
                u, kept = cands[k], []
                for a, key in zip(u.args, _arg_keys(op, u)):
                    if key in shared:
                        if k != i and isinstance(a, _Node):
                            a.dead = True
                    else:
                        kept.append(a)
                u.args, u.touched, u.keys = kept + [t], True, None
                posting.setdefault((t, 0), []).append(k)      # (t is new: one occurrence)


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


def inline_single_use(body: list[tuple[sp.Symbol, sp.Basic]], outputs: list[sp.Basic],
                      temporaries: set) -> tuple[list, list]:
    """`body` and `outputs` with each of `temporaries` that is read exactly once written
    into its reader instead (a negated product then folds into the sum that reads it,
    x - y z for t = -y z, x + t; a sum whose terms all become negative costs a negation
    more, which the caller weighs). Named definitions stay; `body` itself when nothing
    is read once."""
    uses: dict = {}
    for e in [e for _, e in body] + list(outputs):
        stack = [e]
        while stack:
            a = stack.pop()
            if a in temporaries:
                uses[a] = uses.get(a, 0) + 1
            elif not a.is_Atom:
                stack.extend(a.args)
    single = {s: e for s, e in body if s in temporaries and uses.get(s, 0) == 1}
    if not single:
        return body, outputs
    memo: dict = {}

    def sub(e):
        if e in single:
            if e not in memo:
                memo[e] = sub(single[e])
            return memo[e]
        if e.is_Atom:
            return e
        args = [sub(a) for a in e.args]
        return e if all(a is b for a, b in zip(args, e.args)) else rebuild(e.func, args)
    new_body = [(s, sub(e)) for s, e in body if s not in single]
    return new_body, [sub(e) for e in outputs]
