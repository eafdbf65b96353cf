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

from .ir import (IDENTITY, RCOND, ZERO, Call, CompositeSpec, Factor, FunctionSpec, Let,
                 ModuleSpec, Solve, SolveSpec, SpecError, block_layout, can_fail, output_shapes,
                 size_of, value_shapes)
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


def out_names(f) -> tuple[str, ...]:
    """The output pointers of `f`: `out` for one result; <name>_ for several (a trailing
    underscore, which no table symbol has; an intermediate of the same C name, such as
    R1_00_ for _R1_00, is refused by _function_body)."""
    shapes = output_shapes(f)
    return ("out",) if len(shapes) == 1 else tuple(name + "_" for name, _ in shapes)


def _signature(prefix: str, f) -> str:
    args = ", ".join(f"const double *{a.name}" for a in f.arguments)
    outs = ", ".join(f"double *{o}" for o in out_names(f))
    return f"{'int' if can_fail(f) else 'void'} {prefix}_{f.name}({args}, {outs})"


def _batch(prefix: str, f) -> tuple[str, tuple[str, ...], tuple[str, ...]]:
    """The batch entry point: signature, doc and body looping the single-state function."""
    args = ", ".join(f"const double *{a.name}" for a in f.arguments)
    outs = out_names(f)
    sizes = [size_of(shape) for _, shape in output_shapes(f)]
    status = can_fail(f)
    sig = (f"{'int' if status else 'void'} {prefix}_{f.name}_batch(size_t count, {args}, "
           + ", ".join(f"double *{o}" for o in outs) + ")")
    call = ", ".join([f"{a.name} + i * {a.size}" for a in f.arguments]
                     + [f"{o} + i * {size}" for o, size in zip(outs, sizes)])
    call = f"{prefix}_{f.name}({call})"
    if not status:
        return sig, _batch_doc(f), ("size_t i;", "for (i = 0; i < count; ++i) " + call + ";")
    return sig, _batch_doc(f), ("size_t i;", "int status = 0;",
                 "for (i = 0; i < count; ++i) if (" + call + " != 0) status = -1;",
                 "return status;")


def _function_body(lf: LoweredFunction, printer: _Printer) -> list[str]:
    f = lf.spec
    used = set()
    for _, e in lf.locals + lf.temporaries:
        used |= e.free_symbols
    for e in lf.entries:
        used |= e.free_symbols
    outs = out_names(f)
    clash = set(outs) & {c_name(s) for s in used}
    if clash:
        raise SpecError(f"{f.name}: output pointer {sorted(clash)[0]} has a symbol's name")
    lines = [f"(void){a.name};" for a in f.arguments]
    for a in f.arguments:
        for k, s in enumerate(a.symbols):
            if s in used:
                lines.append(f"const double {c_name(s)} = {a.name}[{k}];")
    for s, e in lf.locals + lf.temporaries:
        lines.append(f"const double {c_name(s)} = {printer.doprint(e)};")
    for out, (_, entries) in zip(outs, lf.outputs()):
        for k, e in enumerate(entries):
            lines.append(f"{out}[{k}] = {printer.doprint(e)};")
    return lines


def _factor_lines(A: str, n: int) -> list[str]:
    """Factor the n x n array A in place, unrolled (constant indices keep it in
    registers): numpy's _factor in the same order. Each pivot d_k is checked, then
    replaced by 1/d_k (multiplications instead of divisions later), and the multipliers
    are kept below the diagonal."""
    lines = [f"/* {A} = LDL^T by Gaussian elimination without pivoting (stable for positive",
             f"   definite M): singular when a pivot |d_k| <= {RCOND:g} max_j |M_jj|; NaN is not",
             "   singular, it propagates. Kept: 1/d_k on the diagonal, U above, the multipliers",
             "   below. */",
             "tol = 0.0;",
             f"for (i = 0; i < {n}; ++i) {{   /* tol = max_j |M_jj|; NaN wins, as in numpy.max */",
             f"    const double d = fabs({A}[i * {n} + i]);",
             "    if (d > tol || isnan(d)) tol = d;",
             "}",
             f"tol *= {RCOND!r};"]
    for k in range(n):
        d = f"{A}[{k * n + k}]"
        lines.append(f"if (fabs({d}) <= tol) return -1;")
        lines.append(f"{d} = 1.0 / {d};")
        for i in range(k + 1, n):
            row = [f"m = {A}[{i * n + k}] * {d};"]
            row += [f"{A}[{i * n + j}] -= m * {A}[{k * n + j}];" for j in range(k + 1, n)]
            lines.append(" ".join(row + [f"{A}[{i * n + k}] = m;"]))
    return lines


