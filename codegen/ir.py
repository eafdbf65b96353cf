"""The intermediate representation between a derivation and the emitters.

A ModuleSpec is a named, ordered list of functions. Each FunctionSpec declares its
arguments in order (never taken from `free_symbols`, whose order changes with the hash
seed), optional local definitions, and one output array of SymPy expressions. A
SolveSpec is a function whose value is the solution x of A x = b, with A and b built
from calls to other functions of the module and from arguments.

Nothing here knows what the functions mean; `validate` checks that every output uses
only symbols that an argument or a local declares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


@dataclass(frozen=True)
class Argument:
    """An array argument; its last axis holds `symbols` in order (shape (..., len))."""

    name: str
    symbols: tuple[sp.Symbol, ...]
    doc: str = ""

    @property
    def size(self) -> int:
        return len(self.symbols)


@dataclass(frozen=True)
class Output:
    """The returned array: `shape` (() for a scalar) and its entries, row-major."""

    shape: tuple[int, ...]
    entries: tuple[sp.Expr, ...]
    doc: str = ""

    @staticmethod
    def from_matrix(m: sp.MatrixBase | sp.Expr, shape: tuple[int, ...], doc: str = "") -> "Output":
        entries = (sp.sympify(m),) if shape == () else tuple(m)   # Matrix iterates row-major
        size = 1
        for s in shape:
            size *= s
        if len(entries) != size:
            raise ValueError(f"output has {len(entries)} entries, shape {shape} needs {size}")
        return Output(shape, entries, doc)


@dataclass(frozen=True)
class FunctionSpec:
    """A function: ordered arguments, one output array, and two kinds of named values.

    locals: emitted first, as named assignments, when the output needs them.
    definitions: named intermediates (a straight-line program); the lowering keeps
    those the output reaches as assignments and runs one common-subexpression pass over
    them and the output together.
    Both are (symbol, expression) pairs, each using only arguments and earlier names.
    """

    name: str
    doc: str
    arguments: tuple[Argument, ...]
    output: Output
    locals: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()


@dataclass(frozen=True)
class Call:
    """A call to another function of the module with some of this one's arguments."""

    function: str
    arguments: tuple[str, ...]


# A SolveSpec's matrix is singular when a pivot of Gaussian elimination without pivoting
# (LDL^T of the symmetric matrix) is at most RCOND times its largest diagonal entry;
# every emitter implements this rule.
RCOND = 1e-12


@dataclass(frozen=True)
class SolveSpec:
    """x = solve(matrix, sum(sign * term)); each term an argument name or a Call. The
    matrix is singular by the RCOND rule."""

    name: str
    doc: str
    arguments: tuple[Argument, ...]
    matrix: Call
    rhs: tuple[tuple[int, str | Call], ...]
    shape: tuple[int, ...]


@dataclass(frozen=True)
class ModuleSpec:
    """A module: its name, header lines, constants (name, value) and functions."""

    name: str
    header: tuple[str, ...]
    constants: tuple[tuple[str, object], ...]
    functions: tuple[FunctionSpec | SolveSpec, ...]
    doc: tuple[str, ...] = field(default=())


class SpecError(ValueError):
    """A ModuleSpec that the emitters cannot emit."""


def validate(spec: ModuleSpec) -> None:
    """Raise SpecError if a function uses an undeclared symbol or calls an unknown one."""
    names = set()
    for f in spec.functions:
        if f.name in names:
            raise SpecError(f"function {f.name!r} defined twice")
        names.add(f.name)
        arg_names = [a.name for a in f.arguments]
        if len(set(arg_names)) != len(arg_names):
            raise SpecError(f"{f.name}: repeated argument name")
        declared = {s for a in f.arguments for s in a.symbols}
        if isinstance(f, FunctionSpec):
            # Only the names the output reaches must be computable from the arguments.
            for sym, expr in needed_locals(f, pairs=f.locals + f.definitions):
                missing = expr.free_symbols - declared
                if missing:
                    raise SpecError(f"{f.name}: local {sym} uses undeclared {sorted(map(str, missing))}")
                declared.add(sym)
            used = set().union(*(e.free_symbols for e in f.output.entries))
            missing = used - declared
            if missing:
                raise SpecError(f"{f.name}: output uses undeclared symbols {sorted(map(str, missing))}")
    for f in spec.functions:
        if isinstance(f, SolveSpec):
            calls = [f.matrix] + [t for _, t in f.rhs if isinstance(t, Call)]
            for c in calls:
                if c.function not in names:
                    raise SpecError(f"{f.name}: calls unknown function {c.function!r}")
                for a in c.arguments:
                    if a not in [x.name for x in f.arguments]:
                        raise SpecError(f"{f.name}: passes undeclared argument {a!r}")


def needed_locals(f: FunctionSpec, exprs=None, pairs=None) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """The `pairs` (default: locals) of `f` that `exprs` (default: its output) reach,
    in definition order."""
    exprs = f.output.entries if exprs is None else exprs
    pairs = f.locals if pairs is None else pairs
    used = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
    keep = []
    for sym, expr in reversed(pairs):
        if sym in used:
            keep.append((sym, expr))
            used |= expr.free_symbols
    return tuple(reversed(keep))
