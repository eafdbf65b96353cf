"""A small, safe grammar for the expressions a DH table may hold.

Strings in a table may come from strangers, so they are never handed to `eval`,
`sympify` or `parse_expr`. This module tokenizes and parses them itself:

    expr   := term (('+' | '-') term)*
    term   := unary (('*' | '/') unary)*
    unary  := ('+' | '-') unary | power
    power  := atom ('**' unary)?                 (right-associative, as in Python)
    atom   := NUMBER | NAME | FUNC '(' expr ')' | '(' expr ')'
    FUNC   := sqrt | sin | cos          NAME := pi | a symbol name

Limits keep hostile input cheap, and each is checked before the value it bounds is
built: at most 200 characters, nesting depth 16, an exponent a plain number of magnitude
at most 16 (also after SymPy combines powers: ``(x**16)**16`` and ``(pi**16)**16`` are
refused), every number and every intermediate result finite and within float64's normal
range (no overflow to inf, no underflow to 0 or a subnormal: ``1e400``, ``1e308*10`` and
``1e-320`` are refused), and at most MAX_OPS operations in the result. Values of
constant subexpressions are tracked in float64 beside the exact ones, so no bound needs
SymPy to evaluate anything. Decimal literals are read exactly (``0.5*pi`` is ``pi/2``,
so ``cos`` of it is exactly 0); sin and cos of a rational multiple of pi stay exact
where SymPy knows the value, of any other number they become that float.
"""

from __future__ import annotations

import math
import re
import sys
from typing import Callable

import sympy as sp

from ..errors import TableError

MAX_LENGTH = 200
MAX_DEPTH = 16
MAX_EXPONENT = 16
MAX_OPS = 100
# float64's range: the largest finite value, and the smallest normal one.
LARGEST, SMALLEST = sys.float_info.max, sys.float_info.min
# ASCII digits only (re.ASCII): Python's \d and float() also read other scripts' digits,
# which a reader of the table would not see as the number used
_LITERAL = re.compile(r"(\d*)(?:\.(\d*))?(?:[eE]([+-]?\d+))?\Z", re.ASCII)

_FUNCS: dict[str, Callable[[sp.Expr], sp.Expr]] = {
    "sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos,
}
_TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
                    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op>\*\*|[-+*/()]))", re.ASCII)
