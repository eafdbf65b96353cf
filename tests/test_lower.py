"""eomgen.codegen.lower: the operation count's convention, counted by hand, and the grouping of
shared numeric coefficients, which must keep every value."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from eomgen.codegen import Argument, FunctionSpec, Output
from eomgen.codegen.lower import count_ops, lower

x, y, z, w = sp.symbols("x y z w", real=True)


@pytest.mark.parametrize("expr, adds, muls, divs, funcs", [
    (x - y, 1, 0, 0, 0),                    # a subtraction
    (-x - y, 2, 0, 0, 0),                   # a negation and a subtraction
    (z - x * y, 1, 1, 0, 0),                # the -1 is absorbed by the subtraction
    (-x * y, 1, 1, 0, 0),                   # alone it is a negation
    (-2 * x, 0, 1, 0, 0),                   # -2 is a constant, not a negation
    (x * y * z, 0, 2, 0, 0),
    (2 * x - 3 * y, 1, 2, 0, 0),
    (x / y, 0, 0, 1, 0),                    # one division, no multiplication
    (x * y / (z * w), 0, 2, 1, 0),          # x*y, z*w and one division
    (sp.sin(x) * 2 + 1, 1, 1, 0, 1),
])
def test_count_by_hand(expr, adds, muls, divs, funcs):
    c = count_ops([expr])
    assert (c.adds, c.muls, c.divs, c.functions) == (adds, muls, divs, funcs)


def _lowered(expr):
    args = (Argument("v", (x, y, z, w), "inputs"),)
    return lower(FunctionSpec("f", "", args, Output.from_matrix(expr, ()), (), ()))


def test_shared_coefficients_are_grouped_and_values_kept():
    expr = sp.Float("0.4318") * x * y - sp.Float("0.4318") * z + sp.Float("0.15") * w + x
    f = _lowered(expr)
    # 0.4318*(x*y - z) + 0.15*w + x: 3 adds and 3 muls instead of 3 adds and 4 muls
    assert (f.ops.adds, f.ops.muls) == (3, 3)
    rng = np.random.default_rng(81)
    for _ in range(5):
        v = dict(zip((x, y, z, w), rng.normal(size=4)))
        got = float(f.entries[0].xreplace(v).doit())
        assert got == pytest.approx(float(expr.xreplace(v)), rel=1e-15)


def _value(f, v):
    """The lowered function evaluated in plain float arithmetic, statement by statement."""
    env = {k: sp.Float(float(a), 30) for k, a in v.items()}
    for s, e in f.locals + f.temporaries:
        env[s] = sp.Float(float(sp.sympify(e).xreplace(env).doit()), 30)
    return [float(sp.sympify(e).xreplace(env).doit()) for e in f.entries]


def _lowered_many(exprs):
    args = (Argument("v", (x, y, z, w), "inputs"),)
    out = Output.from_matrix(sp.Matrix(exprs), (len(exprs),))
    return lower(FunctionSpec("f", "", args, out, (), ()))


def test_shared_arguments_of_sums_and_products():
    """The second pass (codegen.common_args): sums sharing two terms and products sharing
    two factors name them once; a sum of negated terms shares with the sum itself; the
    values stay those of the expressions."""
    cases = [
        ([x * y + z + w, x * y + z - w], 1 + 1 + 1 + 1),        # x*y + z shared: 4, not 5
        ([x * y * z, x * y * w], 3),                             # x*y shared
        ([-x * y - z * w, x * y + z * w + x], 1 + 1 + 1 + 1 + 1),  # -(t) and t + x
        ([x ** 2 * y, x ** 3 * z], 4),                           # x*x shared with x*x*x
    ]
    rng = np.random.default_rng(82)
    for exprs, total in cases:
        f = _lowered_many(exprs)
        assert f.ops.total == total, (exprs, f.temporaries, f.entries)
        for _ in range(3):
            v = dict(zip((x, y, z, w), rng.normal(size=4)))
            want = [float(e.xreplace(v)) for e in exprs]
            assert _value(f, v) == pytest.approx(want, rel=1e-14)


def test_second_pass_keeps_values_on_random_programs():
    """Random sums of products over a few symbols, many sharing terms: every output is
    its expression's value, and the pass never costs operations (against the first
    pass alone, ROUNDS = 0)."""
    import eomgen.codegen.lower as lower_module
    rng = np.random.default_rng(83)
    atoms = [x, y, z, w, sp.sin(x), sp.cos(y)]
    for _ in range(20):
        exprs = []
        for _ in range(6):
            terms = [sp.Mul(*[atoms[k] for k in rng.choice(6, size=rng.integers(1, 4), replace=False)])
                     * int(rng.choice([-2, -1, 1, 3])) for _ in range(rng.integers(2, 6))]
            exprs.append(sp.Add(*terms))
        f = _lowered_many(exprs)
        v = dict(zip((x, y, z, w), rng.normal(size=4)))
        want = [float(e.xreplace(v)) for e in exprs]
        assert _value(f, v) == pytest.approx(want, rel=1e-12, abs=1e-12)
        saved = lower_module.ROUNDS
        try:
            lower_module.ROUNDS = 0
            assert f.ops.total <= _lowered_many(exprs).ops.total
        finally:
            lower_module.ROUNDS = saved


def test_inlining_is_kept_only_when_it_is_not_longer():
    """t1 = -0.5 a, t2 = -0.3 b, t3 = t1 + t2 read twice: writing t1 and t2 into t3 gives
    -0.5 a - 0.3 b, a negation more, so the program stays as it was."""
    import eomgen.codegen.lower as lower_module
    a, b, c, d = sp.symbols("a b c d", real=True)
    t1, t2, t3 = sp.symbols("_t1 _t2 _t3", real=True)
    body = [(t1, -sp.Float("0.5") * a), (t2, -sp.Float("0.3") * b), (t3, t1 + t2)]
    outputs = [t3 * c, t3 * d]
    total = count_ops([e for _, e in body] + outputs).total
    assert lower_module._inline(body, outputs, 4, total) == (body, outputs, total)
