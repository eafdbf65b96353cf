"""The safe expression grammar: values, refusals, and a fuzz test."""

from __future__ import annotations

import time

import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from eomgen.derive.errors import TableError
from eomgen.derive.tables.expr import parse_expression


def sym(name):
    return sp.Symbol(name, real=True)


@pytest.mark.parametrize("text, value", [
    ("pi/2", sp.pi / 2), ("-pi/4", -sp.pi / 4), ("0.5*pi", sp.pi / 2),
    ("2**3", 8), ("-2**2", -4), ("2**-1", sp.Rational(1, 2)), ("(1+2)*3", 9),
    ("sqrt(4)", 2), ("cos(pi)", -1), ("sin(pi/6)", sp.Rational(1, 2)), ("1e-3", sp.Rational(1, 1000)),
    ("160*pi/180", sp.Rational(8, 9) * sp.pi), ("L1*2 + m2", 2 * sym("L1") + sym("m2")),
    (" 1 - - 1 ", 2), ("3/4", sp.Rational(3, 4)),
])
def test_values(text, value):
    assert parse_expression(text, sym) == value


@pytest.mark.parametrize("text, message", [
    ("__import__('os')", "unexpected character"),
    ("().__class__", "unexpected character '.'"),
    ("lambda: 1", "unexpected character ':'"),
    ("9**9**9", "exponent must be a number of magnitude at most 16"),
    ("2**x", "exponent must be a number"),
    ("(" * 40 + "1" + ")" * 40, "nesting deeper than 16"),
    ("1/0", "division by zero"),
    ("", "empty expression"),
    ("1 +", "unexpected end"),
    ("sin 1", "expected '('"),
    ("x" * 201, "longer than 200 characters"),
    ("1 2", "unexpected '2'"),
    ("exp(1)", "unknown function 'exp'"),
])
def test_refusals(text, message):
    start = time.perf_counter()
    with pytest.raises(TableError) as err:
        parse_expression(text, sym)
    assert message in str(err.value)
    assert time.perf_counter() - start < 1.0          # refused fast, not after computing


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.text(alphabet="0123456789.+-*/() piesqrtcoxyL_e", max_size=60))
def test_fuzz_only_our_error(text):
    try:
        parse_expression(text, sym)
    except TableError:
        pass
