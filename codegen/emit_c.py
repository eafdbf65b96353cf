"""The C emitter: a ModuleSpec becomes a C99 header and source.

C99, no allocation, no globals, reentrant: `const double *` inputs, caller-owned
row-major outputs, one function per quantity named `<module>_<function>`. A SolveSpec
becomes a function that solves its system on stack arrays by Gaussian elimination without
pivoting (the matrix is the symmetric M: this is LDL^T, stable for positive definite M)
and returns 0, or -1 when the matrix is singular: a pivot |d_k| <= RCOND max_j |M_jj|,
RCOND (codegen.ir, 1e-12). A NaN pivot is not singular: NaN propagates to out. The numpy backend's
_solve runs the same algorithm with the same threshold (and raises LinAlgError).

Every function also has a batch entry point `<module>_<function>_batch(size_t count,
...)`: the same arguments, each holding `count` consecutive states, looped in C.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter

from .ir import RCOND, Call, FunctionSpec, ModuleSpec, SolveSpec
from .lower import LoweredFunction, ops_table
from .templating import render
from .text import c_comment, c_string


def c_name(sym: sp.Symbol) -> str:
    """Identifiers that start with an underscore are reserved in C: `_R1_00` -> `R1_00_`."""
    return sym.name[1:] + "_" if sym.name.startswith("_") else sym.name


class _Printer(C99CodePrinter):
    """C99 as the standard defines it: constants such as pi and sqrt(2) are printed as
    float literals, never as <math.h>'s M_PI or M_SQRT2 (POSIX, not C99)."""

    def __init__(self):
        super().__init__({"order": "none", "math_macros": {}})

    def _print_Symbol(self, expr):
        return c_name(expr)

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Integer(self, expr):
        # beyond int's range a C integer literal changes type (or does not fit): a double
        return str(expr.p) if abs(expr.p) < 2 ** 31 else repr(float(expr))

    def _print_NumberSymbol(self, expr):
        return repr(float(expr))

    def _print_Pow(self, expr):
        if expr.is_number and not expr.is_Rational:        # sqrt(2), 2**(1/3), pi**2
            return repr(float(expr))
        return super()._print_Pow(expr)

    def _print_Piecewise(self, expr):
        out = self._print(expr.args[-1].expr) if expr.args[-1].cond == sp.true else "NAN"
        for value, cond in reversed(expr.args[:-1] if expr.args[-1].cond == sp.true else expr.args):
            out = f"(({self._print(cond)}) ? ({self._print(value)}) : ({out}))"
        return out


@dataclass(frozen=True)
class _CFunction:
    name: str
    signature: str
    doc: tuple[str, ...]
    body: tuple[str, ...]
    returns_status: bool
    batch_signature: str
    batch_doc: tuple[str, ...]
    batch_body: tuple[str, ...]


def _size(shape: tuple[int, ...]) -> int:
    out = 1
    for s in shape:
        out *= s
    return out


def _signature(prefix: str, f) -> str:
    args = ", ".join(f"const double *{a.name}" for a in f.arguments)
    ret = "int" if isinstance(f, SolveSpec) else "void"
    return f"{ret} {prefix}_{f.name}({args}, double *out)"


def _batch(prefix: str, f, out_size: int) -> tuple[str, tuple[str, ...], tuple[str, ...]]:
    """The batch entry point: signature, doc and body looping the single-state function."""
    args = ", ".join(f"const double *{a.name}" for a in f.arguments)
    status = isinstance(f, SolveSpec)
    sig = f"{'int' if status else 'void'} {prefix}_{f.name}_batch(size_t count, {args}, double *out)"
    call = ", ".join(f"{a.name} + i * {a.size}" for a in f.arguments)
    call = f"{prefix}_{f.name}({call}, out + i * {out_size})"
    if not status:
        return sig, _batch_doc(f, out_size), ("size_t i;", "for (i = 0; i < count; ++i) " + call + ";")
    return sig, _batch_doc(f, out_size), ("size_t i;", "int status = 0;",
                 "for (i = 0; i < count; ++i) if (" + call + " != 0) status = -1;",
                 "return status;")


def _function_body(lf: LoweredFunction, printer: _Printer) -> list[str]:
    f = lf.spec
    used = set()
    for _, e in lf.locals + lf.temporaries:
        used |= e.free_symbols
    for e in lf.entries:
        used |= e.free_symbols
    lines = [f"(void){a.name};" for a in f.arguments]
    for a in f.arguments:
        for k, s in enumerate(a.symbols):
            if s in used:
                lines.append(f"const double {c_name(s)} = {a.name}[{k}];")
    for s, e in lf.locals + lf.temporaries:
        lines.append(f"const double {c_name(s)} = {printer.doprint(e)};")
    for k, e in enumerate(lf.entries):
        lines.append(f"out[{k}] = {printer.doprint(e)};")
    return lines


