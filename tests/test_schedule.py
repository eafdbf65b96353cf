"""eomgen.codegen.schedule: the order of the single-state C functions' statements. It must keep
every statement after the values it reads and every output store after its value, hold
fewer values live at once than CSE's order, and the C written in it must compute the
same numbers, also when an output is an argument's memory (tests/test_split.py). (That
it is the same whatever the hash seed: tests/test_derivatives.py and tests/test_golden.py
generate under two.)"""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import sympy as sp

from eomgen.codegen.ir import Argument, FunctionSpec, ModuleSpec, Output
from eomgen.codegen.lower import lower, lower_module
from eomgen.codegen.schedule import schedule
from eomgen import derive_model, load_robot
from eomgen.derive.export import module_spec

emit_c = importlib.import_module("eomgen.codegen.emit_c")   # (codegen.emit_c is also a function)


def _random_program(rng, statements=60, inputs=4, outputs=8):
    """(body, outputs): a straight-line program of sums and products of earlier values,
    some read many times, some never."""
    xs = list(sp.symbols(f"x0:{inputs}", real=True))
    names, body = [], []
    for k in range(statements):
        pool = xs + names
        a, b, c = (pool[int(i)] for i in rng.integers(0, len(pool), 3))
        e = a * b + c if rng.random() < 0.5 else a + b * c
        s = sp.Symbol(f"_t{k}")
        body.append((s, e))
        names.append(s)
    outs = [names[int(i)] + names[int(j)] for i, j in rng.integers(0, len(names), (outputs, 2))]
    return body, outs


def _check_order(body, outs, order, stores):
    index = {s: k for k, (s, _) in enumerate(body)}
    assert sorted(order) == list(range(len(body)))
    place = {t: n for n, t in enumerate(order)}
    for t, (_, e) in enumerate(body):
        for x in e.free_symbols:
            if x in index:
                assert place[index[x]] < place[t], (body[t], x)
    for k, e in enumerate(outs):
        for x in e.free_symbols:
            if x in index:
                assert place[index[x]] < stores[k], (e, x)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_every_statement_after_what_it_reads(seed):
    body, outs = _random_program(np.random.default_rng(seed))
    order, stores = schedule(body, outs)
    _check_order(body, outs, order, stores)
    assert schedule(list(body), list(outs)) == (order, stores)      # a function of its input


def test_an_output_of_arguments_alone_and_a_constant():
    x0, x1 = sp.symbols("x0 x1")
    t = sp.Symbol("_t0")
    body = [(t, x0 * x1)]
    order, stores = schedule(body, [x0 + x1, sp.Integer(0), t + 1])
    assert order == (0,)
    assert stores[2] == 1                                  # after _t0
    assert stores[0] == 0 and stores[1] == 0               # nothing to wait for


def _peak_live(lf, order, stores):
    """The largest number of temporaries computed and still to be read, over the order;
    counted here, not by codegen.schedule."""
    index = {s: k for k, (s, _) in enumerate(lf.temporaries)}
    place = {t: n for n, t in enumerate(order)}
    last = {}
    for t, (_, e) in enumerate(lf.temporaries):
        for x in e.free_symbols:
            if x in index:
                last[index[x]] = max(last.get(index[x], -1), place[t])
    for k, e in enumerate(lf.entries):
        for x in sp.sympify(e).free_symbols:
            if x in index:
                last[index[x]] = max(last.get(index[x], -1), stores[k] - 1)
    live = [0] * (len(order) + 1)
    for t, end in last.items():
        for n in range(place[t], end + 1):
            live[n] += 1
    return max(live)


def test_fewer_values_live_than_in_cse_order():
    """The Puma 560's inverse_dynamics_derivatives and dynamics: CSE's order holds 173 and
    48 values at its peak, the schedule 109 and 31."""
    model = derive_model(load_robot("puma560"), derivatives=True)
    spec = {f.name: f for f in module_spec(model).functions}
    for name in ("inverse_dynamics_derivatives", "dynamics"):
        lf = lower(spec[name])
        _check_order(list(lf.temporaries), list(lf.entries), lf.order, lf.stores)
        n = len(lf.temporaries)
        cse = _peak_live(lf, tuple(range(n)), (n,) * len(lf.entries))
        ours = _peak_live(lf, lf.order, lf.stores)
        assert ours <= 0.75 * cse, (name, ours, cse)


def test_c_stores_each_output_when_known():
    """out[0] = x0 x1 needs one product: it is written before the long sum of out[1]."""
    xs = sp.symbols("x0:4", real=True)
    x0, x1, x2, x3 = xs
    long = (x2 + x3) * (x2 - x3) * x0 + (x2 * x3 + x0) * (x2 * x3 - x1)
    f = FunctionSpec("f", "test", (Argument("x", xs),),
                     Output.from_matrix(sp.Matrix([long, x0 * x1]), (2,)))
    spec = ModuleSpec("order", ("test",), (), (f,))
    text = emit_c.emit_c(spec, lower_module(spec))["order.c"]
    body = text[text.index("void order_f(const double *x, double *out)"):]
    assert body.index("out[1] = ") < body.index("out[0] = ")