def _substitute_lines(F: str, X: str, n: int, cols: int) -> list[str]:
    """X (n x cols, row-major) := A^-1 X for F the factored A: forward and back
    substitution a column at a time, unrolled, in the order of numpy's _substitute."""
    x = [f"x{i}" for i in range(n)]
    lines = [f"for (c = 0; c < {cols}; ++c) {{",
             "    double " + ", ".join(f"{x[i]} = {X}[{i * cols} + c]" for i in range(n)) + ";"]
    for i in range(1, n):
        lines.append(f"    {x[i]} = {x[i]}" + "".join(f" - {F}[{i * n + j}] * {x[j]}"
                                                       for j in range(i)) + ";")
    for i in range(n - 1, -1, -1):
        rest = "".join(f" - {F}[{i * n + j}] * {x[j]}" for j in range(i + 1, n))
        value = f"({x[i]}{rest})" if rest else x[i]
        lines.append(f"    {x[i]} = {value} * {F}[{i * n + i}];")
    lines.append("    " + " ".join(f"{X}[{i * cols} + c] = {x[i]};" for i in range(n)))
    lines.append("}")
    return lines


def _composite_body(prefix: str, f: CompositeSpec, functions: dict) -> list[str]:
    """Numeric glue in C on stack arrays: values are <name>_ (a value that is an output
    by itself is computed in its output pointer), see codegen.ir.CompositeSpec."""
    shapes = value_shapes(f, functions)
    args = {a.name for a in f.arguments}
    outs = dict(zip((o.name for o in f.outputs), out_names(f)))
    storage = {a: a for a in args}
    # a value may be computed in its output pointer only once no later step reads an
    # argument: the caller's out may be an argument's memory
    reads = [k for k, step in enumerate(f.steps)
             if isinstance(step, Let) and set(step.call.arguments) & args]
    last_read = max(reads, default=-1)
    defined = {name: k for k, step in enumerate(f.steps)
               for name in (step.names if isinstance(step, Let) else
                            (step.name,) if isinstance(step, Solve) else ())}
    direct = {}
    for out in f.outputs:
        layout = block_layout(f, out, shapes)
        block = layout[0][4]
        if len(layout) == 1 and block not in args and block not in direct.values() \
                and block not in (ZERO, IDENTITY) and defined[block] > last_read:
            direct[out.name] = block
            storage[block] = outs[out.name]
    local = [v for v in shapes if v not in storage]
    lines = ["double m, tol;", "int i, j, c;", "(void)i;", "(void)j;", "(void)c;",
             "(void)m;", "(void)tol;"]
    if local:
        lines.insert(0, "double " + ", ".join(f"{v}_[{size_of(shapes[v])}]" for v in local) + ";")
    for v in local:
        storage[v] = v + "_"
    for step in f.steps:
        if isinstance(step, Let):
            callee = functions[step.call.function]
            call = (f"{prefix}_{callee.name}("
                    + ", ".join([storage[a] for a in step.call.arguments]
                                + [storage[n] for n in step.names]) + ")")
            lines.append(f"if ({call} != 0) return -1;" if can_fail(callee) else call + ";")
        elif isinstance(step, Factor):
            lines += _factor_lines(storage[step.matrix], shapes[step.matrix][0])
        else:
            shape = shapes[step.name]
            n, cols = shape[0], (shape[1] if len(shape) == 2 else 1)
            terms = []
            for sign, t in step.rhs:
                value = f"(i % {n + 1} == 0 ? 1.0 : 0.0)" if t == IDENTITY else f"{storage[t]}[i]"
                terms.append(("- " if sign < 0 else "+ ") + value)
            rhs = " ".join(terms)
            rhs = rhs[2:] if rhs.startswith("+ ") else "-" + rhs[2:]
            lines.append(f"for (i = 0; i < {size_of(shape)}; ++i) {storage[step.name]}[i] = {rhs};")
            lines += _substitute_lines(storage[step.matrix], storage[step.name], n, cols)
    for out in f.outputs:
        if out.name in direct:
            continue
        o, layout = outs[out.name], block_layout(f, out, shapes)
        cols = out.shape[1] if len(out.shape) == 2 else 1
        lines.append(f"for (i = 0; i < {size_of(out.shape)}; ++i) {o}[i] = 0.0;")
        for r0, c0, h, w, block in layout:
            if block == ZERO:
                continue
            if block == IDENTITY:
                lines.append(f"for (i = 0; i < {h}; ++i) {o}[({r0} + i) * {cols} + {c0} + i] = 1.0;")
            else:
                lines.append(f"for (i = 0; i < {h}; ++i) for (j = 0; j < {w}; ++j) "
                             f"{o}[({r0} + i) * {cols} + {c0} + j] = {storage[block]}[i * {w} + j];")
    lines.append("return 0;")
    return lines