def _solve_body(prefix: str, f: SolveSpec) -> list[str]:
    n = f.shape[0]
    lines = [f"double A[{n * n}], b[{n}], t[{n}], tol = 0.0;", "int i, j, k;"]
    lines.append(f"{prefix}_{f.matrix.function}({', '.join(f.matrix.arguments)}, A);")
    first = True
    for sign, term in f.rhs:
        if isinstance(term, Call):
            lines.append(f"{prefix}_{term.function}({', '.join(term.arguments)}, t);")
            src = "t[i]"
        else:
            src = f"{term}[i]"
        op = "=" if first else ("+=" if sign > 0 else "-=")
        val = src if (sign > 0 or not first) else f"-{src}"
        lines.append(f"for (i = 0; i < {n}; ++i) b[i] {op} {val};")
        first = False
    lines += [
        "/* Gaussian elimination without pivoting (LDL^T of the symmetric M, stable for",
        f"   positive definite M): M is singular when a pivot |d_k| <= {RCOND:g} max_j |M_jj|.",
        "   NaN is not singular: the comparisons are false and NaN propagates to out. */",
        f"for (i = 0; i < {n}; ++i) {{   /* tol = max_j |M_jj|; NaN wins, as in numpy.max */",
        f"    const double d = fabs(A[i * {n} + i]);",
        "    if (d > tol || isnan(d)) tol = d;",
        "}",
        f"tol *= {RCOND!r};",
        f"for (k = 0; k < {n}; ++k) {{",
        f"    const double d = A[k * {n} + k];",
        "    if (fabs(d) <= tol) return -1;",
        f"    for (i = k + 1; i < {n}; ++i) {{",
        f"        const double m = A[i * {n} + k] / d;",
        f"        for (j = k + 1; j < {n}; ++j) A[i * {n} + j] -= m * A[k * {n} + j];",
        "        b[i] -= m * b[k];",
        "    }",
        "}",
        f"for (i = {n} - 1; i >= 0; --i) {{",
        "    double s = b[i];",
        f"    for (j = i + 1; j < {n}; ++j) s -= A[i * {n} + j] * out[j];",
        f"    out[i] = s / A[i * {n} + i];",
        "}",
        "return 0;",
    ]
    return lines


def _batch_doc(f, out_size: int) -> tuple[str, ...]:
    lines = [f"{f.name} at `count` states: each argument holds count consecutive vectors "
             f"(count x size), out holds count x {out_size} doubles."]
    if isinstance(f, SolveSpec):
        lines.append("Returns 0, or -1 when the matrix is singular at some state (a pivot of "
                     f"the elimination without pivoting |d_k| <= {RCOND:g} max_j |M_jj|; its out is "
                     "undefined, the others are solved).")
    return tuple(line for text in lines for line in textwrap.wrap(text, 84))


def _doc(f, out_size: int, shape) -> tuple[str, ...]:
    lines = textwrap.wrap(f.doc, 84)
    for a in f.arguments:
        lines.append(f"{a.name}: {a.size} doubles{' (' + a.doc + ')' if a.doc else ''}")
    dims = " x ".join(str(s) for s in shape) if shape else "scalar"
    lines.append(f"out: {out_size} doubles, {dims}, row-major")
    if isinstance(f, SolveSpec):
        lines += textwrap.wrap("Returns 0, or -1 (out undefined) when the matrix is singular: "
                               f"a pivot of the elimination without pivoting |d_k| <= {RCOND:g} "
                               "max_j |M_jj| (a NaN pivot is not singular: NaN propagates to "
                               "out).", 84)
    return tuple(lines)


def _constants(prefix: str, constants) -> list[str]:
    """Integer constants as #defines; tuples of numbers or strings as `static const`
    arrays (read-only, one copy per translation unit: no mutable globals)."""
    lines = []
    for k, v in constants:
        name = f"{prefix}_{k.upper()}"
        if isinstance(v, int) and not isinstance(v, bool):
            lines.append(f"#define {name} {v}")
        elif isinstance(v, tuple) and v and all(isinstance(x, float) for x in v):
            lines.append(f"static const double {name}[{len(v)}] = {{")
            lines += [f"    {x!r}," for x in v]
            lines.append("};")
        elif isinstance(v, tuple) and v and all(isinstance(x, str) for x in v):
            lines.append(f"static const char *const {name}[{len(v)}] = {{")
            lines += [f"    {c_string(x)}," for x in v]
            lines.append("};")
    return lines


def emit_c(spec: ModuleSpec, lowered: dict[str, LoweredFunction]) -> dict[str, str]:
    """Render `spec` as {relative path: text}: `<name>.h` and `<name>.c`."""
    printer = _Printer()
    prefix = spec.name
    functions = []
    for f in spec.functions:
        if isinstance(f, FunctionSpec):
            shape = f.output.shape
            size = _size(shape)
            lf = lowered[f.name]
            doc = _doc(f, size, shape) + (f"Cost: {lf.ops}.",)
            body, status = tuple(_function_body(lf, printer)), False
        else:
            shape = f.shape
            size = _size(shape)
            doc, body, status = _doc(f, size, shape), tuple(_solve_body(prefix, f)), True
        sig, batch_doc, batch_body = _batch(prefix, f, size)
        functions.append(_CFunction(f.name, _signature(prefix, f),
                                    tuple(map(c_comment, doc)), body, status, sig,
                                    tuple(map(c_comment, batch_doc)), batch_body))
    guard = f"EOMGEN_{prefix.upper()}_H"
    consts = _constants(prefix.upper(), spec.constants)
    lines = tuple(map(c_comment, spec.header))
    doc = (spec.doc + ("",) if spec.doc else ()) + tuple(ops_table(lowered))
    header = render("c/module.h.jinja", header=lines, doc=tuple(map(c_comment, doc)),
                    guard=guard, prefix=prefix.upper(), constants=consts, functions=functions)
    source = render("c/module.c.jinja", header=lines, name=prefix, functions=functions)
    return {f"{prefix}.h": header, f"{prefix}.c": source}
