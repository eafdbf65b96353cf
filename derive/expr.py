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
at most 16 (also after SymPy combines powers: ``(x**16)**16`` is refused), every number
and every intermediate result finite and within float64's normal range (no overflow to
inf, no underflow to 0 or a subnormal: ``1e400``, ``1e308*10`` and ``1e-320`` are
refused), and at most MAX_OPS operations in the result. Decimal literals are read exactly
(``0.5*pi`` is ``pi/2``, so ``cos`` of it is exactly 0).
"""

from __future__ import annotations

import math
import re
import sys
from typing import Callable

import sympy as sp

from .errors import TableError

MAX_LENGTH = 200
MAX_DEPTH = 16
MAX_EXPONENT = 16
MAX_OPS = 100
# float64's range: the largest finite value, and the smallest normal one.
LARGEST, SMALLEST = sys.float_info.max, sys.float_info.min
_LITERAL = re.compile(r"(\d*)(?:\.(\d*))?(?:[eE]([+-]?\d+))?\Z")

_FUNCS: dict[str, Callable[[sp.Expr], sp.Expr]] = {
    "sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos,
}
_TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
                    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op>\*\*|[-+*/()]))")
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
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


class _Parser:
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
        e = self.expr()
        if self.i != len(self.toks):
            raise self.fail(f"unexpected {self.peek()!r}")
        return e

    def bounded(self, e: sp.Expr) -> sp.Expr:
        """`e`, after checking that every number in it is finite and within float64's
        normal range, that no power's exponent exceeds MAX_EXPONENT, and that it has at
        most MAX_OPS operations."""
        stack = [e]
        while stack:
            node = stack.pop()
            if node.is_number:
                self.finite(node)
                continue
            if node.is_Pow and node.exp.is_Number and abs(node.exp) > MAX_EXPONENT:
                raise self.fail(f"a power of exponent {node.exp} (more than {MAX_EXPONENT})")
            stack.extend(node.args)
        if sp.count_ops(e) > MAX_OPS:
            raise self.fail(f"more than {MAX_OPS} operations")
        return e

    def finite(self, e: sp.Expr) -> None:
        """Refuse a number that float64 cannot hold: too large, too small or not real."""
        if e == 0:
            return
        if e.is_Rational:
            bits = abs(e.p).bit_length() - e.q.bit_length()
            value = math.inf if bits > 1030 else 0.0 if bits < -1030 else abs(float(e))
        else:
            z = e.evalf(20)
            if not z.is_real:
                raise self.fail("a value that is not a real number")
            value = abs(float(z))
        if value > LARGEST:
            raise self.fail(f"a value beyond float64's range (at most {LARGEST:.6g} in magnitude)")
        if value < SMALLEST:
            raise self.fail("a value too small for float64 (nonzero, below "
                            f"{SMALLEST:.6g} in magnitude)")

    def expr(self) -> sp.Expr:
        e = self.term()
        while self.peek() in ("+", "-"):
            op = self.take()[1]
            r = self.term()
            e = self.bounded(e + r if op == "+" else e - r)
        return e

    def term(self) -> sp.Expr:
        e = self.unary()
        while self.peek() in ("*", "/"):
            op = self.take()[1]
            r = self.unary()
            if op == "/":
                if r == 0:
                    raise self.fail("division by zero")
                e = self.bounded(e / r)
            else:
                e = self.bounded(e * r)
        return e

    def nest(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.fail(f"nesting deeper than {MAX_DEPTH}")

    def unary(self) -> sp.Expr:
        if self.peek() in ("+", "-"):
            op = self.take()[1]
            self.nest()
            e = self.unary()
            self.depth -= 1
            return -e if op == "-" else e
        return self.power()

    def power(self) -> sp.Expr:
        base = self.atom()
        if self.peek() != "**":
            return base
        self.take()
        self.nest()
        exp = self.unary()
        self.depth -= 1
        if not exp.is_Number or abs(exp) > MAX_EXPONENT:
            raise self.fail(f"an exponent must be a number of magnitude at most {MAX_EXPONENT}")
        if base == 0 and exp < 0:
            raise self.fail("division by zero")
        if base.is_number and base != 0:
            # |base|**exp from logarithms first: build it only when it fits float64
            size = float(exp) * math.log(abs(float(base.evalf(20))))
            if not math.log(SMALLEST) <= size <= math.log(LARGEST):
                raise self.fail("a power beyond float64's range")
        return self.bounded(base ** exp)

    def number(self, literal: str) -> sp.Expr:
        """A decimal literal, exactly; its power of ten is bounded before it is built."""
        if len(literal) > 40:
            raise self.fail("number literal too long")
        whole, frac, exp10 = _LITERAL.match(literal).groups()
        digits, frac = (whole or "") + (frac or ""), frac or ""
        mantissa = int(digits or "0")
        if mantissa == 0:
            return sp.Integer(0)
        power = int(exp10 or "0") - len(frac)
        # mantissa * 10**power lies in [10**(lead - 1), 10**lead)
        lead = len(str(mantissa)) + power
        if lead > 310 or lead < -310:
            raise self.fail(f"the number {literal} is beyond float64's range")
        value = sp.Integer(mantissa) * sp.Rational(10) ** power
        self.finite(value)
        return value

    def atom(self) -> sp.Expr:
        kind, val = self.take()
        if kind == "num":
            return self.number(val)
        if kind == "name":
            if val in _FUNCS:
                self.expect("(")
                self.nest()
                arg = self.expr()
                self.depth -= 1
                self.expect(")")
                if val == "sqrt" and arg.is_negative:
                    raise self.fail("square root of a negative number")
                return self.bounded(_FUNCS[val](arg))
            if val == "pi":
                return sp.pi
            return self.symbol(val)
        if val == "(":
            self.nest()
            e = self.expr()
            self.depth -= 1
            self.expect(")")
            return e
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