def _solve_body(prefix: str, f: SolveSpec) -> list[str]:
    """Every call first, into local arrays (`out` may be an argument's memory), then the
    right-hand side, the factorisation and the substitution, and out last."""
    n = f.shape[0]
    lines = [f"double A[{n * n}], b[{n}], t[{n}], m, tol;", "int i, c;", "(void)t;", "(void)m;"]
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
    lines += _factor_lines("A", n)
    lines += _substitute_lines("A", "b", n, 1)
    lines.append(f"for (i = 0; i < {n}; ++i) out[i] = b[i];")
    lines.append("return 0;")
    return lines


def _batch_doc(f) -> tuple[str, ...]:
    outs = ", ".join(f"{o} count x {size_of(shape)}" for o, (_, shape)
                     in zip(out_names(f), output_shapes(f)))
    lines = [f"{f.name} at `count` states: each argument holds count consecutive vectors "
             f"(count x size), and each output count consecutive results ({outs} doubles)."]
    if can_fail(f):
        lines.append("Returns 0, or -1 when the matrix is singular at some state (a pivot of "
                     f"the elimination without pivoting |d_k| <= {RCOND:g} max_j |M_jj|; its out is "
                     "undefined, the others are solved).")
    return tuple(line for text in lines for line in textwrap.wrap(text, 84))


def _doc(f) -> tuple[str, ...]:
    lines = textwrap.wrap(f.doc, 84)
    for a in f.arguments:
        lines.append(f"{a.name}: {a.size} doubles{' (' + a.doc + ')' if a.doc else ''}")
    for o, (_, shape) in zip(out_names(f), output_shapes(f)):
        dims = " x ".join(str(s) for s in shape) if shape else "scalar"
        lines.append(f"{o}: {size_of(shape)} doubles, {dims}, row-major")
    if can_fail(f):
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
    by_name = {f.name: f for f in spec.functions}
    for f in spec.functions:
        if isinstance(f, FunctionSpec):
            lf = lowered[f.name]
            doc = _doc(f) + (f"Cost: {lf.ops}.",)
            body = tuple(_function_body(lf, printer))
        elif isinstance(f, CompositeSpec):
            doc, body = _doc(f), tuple(_composite_body(prefix, f, by_name))
        else:
            doc, body = _doc(f), tuple(_solve_body(prefix, f))
        sig, batch_doc, batch_body = _batch(prefix, f)
        functions.append(_CFunction(f.name, _signature(prefix, f),
                                    tuple(map(c_comment, doc)), body, can_fail(f), sig,
                                    tuple(map(c_comment, batch_doc)), batch_body))
    guard = f"EOMGEN_{prefix.upper()}_H"
    consts = _constants(prefix.upper(), spec.constants)
    lines = tuple(map(c_comment, spec.header))
    doc = (spec.doc + ("",) if spec.doc else ()) + tuple(ops_table(spec, lowered))
    header = render("c/module.h.jinja", header=lines, doc=tuple(map(c_comment, doc)),
                    guard=guard, prefix=prefix.upper(), constants=consts, functions=functions)
    source = render("c/module.c.jinja", header=lines, name=prefix, functions=functions)
    return {f"{prefix}.h": header, f"{prefix}.c": source}
