"""A small, safe grammar for the expressions a DH table may hold.

Strings in a table may come from strangers, so they are never handed to `eval`,
`sympify` or `parse_expr`. This module tokenizes and parses them itself:

    expr   := term (('+' | '-') term)*
    term   := unary (('*' | '/') unary)*
    unary  := ('+' | '-') unary | power
    power  := atom ('**' unary)?                 (right-associative, as in Python)
    atom   := NUMBER | NAME | FUNC '(' expr ')' | '(' expr ')'
    FUNC   := sqrt | sin | cos          NAME := pi | a symbol name

Limits keep hostile input cheap: at most 200 characters, nesting depth 16, and an
exponent must be a plain number of magnitude at most 16. Decimal literals are read
exactly (``0.5*pi`` is ``pi/2``, so ``cos`` of it is exactly 0).
"""

from __future__ import annotations

import re
from typing import Callable

import sympy as sp

from .errors import TableError

MAX_LENGTH = 200
MAX_DEPTH = 16
MAX_EXPONENT = 16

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

    def expr(self) -> sp.Expr:
        e = self.term()
        while self.peek() in ("+", "-"):
            op = self.take()[1]
            r = self.term()
            e = e + r if op == "+" else e - r
        return e

    def term(self) -> sp.Expr:
        e = self.unary()
        while self.peek() in ("*", "/"):
            op = self.take()[1]
            r = self.unary()
            if op == "/":
                if r == 0:
                    raise self.fail("division by zero")
                e = e / r
            else:
                e = e * r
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
        return base ** exp

    def atom(self) -> sp.Expr:
        kind, val = self.take()
        if kind == "num":
            if len(val) > 40:
                raise self.fail("number literal too long")
            return sp.Rational(val)
        if kind == "name":
            if val in _FUNCS:
                self.expect("(")
                self.nest()
                arg = self.expr()
                self.depth -= 1
                self.expect(")")
                if val == "sqrt" and arg.is_negative:
                    raise self.fail("square root of a negative number")
                return _FUNCS[val](arg)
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