NAME_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _tokens(text: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if not m:
            raise TableError(f"unexpected character {text[pos:].lstrip()[0]!r} "
                             f"in expression {text!r}")
        kind = m.lastgroup
        assert kind is not None             # every alternative of _TOKEN is a named group
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


class _Parser:
    """Recursive descent over the tokens. Each rule returns (expr, value): the exact
    SymPy expression and, when it has no symbols, its float64 value, computed alongside
    in float arithmetic, so that bounds are checked without ever evaluating a SymPy
    number to high precision."""

    def __init__(self, text: str, symbol: Callable[[str], sp.Symbol]):
        self.text = text
        self.toks = _tokens(text)
        self.i = 0
        self.depth = 0
        self.symbol = symbol

    def fail(self, why: str) -> TableError:
        return TableError(f"{why} in expression {self.text!r}")

    def peek(self) -> str | None:
        return self.toks[self.i][1] if self.i < len(self.toks) else None

    def take(self) -> tuple[str, str]:
        if self.i >= len(self.toks):
            raise self.fail("unexpected end")
        tok = self.toks[self.i]
        self.i += 1
        return tok

    def expect(self, op: str) -> None:
        kind, val = self.take()
        if val != op or kind != "op":
            raise self.fail(f"expected {op!r} but found {val!r}")

    def parse(self) -> sp.Expr:
        if not self.toks:
            raise self.fail("empty expression")
        e, _ = self.expr()
        if self.i != len(self.toks):
            raise self.fail(f"unexpected {self.peek()!r}")
        return e

    # -- bounds ---------------------------------------------------------------------
    def value(self, v: float) -> float:
        """A float64 value of a constant (sub)expression: finite and normal, or 0."""
        if math.isnan(v):
            raise self.fail("a value that is not a real number")
        if abs(v) > LARGEST:
            raise self.fail(f"a value beyond float64's range (at most {LARGEST:.6g} in magnitude)")
        if v != 0 and abs(v) < SMALLEST:
            raise self.fail("a value too small for float64 (nonzero, below "
                            f"{SMALLEST:.6g} in magnitude)")
        return v

    def bounded(self, e: sp.Expr, v: float | None) -> tuple[sp.Expr, float | None]:
        """(e, v) after checking that no power in e has an exponent beyond MAX_EXPONENT,
        that the numbers SymPy folded into a symbolic e (the 1e600 of ``1e300*x*1e300``)
        are within float64's range, and that e has at most MAX_OPS operations."""
        if v is not None:
            self.value(v)
        stack = [e]
        while stack:
            node = stack.pop()
            if node.is_Pow and node.exp.is_Number and abs(node.exp) > MAX_EXPONENT:
                raise self.fail(f"a power of exponent {node.exp} (more than {MAX_EXPONENT})")
            if node.is_Rational and node != 0:
                bits = abs(node.p).bit_length() - node.q.bit_length()
                if not -1021 <= bits <= 1023:
                    raise self.fail("a value beyond float64's range")
            elif node.is_Mul and v is None:
                self.magnitude(node)
            stack.extend(node.args)
        if sp.count_ops(e) > MAX_OPS:
            raise self.fail(f"more than {MAX_OPS} operations")
        return e, v

    def magnitude(self, product: sp.Expr) -> None:
        """The numeric factors of a symbolic product multiply to a float64."""
        log2 = 0.0
        for factor in product.args:
            if factor.is_Rational:
                log2 += math.log2(abs(factor.p)) - math.log2(factor.q)
            elif factor.is_Float or factor.is_NumberSymbol:
                log2 += math.log2(abs(float(factor)))
        if not -1021 <= log2 <= 1023:
            raise self.fail("a value beyond float64's range")

    def nest(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.fail(f"nesting deeper than {MAX_DEPTH}")

    # -- grammar --------------------------------------------------------------------
    def expr(self):
        e, v = self.term()
        while self.peek() in ("+", "-"):
            op = self.take()[1]
            r, w = self.term()
            both = v is not None and w is not None
            if op == "+":
                e, v = self.bounded(e + r, v + w if both else None)
            else:
                e, v = self.bounded(e - r, v - w if both else None)
        return e, v

    def term(self):
        e, v = self.unary()
        while self.peek() in ("*", "/"):
            op = self.take()[1]
            r, w = self.unary()
            both = v is not None and w is not None
            if op == "/":
                if r == 0:
                    raise self.fail("division by zero")
                e, v = self.bounded(e / r, v / w if both else None)
            else:
                e, v = self.bounded(e * r, v * w if both else None)
        return e, v

    def unary(self):
        if self.peek() in ("+", "-"):
            op = self.take()[1]
            self.nest()
            e, v = self.unary()
            self.depth -= 1
            if op == "-":
                return -e, None if v is None else -v
            return e, v
        return self.power()

    def power(self):
        base, b = self.atom()
        if self.peek() != "**":
            return base, b
        self.take()
        self.nest()
        exp, x = self.unary()
        self.depth -= 1
        if not exp.is_Number or abs(exp) > MAX_EXPONENT:
            raise self.fail(f"an exponent must be a number of magnitude at most {MAX_EXPONENT}")
        if base == 0 and exp < 0:
            raise self.fail("division by zero")
        value = None
        if b is not None:
            if b < 0 and not exp.is_Integer:
                raise self.fail("a value that is not a real number")
            # |base|**exp from logarithms first: built only when it fits float64
            if b != 0 and not math.log(SMALLEST) <= x * math.log(abs(b)) <= math.log(LARGEST):
                raise self.fail("a power beyond float64's range")
            value = math.pow(b, x)
        return self.bounded(base ** exp, value)

    def function(self, name: str, arg: sp.Expr, v: float | None):
        if name == "sqrt":
            if arg.is_negative or (v is not None and v < 0):
                raise self.fail("square root of a negative number")
            return self.bounded(sp.sqrt(arg), None if v is None else math.sqrt(v))
        if v is None:
            return self.bounded(_FUNCS[name](arg), None)
        value = math.sin(v) if name == "sin" else math.cos(v)
        if (arg / sp.pi).is_Rational:            # a rational multiple of pi: exact if SymPy can
            exact = _FUNCS[name](arg)
            if not exact.has(sp.sin, sp.cos):
                return self.bounded(exact, value)
        # any other number: its float, so nothing downstream evaluates sin(1e300 * ...)
        return self.bounded(sp.Float(value, 17), value)

    def number(self, literal: str):
        """A decimal literal, exactly; its power of ten is bounded before it is built."""
        if len(literal) > 40:
            raise self.fail("number literal too long")
        match = _LITERAL.match(literal)
        assert match is not None            # a num token of _TOKEN is a _LITERAL
        whole, frac, exp10 = match.groups()
        digits, frac = (whole or "") + (frac or ""), frac or ""
        mantissa = int(digits or "0")
        if mantissa == 0:
            return sp.Integer(0), 0.0
        power = int(exp10 or "0") - len(frac)
        # mantissa * 10**power lies in [10**(lead - 1), 10**lead)
        lead = len(str(mantissa)) + power
        if lead > 310 or lead < -310:
            raise self.fail(f"the number {literal} is beyond float64's range")
        value = self.value(float(literal))
        return sp.Integer(mantissa) * sp.Rational(10) ** power, value

    def atom(self):
        kind, val = self.take()
        if kind == "num":
            return self.number(val)
        if kind == "name":
            if val in _FUNCS:
                self.expect("(")
                self.nest()
                arg, v = self.expr()
                self.depth -= 1
                self.expect(")")
                return self.function(val, arg, v)
            if self.peek() == "(":
                raise self.fail(f"unknown function {val!r} (the functions are "
                                f"{', '.join(_FUNCS)})")
            if val == "pi":
                return sp.pi, math.pi
            return self.symbol(val), None
        if val == "(":
            self.nest()
            e, v = self.expr()
            self.depth -= 1
            self.expect(")")
            return e, v
        raise self.fail(f"unexpected {val!r}")


def parse_expression(text: str, symbol: Callable[[str], sp.Symbol]) -> sp.Expr:
    """Parse `text` with the grammar above; names go through `symbol(name)`.

    Raises TableError (no location) for anything outside the grammar.
    """
    if not isinstance(text, str):
        raise TableError(f"expected a string expression, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise TableError(f"expression longer than {MAX_LENGTH} characters")
    return _Parser(text, symbol).parse()
