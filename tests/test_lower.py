"""codegen.lower: the operation count's convention, counted by hand, and the grouping of
shared numeric coefficients, which must keep every value."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from codegen import Argument, FunctionSpec, Output
from codegen.lower import count_ops, lower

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
