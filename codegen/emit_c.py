"""The C emitter: a ModuleSpec becomes a C99 header and source.

C99, no allocation, no globals, reentrant: `const double *` inputs, caller-owned
row-major outputs, one function per quantity named `<module>_<function>`. A SolveSpec
becomes a function that solves its system on stack arrays by Gaussian elimination without
pivoting (the matrix is the symmetric M: this is LDL^T, stable for positive definite M)
and returns 0, or -1 when the matrix is singular: a pivot |d_k| <= RCOND max_j |M_jj|,
RCOND (eomgen.codegen.ir, 1e-12). A NaN pivot is not singular: NaN propagates to out. The numpy backend's
_solve runs the same algorithm with the same threshold (and raises LinAlgError).

Every function also has a batch entry point `<module>_<function>_batch(size_t count,
...)`: the same arguments, each holding `count` consecutive states. Straight-line
functions of at most LANE_MAX_OPS operations run them LANES at a time in SIMD lanes
(_lane_batch), solves run their matrix and terms that way and the elimination in lanes
too (_solve_batch), composites call their functions' batch entry points LANES states at
a time and solve state by state (_composite_batch); the others loop the single-state
function. A straight-line function of more than SPLIT_OPS operations is compiled in
parts (_split_function).
"""

from __future__ import annotations

import dataclasses
import re
import textwrap
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter

from .ir import (IDENTITY, RCOND, ZERO, Call, CompositeSpec, Contract, Factor, FunctionSpec,
                 Let, ModuleSpec, Solve, SolveSpec, SpecError, block_layout, can_fail,
                 output_shapes, size_of, value_shapes)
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


def _used_symbols(lf: LoweredFunction) -> set:
    used = set()
    for _, e in lf.locals + lf.temporaries:
        used |= e.free_symbols
    for e in lf.entries:
        used |= e.free_symbols
    return used


def _function_body(lf: LoweredFunction, printer: _Printer) -> list[str]:
    f = lf.spec
    used = _used_symbols(lf)
    outs = out_names(f)
    clash = set(outs) & {c_name(s) for s in used}
    if clash:
        raise SpecError(f"{f.name}: output pointer {sorted(clash)[0]} has a symbol's name")
    lines = [f"(void){a.name};" for a in f.arguments]
    for a in f.arguments:
        for k, s in enumerate(a.symbols):
            if s in used:
                lines.append(f"const double {c_name(s)} = {a.name}[{k}];")
    for s, e in lf.locals:
        lines.append(f"const double {c_name(s)} = {printer.doprint(e)};")
    # each output entry as soon as its value is known (eomgen.codegen.schedule): every argument
    # was read above, so an output that is an argument's memory is not read after
    for step in lf.steps():
        if step[0] == "let":
            lines.append(f"const double {c_name(step[1])} = {printer.doprint(step[2])};")
        else:
            lines.append(f"{outs[step[1]]}[{step[2]}] = {printer.doprint(step[3])};")
    return lines


# A straight-line function of more than SPLIT_OPS operations is compiled in parts of
# PART_STATEMENTS statements, each a static function the compiler may not inline, so
# that gcc's time and memory grow with the parts' size, not superlinearly with the
# function's (a 16-joint chain's coriolis, 47 000 operations in one function, took most
# of a 270 s build). Values a later part reads pass through one stack array `w`; the
# arguments are copied first, since outputs (which may be the arguments' memory) are
# written by several parts.
SPLIT_OPS = 8000
PART_STATEMENTS = 1500


class _PartPrinter(_Printer):
    """_Printer with the values that cross parts read from w[index]."""

    def __init__(self, slots: dict, array: str):
        super().__init__()
        self.slots, self.array = slots, array

    def _print_Symbol(self, expr):
        k = self.slots.get(expr)
        return f"{self.array}[{k}]" if k is not None else c_name(expr)


def _split_function(prefix: str, lf: LoweredFunction):
    """(parts, body) of `lf` compiled in parts: parts as [(signature, lines)], body the
    single-state function's lines calling them; None for a function of at most
    SPLIT_OPS operations."""
    if lf.ops.total <= SPLIT_OPS:
        return None
    f = lf.spec
    outs = out_names(f)
    steps = [("let", s, e) for s, e in lf.locals]
    steps += [("let", step[1], step[2]) if step[0] == "let"
              else ("out", (outs[step[1]], step[2]), step[3]) for step in lf.steps()]
    chunks = [steps[i:i + PART_STATEMENTS] for i in range(0, len(steps), PART_STATEMENTS)]
    defined = {step[1]: n for n, chunk in enumerate(chunks) for step in chunk if step[0] == "let"}
    slots: dict[sp.Symbol, int] = {}
    for n, chunk in enumerate(chunks):
        for _, _, e in chunk:
            for x in sorted(e.free_symbols, key=lambda x: x.name):
                if defined.get(x, n) != n and x not in slots:
                    slots[x] = len(slots)
    taken = {c_name(x) for x in _used_symbols(lf)} | {c_name(x) for x in defined}
    taken |= {a.name for a in f.arguments} | set(outs)
    w, i = _fresh("w", taken), _fresh("i", taken)
    copies = [_fresh(f"{a.name}_in", taken) for a in f.arguments]
    printer = _PartPrinter(slots, w)
    inputs = {x: (a.name, k) for a in f.arguments for k, x in enumerate(a.symbols)}
    params = ", ".join([f"const double *{a.name}" for a in f.arguments]
                       + [f"double *{o}" for o in outs] + [f"double *{w}"])
    parts = []
    for n, chunk in enumerate(chunks):
        used = set()
        for _, _, e in chunk:
            used |= e.free_symbols
        lines = [f"(void){a};" for a in [a.name for a in f.arguments] + list(outs) + [w]]
        lines += [f"const double {c_name(x)} = {inputs[x][0]}[{inputs[x][1]}];"
                  for x in sorted(used & set(inputs), key=lambda x: (inputs[x][0], inputs[x][1]))]
        for kind, target, e in chunk:
            value = printer.doprint(e)
            if kind == "out":
                lines.append(f"{target[0]}[{target[1]}] = {value};")
            elif target in slots:
                lines.append(f"{w}[{slots[target]}] = {value};")
            else:
                lines.append(f"const double {c_name(target)} = {value};")
        parts.append((f"static EOMGEN_PART void {prefix}_{f.name}_part{n}_({params})", tuple(lines)))
    body = [f"double {w}[{max(len(slots), 1)}], "
            + ", ".join(f"{c}[{a.size}]" for c, a in zip(copies, f.arguments)) + ";", f"int {i};"]
    body += [f"for ({i} = 0; {i} < {a.size}; ++{i}) {c}[{i}] = {a.name}[{i}];"
             for c, a in zip(copies, f.arguments)]
    body += [f"{prefix}_{f.name}_part{n}_({', '.join(copies + list(outs))}, {w});"
             for n in range(len(chunks))]
    return parts, body


# The batch entry point of a straight-line function runs LANES states at a time through
# one loop that the compiler turns into SIMD code (8 doubles: one AVX-512 register, two of
# AVX2): the states' arguments transposed into [entry][lane] blocks, the body once per
# lane, sin and cos from the module's eomgen_sin/eomgen_cos (which vectorise: libm's do
# not). Those are accurate to 2 ulp for |x| <= TRIG_LIMIT; a lane with a larger, infinite
# or NaN argument is recomputed by the single-state function, so every state's result
# depends on that state alone (not on its lane, its block or the thread count).
LANES = 8
TRIG_LIMIT = 1024.0
# Functions of more operations keep the plain loop: a lane copy compiles two to three
# times as slowly as the single-state body, per operation, and the large functions of
# long chains are where build time is already the limit. At 6 000 (gcc 12 here) the
# Panda's dynamics, coriolis, Mdot and dTdq (1 189-2 193 operations) run 3.8-6.3x faster
# per state in a batch than in the plain loop, and its inverse_dynamics_derivatives
# (5 877) 5x (1 461 -> 285 ns), for 2.4 s more C build with --derivatives (5.9 -> 8.3 s);
# a 12-joint chain builds in 13.8 s instead of 10.9 and 337 MB instead of 251, a 20-joint
# one in 40 s and 456 MB (their larger functions keep the plain loop); 1 100 before.
LANE_MAX_OPS = 6000
# Calls a lane loop may contain: anything else (libm's pow, sqrt, exp, ...) would stop
# the compiler vectorising it, and the batch loops the single-state function instead.
_LANE_CALLS = {"eomgen_sin", "eomgen_cos", "fabs"}
_CALL = re.compile(r"\b([A-Za-z_]\w*)\s*\(")
_IDENT = re.compile(r"\b[A-Za-z_]\w*\b")


class _LanePrinter(_Printer):
    """_Printer with sin and cos as eomgen_sin/eomgen_cos; records their arguments."""

    def __init__(self) -> None:
        super().__init__()
        self.trig_arguments: list[str] = []

    def _trig(self, name, expr):
        arg = self._print(expr.args[0])
        if arg not in self.trig_arguments:
            self.trig_arguments.append(arg)
        return f"{name}({arg})"

    def _print_sin(self, expr):
        return self._trig("eomgen_sin", expr)

    def _print_cos(self, expr):
        return self._trig("eomgen_cos", expr)


def _fresh(base: str, taken: set) -> str:
    """`base`, with underscores appended until it is not in `taken` (which it joins)."""
    while base in taken:
        base += "_"
    taken.add(base)
    return base


def _lane_batch(prefix: str, lf: LoweredFunction) -> tuple[str, ...] | None:
    """The body of `lf`'s batch entry point as a lane loop, or None when its body calls
    something that does not vectorise or reads no argument."""
    f = lf.spec
    printer = _LanePrinter()
    used = _used_symbols(lf)
    statements = [(c_name(s), printer.doprint(e)) for s, e in lf.locals + lf.temporaries]
    outs = out_names(f)
    results = [(o, [printer.doprint(e) for e in entries])
               for o, (_, entries) in zip(outs, lf.outputs())]
    # "; " between statements: with " ", one ending in a name and the next starting with
    # "(" read as a call
    text = "; ".join([e for _, e in statements] + [e for _, es in results for e in es])
    loaded = [a for a in f.arguments if any(x in used for x in a.symbols)]
    if set(_CALL.findall(text)) - _LANE_CALLS or not loaded:   # (constants: nothing to gain)
        return None
    if lf.ops.total > LANE_MAX_OPS:
        return None
    taken = set(_IDENT.findall(text)) | {c_name(s) for s in used} | {c_name(s) for s, _ in
                                                                      lf.locals + lf.temporaries}
    taken |= {a.name for a in f.arguments} | set(outs) | {"count"}
    i, k, j, m, s = (_fresh(x, taken) for x in ("i", "k", "j", "m", "s"))
    block = {a.name: _fresh(a.name + "_lanes", taken) for a in f.arguments}
    result = {o: _fresh(o + "_lanes", taken) for o in outs}
    far = _fresh("far_lanes", taken) if printer.trig_arguments else None
    sizes = {o: size_of(shape) for o, (_, shape) in zip(outs, output_shapes(f))}
    arrays = [f"{block[a.name]}[{a.size}][{LANES}]" for a in loaded]
    arrays += [f"{result[o]}[{sizes[o]}][{LANES}]" for o in outs]
    lines = ["/* LANES states at a time, [entry][lane] blocks: see the header */",
             "double " + ", ".join(arrays + ([f"{far}[{LANES}]"] if far else [])) + ";",
             f"size_t {i}, {s};", f"int {k}, {j}, {m};",
             f"for ({i} = 0; {i} < count; {i} += {LANES}) {{",
             f"    {m} = count - {i} < {LANES} ? (int)(count - {i}) : {LANES};",
             f"    for ({k} = 0; {k} < {LANES}; ++{k}) {{   /* lanes past the end repeat the first state */",
             f"        {s} = {i} + ({k} < {m} ? (size_t){k} : 0);"]
    for a in loaded:
        lines.append(f"        for ({j} = 0; {j} < {a.size}; ++{j}) "
                     f"{block[a.name]}[{j}][{k}] = {a.name}[{s} * {a.size} + {j}];")
    lines += ["    }", "    EOMGEN_LANE_LOOP", f"    for ({k} = 0; {k} < {LANES}; ++{k}) {{"]
    for a in loaded:
        for n, x in enumerate(a.symbols):
            if x in used:
                lines.append(f"        const double {c_name(x)} = {block[a.name]}[{n}][{k}];")
    lines += [f"        const double {name} = {e};" for name, e in statements]
    for o, entries in results:
        lines += [f"        {result[o]}[{n}][{k}] = {e};" for n, e in enumerate(entries)]
    if far:
        near = " && ".join(f"fabs({x}) <= {TRIG_LIMIT!r}" for x in printer.trig_arguments)
        lines.append(f"        {far}[{k}] = ({near}) ? 0.0 : 1.0;")
    lines += ["    }", f"    for ({k} = 0; {k} < {m}; ++{k}) {{"]
    if far:
        call = ", ".join([f"{a.name} + ({i} + {k}) * {a.size}" for a in f.arguments]
                         + [f"{o} + ({i} + {k}) * {sizes[o]}" for o in outs])
        lines += [f"        if ({far}[{k}] != 0.0) {{   /* beyond eomgen_sin's range, or not finite */",
                  f"            {prefix}_{f.name}({call});", "            continue;", "        }"]
    for o in outs:
        lines.append(f"        for ({j} = 0; {j} < {sizes[o]}; ++{j}) "
                     f"{o}[({i} + {k}) * {sizes[o]} + {j}] = {result[o]}[{j}][{k}];")
    lines += ["    }", "}"]
    unread = [a.name for a in f.arguments if a not in loaded and not far]
    return tuple([f"(void){a};" for a in unread] + lines)


def _factor_lines(A: str, n: int, singular: str = "return -1;") -> list[str]:
    """Factor the n x n array A in place, unrolled (constant indices keep it in
    registers): numpy's _factor in the same order. Each pivot d_k is checked (`singular`:
    the statement for a pivot at most tol), then replaced by 1/d_k (multiplications
    instead of divisions later), and the multipliers are kept below the diagonal."""
    lines = [f"/* {A} = LDL^T of its lower triangle (M is symmetric), without pivoting (stable",
             f"   for positive definite M): singular when a pivot |d_k| <= {RCOND:g} max_j |M_jj|;",
             "   NaN is not singular, it propagates. Kept: 1/d_k on the diagonal, L's",
             "   multipliers below; the upper triangle is neither read nor written. */",
             "tol = 0.0;",
             f"for (i = 0; i < {n}; ++i) {{   /* tol = max_j |M_jj|; NaN wins, as in numpy.max */",
             f"    const double d = fabs({A}[i * {n} + i]);",
             "    if (d > tol || isnan(d)) tol = d;",
             "}",
             f"tol *= {RCOND!r};"]
    return lines + _eliminate(n, lambda e: f"{A}[{e}]", "if (fabs({d}) <= tol) " + singular, "m")


def _eliminate(n: int, at, singular: str, m: str) -> list[str]:
    """The pivot steps of the LDL^T, unrolled, shared by the single-state and the lane
    code so that both perform the same operations in the same order: `at(e)` is the C
    of entry e of the row-major matrix, `singular` the statement for a pivot at most
    tol (with {d} for the pivot), `m` the multiplier's variable."""
    lines = []
    for k in range(n):
        d = at(k * n + k)
        lines.append(singular.format(d=d))
        lines.append(f"{d} = 1.0 / {d};")
        # the lower triangle of the rest, A_ij -= l_ik A_jk (j <= i), with the column
        # still unscaled where it is read: the rows from the last, so that row i's
        # multiplier replaces A_ik after the rows below it have read it
        for i in range(n - 1, k, -1):
            row = [f"{m} = {at(i * n + k)} * {d};"]
            row += [f"{at(i * n + j)} -= {m} * {at(j * n + k)};" for j in range(k + 1, i + 1)]
            lines.append(" ".join(row + [f"{at(i * n + k)} = {m};"]))
    return lines


def _substitution(n: int, F, X) -> list[str]:
    """One right-hand side's forward and back substitution for the factored F (`F(e)`
    the C of its row-major entry e, `X(i)` of the right-hand side's entry i), on locals
    x0..x{n-1} declared first: L y = b, then x = D^-1 y - L^T x, the order of numpy's
    _substitute."""
    x = [f"x{i}" for i in range(n)]
    lines = ["double " + ", ".join(f"{x[i]} = {X(i)}" for i in range(n)) + ";"]
    for i in range(1, n):
        lines.append(f"{x[i]} = {x[i]}" + "".join(f" - {F(i * n + j)} * {x[j]}"
                                                 for j in range(i)) + ";")
    # in the back substitution x_{i+1}, the newest, is subtracted last, so that one
    # multiply-add of each x_i waits for it, not i of them (Panda's forward dynamics from
    # Python: 276 -> 257 ns)
    for i in range(n - 1, -1, -1):
        lines.append(f"{x[i]} = {x[i]} * {F(i * n + i)}"
                     + "".join(f" - {F(j * n + i)} * {x[j]}" for j in range(n - 1, i, -1)) + ";")
    return lines


def _substitute_lines(F: str, X: str, n: int, cols: int, rhs=None) -> list[str]:
    """X (n x cols, row-major) := A^-1 B for F the factored A, B = X for one column,
    else `rhs(c)` (the C of B's entry (i, c) on C's i and c): forward and back
    substitution in the order of _substitution. One column: its scalar chain, unrolled.
    Several: B fills a local xr (n x W, W = cols rounded up to 4, the padding zeros),
    which the module's _rows_helper for its size solves a row at a time, and X receives
    it at the end."""
    if cols == 1:
        lines = ["for (c = 0; c < 1; ++c) {"]
        lines += ["    " + line for line in _substitution(n, lambda e: f"{F}[{e}]",
                                                          lambda i: f"{X}[{i} + c]")]
        lines.append("    " + " ".join(f"{X}[{i} + c] = x{i};" for i in range(n)))
        return lines + ["}"]
    w = _rows_width(cols)
    return ["{", f"    double xr[{n}][{w}];",
            f"    for (i = 0; i < {n}; ++i) for (c = 0; c < {w}; ++c) "
            f"xr[i][c] = c < {cols} ? {rhs('c')} : 0.0;",
            f"    {_rows_name(n, w)}({F}, xr);",
            f"    for (i = 0; i < {n}; ++i) for (c = 0; c < {cols}; ++c) {X}[i * {cols} + c] = xr[i][c];",
            "}"]


def _rows_name(n: int, w: int) -> str:
    return f"eomgen_rows_{n}_{w}"


def _rows_width(cols: int) -> int:
    """The columns of a several-column solve's xr: `cols` rounded up to 4."""
    return -(-cols // 4) * 4


def _rows_sizes(spec: ModuleSpec, functions: dict) -> list[tuple[int, int]]:
    """(n, W) of every _rows_helper the module's composites call: one per size of their
    solves of several columns (each single-state body calls it, and so does a batch,
    by its batch_steps where it has them)."""
    sizes = set()
    for g in spec.functions:
        for f in ((g, g.for_batch()) if isinstance(g, CompositeSpec) else ()):
            shapes = value_shapes(f, functions)
            sizes |= {(shapes[step.name][0], _rows_width(shapes[step.name][1]))
                      for step in f.steps if isinstance(step, Solve)
                      and len(shapes[step.name]) == 2 and shapes[step.name][1] > 1}
    return sorted(sizes)


def _rows_helper(n: int, w: int) -> tuple[str, tuple[str, ...]]:
    """xr := A^-1 xr for the factored n x n F, xr n x w: a row at a time, each step
    xr_i -= l xr_j a loop over the w columns that the compiler vectorises (the same
    operations in the same order per column as _substitution). One copy per size in a
    module, not inlined: the Panda's forward_dynamics_derivatives solves three times, and
    its code with the derivatives' nearly fills a 64 kB instruction cache (in C, column
    by column and unrolled: 990 ns; a row at a time, inlined: 910; from Python with new
    arrays: 1 450 and, with one copy, 1 270)."""
    def step(i: int, e: int, j: int | None = None) -> str:
        """xr_i -= F_e xr_j, or xr_i *= F_e without j"""
        body = f"xr[{i}][c] *= m;" if j is None else f"xr[{i}][c] -= m * xr[{j}][c];"
        return f"m = F[{e}]; for (c = 0; c < {w}; ++c) {body}"

    lines = ["double m;", "int c;"]
    lines += [step(i, i * n + j, j) for i in range(1, n) for j in range(i)]       # L y = b
    for i in range(n - 1, -1, -1):                                  # x = D^-1 y - L^T x
        lines += [step(i, i * n + i)] + [step(i, j * n + i, j) for j in range(n - 1, i, -1)]
    return f"EOMGEN_ROWS {_rows_name(n, w)}(const double *F, double xr[{n}][{w}])", tuple(lines)


def _direct(f: CompositeSpec, shapes: dict) -> dict[str, str]:
    """{output name: the value computed in its memory}: a value that is an output by
    itself, computed once no later step reads an argument (the caller's out may be an
    argument's memory)."""
    args = {a.name for a in f.arguments}
    reads = [k for k, step in enumerate(f.steps)
             if isinstance(step, Let) and set(step.call.arguments) & args
             or isinstance(step, Solve) and {t for _, t in step.rhs} & args
             or isinstance(step, Contract) and {step.tensor, step.vector} & args]
    last_read = max(reads, default=-1)
    defined = {name: k for k, step in enumerate(f.steps)
               for name in (step.names if isinstance(step, Let) else
                            (step.name,) if isinstance(step, (Solve, Contract)) else ())}
    direct: dict[str, str] = {}
    for out in f.outputs:
        layout = block_layout(f, out, shapes)
        block = layout[0][4]
        if len(layout) == 1 and block not in args and block not in direct.values() \
                and block not in (ZERO, IDENTITY) and defined[block] > last_read:
            direct[out.name] = block
    return direct


def _glue_lines(step, storage: dict, shapes: dict, singular: str) -> list[str]:
    """A Factor, Solve or Contract step of a composite on the arrays `storage` names."""
    if isinstance(step, Factor):
        return _factor_lines(storage[step.matrix], shapes[step.matrix][0], singular)
    if isinstance(step, Contract):
        # each entry's sum written out: the entries are independent, so the CPU overlaps
        # them (the Panda's 343 multiply-adds cost nothing measurable after its solve)
        rows, inner, cols = shapes[step.tensor]
        t, v = storage[step.tensor], storage[step.vector]
        total = " + ".join(f"{t}[{j * cols} + i * {inner * cols} + c] * {v}[{j}]"
                           for j in range(inner))
        return [f"for (i = 0; i < {rows}; ++i) for (c = 0; c < {cols}; ++c) "
                f"{storage[step.name]}[i * {cols} + c] = {total};"]
    shape = shapes[step.name]
    n, cols = shape[0], (shape[1] if len(shape) == 2 else 1)

    def rhs(index: str, c: str | None = None) -> str:
        """the right-hand side's entry: flat `index`, or row i and column c"""
        terms = []
        for sign, t in step.rhs:
            value = ((f"(i % {n + 1} == 0 ? 1.0 : 0.0)" if c is None else f"(i == {c} ? 1.0 : 0.0)")
                     if t == IDENTITY else f"{storage[t]}[{index}]")
            terms.append(("- " if sign < 0 else "+ ") + value)
        expr = " ".join(terms)
        return expr[2:] if expr.startswith("+ ") else "-" + expr[2:]

    solve = storage[step.name]
    if cols > 1:    # the right-hand side goes straight into the solve's rows
        return _substitute_lines(storage[step.matrix], solve, n, cols,
                                 lambda c: rhs(f"i * {cols} + {c}", c))
    return ([f"for (i = 0; i < {size_of(shape)}; ++i) {solve}[i] = {rhs('i')};"]
            + _substitute_lines(storage[step.matrix], solve, n, cols))


def _assembly_lines(f: CompositeSpec, outs: dict, storage: dict, shapes: dict,
                    direct: dict) -> list[str]:
    """The outputs not computed in place, assembled from their blocks."""
    lines = []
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
    return lines


def _let_line(prefix: str, step: Let, functions: dict, storage: dict, count: str | None,
              failed: str) -> str:
    """A Let step's call on the arrays `storage` names: of its callee, or of the callee's
    batch entry point on `count` states; `failed` runs when it reports a singular matrix."""
    callee = functions[step.call.function]
    head = (f"{prefix}_{callee.name}_batch((size_t){count}, " if count
            else f"{prefix}_{callee.name}(")
    call = head + ", ".join([storage[a] for a in step.call.arguments]
                            + [storage[x] for x in step.names]) + ")"
    return f"if ({call} != 0) {failed}" if can_fail(callee) else call + ";"


_GLUE_LOCALS = ["double m, tol;", "int i, j, c;", "(void)i;", "(void)j;", "(void)c;",
                "(void)m;", "(void)tol;"]


def _composite_body(prefix: str, f: CompositeSpec, functions: dict) -> list[str]:
    """Numeric glue in C on stack arrays: values are <name>_ (a value that is an output
    by itself is computed in its output pointer), see eomgen.codegen.ir.CompositeSpec."""
    shapes = value_shapes(f, functions)
    outs = dict(zip((o.name for o in f.outputs), out_names(f)))
    direct = _direct(f, shapes)
    storage = {a.name: a.name for a in f.arguments}
    storage.update({v: outs[o] for o, v in direct.items()})
    local = [v for v in shapes if v not in storage]
    lines = list(_GLUE_LOCALS)
    if local:
        lines.insert(0, "double " + ", ".join(f"{v}_[{size_of(shapes[v])}]" for v in local) + ";")
    storage.update({v: v + "_" for v in local})
    for step in f.steps:
        if isinstance(step, Let):
            lines.append(_let_line(prefix, step, functions, storage, None, "return -1;"))
        else:
            lines += _glue_lines(step, storage, shapes, "return -1;")
    lines += _assembly_lines(f, outs, storage, shapes, direct)
    lines.append("return 0;")
    return lines


# The most doubles a blocked composite batch keeps on the stack (its values for LANES
# states, 64 KiB); a composite with more loops its single-state function. Composites
# nest (linearize calls forward_dynamics_derivatives), so a batch's stack is that of
# each level plus the lane frame of what it calls: the Puma's linearize_batch 7 + 8 +
# 18 kB (gcc -fstack-usage), at most about 2 x 64 KiB plus a lane frame (an 18-joint
# chain's: 62 + 68 kB and its inverse_dynamics_derivatives' 60; docs/speed.md states the need).
BLOCK_MAX_DOUBLES = 8192


def _composite_batch(prefix: str, f: CompositeSpec, functions: dict,
                     blocked: set[str]) -> tuple[str, ...] | None:
    """The batch of a composite LANES states at a time: each Let by its callee's batch
    entry point on the block (so the lane loops of the functions it calls do the work),
    the factorisations, solves and assembly state by state; None (loop the single-state
    function) when no callee's batch is better than a loop (`blocked`: the names of the
    functions whose batches are, lane loops, solves and blocked composites) or the block
    would not fit BLOCK_MAX_DOUBLES. A singular state is skipped from its factorisation
    on (later calls still compute it), its results are NaN and the batch returns -1; so
    does a callee's batch that returns -1, whose NaN then propagates into what is computed
    from it (linearize: the blocks from the solve, not the zeros and the identity). The
    other states are solved."""
    lets = [step for step in f.steps if isinstance(step, Let)]
    if not any(step.call.function in blocked for step in lets):
        return None
    shapes = value_shapes(f, functions)
    outs = dict(zip((o.name for o in f.outputs), out_names(f)))
    sizes = {v: size_of(shape) for v, shape in shapes.items()}
    direct = _direct(f, shapes)
    in_place = {v: outs[o] for o, v in direct.items()}
    args = {a.name for a in f.arguments}
    local = [v for v in shapes if v not in args and v not in in_place]
    if LANES * sum(sizes[v] for v in local) > BLOCK_MAX_DOUBLES:
        return None
    n = max([shape[0] for shape in shapes.values()] + [1])
    names = (set(shapes) | set(outs.values()) | {f"{v}_" for v in local}
             | {"count", "i", "j", "c", "m", "tol", "d"} | {f"x{k}" for k in range(n)})
    b, s, e = (_fresh(x, names) for x in ("b", "s", "e"))
    status, bad = _fresh("status", names), _fresh("bad", names)
    block = {v: (f"{v}_" if v in local else f"{in_place.get(v, v)} + {b} * {sizes[v]}")
             for v in shapes}        # a value's LANES states: the callees' arguments
    one = {v: _fresh(f"{v}_s", names) for v in shapes}      # and one state's, in the glue
    one_out = {r.name: _fresh(f"{outs[r.name]}s", names) for r in f.outputs}
    at = {one[v]: (f"{v}_ + {s} * {sizes[v]}" if v in local
                   else f"{in_place.get(v, v)} + ({b} + {s}) * {sizes[v]}") for v in shapes}
    at.update({one_out[r.name]: f"{outs[r.name]} + ({b} + {s}) * {size_of(r.shape)}"
               for r in f.outputs})
    constant = {one[a] for a in args}

    def per_state(used: list[str], glue: list[str], skip: bool) -> list[str]:
        """A loop over the block's states running `glue` on the pointers `used`."""
        decl = [("const double" if x in constant else "double") + f" *const {x} = {at[x]};"
                for x in dict.fromkeys(used)]
        head = [f"    if ({bad}[{s}]) continue;"] if skip else []
        return ([f"for ({s} = 0; {s} < {e}; ++{s}) {{"] + ["    " + x for x in decl] + head
                + ["    " + x for x in glue] + ["}"])

    lines = ["/* LANES states at a time: each call by its batch entry point (lane loops), the",
             "   elimination and solves state by state */"]
    # a straight-line callee's batch writes its values for every state; what the glue
    # solves for, and what a callee that can fail returns, is zeroed, so that a skipped
    # (singular) state's is never read indeterminate
    solved = {step.name for step in f.steps if isinstance(step, Solve)} | {
        x for step in f.steps if isinstance(step, Let) and can_fail(functions[step.call.function])
        for x in step.names}
    if local:
        lines.append("double " + ", ".join(f"{v}_[{LANES * sizes[v]}]" + (" = {0}" if v in solved else "")
                                           for v in local) + ";")
    solves = any(not isinstance(step, Let) for step in f.steps)   # (else no state is bad)
    lines += _GLUE_LOCALS + [f"size_t {b};", f"int {s}, {e}, {status} = 0"
                             + (f", {bad}[{LANES}];" if solves else ";")]
    lines.append(f"for ({b} = 0; {b} < count; {b} += {LANES}) {{")
    body = [f"{e} = count - {b} < {LANES} ? (int)(count - {b}) : {LANES};"]
    if solves:
        body.append(f"for ({s} = 0; {s} < {e}; ++{s}) {bad}[{s}] = 0;")
    singular = f"{{{{ {bad}[{s}] = 1; {status} = -1; continue; }}}}"   # (braces: str.format)
    k = 0
    while k < len(f.steps):
        step = f.steps[k]
        if isinstance(step, Let):
            body.append(_let_line(prefix, step, functions, block, e, f"{status} = -1;"))
            k += 1
            continue
        glue, used = [], []
        while k < len(f.steps) and not isinstance(f.steps[k], Let):
            part = f.steps[k]
            glue += _glue_lines(part, one, shapes, singular)
            if isinstance(part, Factor):
                used.append(one[part.matrix])
            elif isinstance(part, Solve):
                used += [one[v] for v in [part.name, part.matrix]
                         + [t for _, t in part.rhs if t != IDENTITY]]
            elif isinstance(part, Contract):
                used += [one[part.name], one[part.tensor], one[part.vector]]
            k += 1
        body += per_state(used, glue, True)
    assembly = _assembly_lines(f, one_out, one, shapes, direct)
    if assembly:
        used = [one[blk] for out in f.outputs if out.name not in direct
                for *_, blk in block_layout(f, out, shapes) if blk not in (ZERO, IDENTITY)]
        used += [one_out[out.name] for out in f.outputs if out.name not in direct]
        body += per_state(used, assembly, False)
    if solves:     # a singular state's results are NaN (the assembly read undefined values)
        fill = [f"for (j = 0; j < {size_of(r.shape)}; ++j) {one_out[r.name]}[j] = NAN;"
                for r in f.outputs]
        body += per_state([one_out[r.name] for r in f.outputs], [f"if ({bad}[{s}]) {{"]
                          + ["    " + x for x in fill] + ["}"], False)
    lines += ["    " + line for line in body] + ["}", f"return {status};"]
    return tuple(lines)


def _ldl_name(prefix: str, f: SolveSpec) -> str:
    return f"{prefix}_{f.name}_ldl_"


def _ldl_helper(prefix: str, f: SolveSpec) -> tuple[str, tuple[str, ...]]:
    """A static function factoring A (n x n) in place and solving A x = b into b: 0, or
    -1 when A is singular. Shared by the single-state and the batch entry points."""
    n = f.shape[0]
    lines = ["double m, tol;", "int i, c;", "(void)m;"]
    lines += _factor_lines("A", n)
    lines += _substitute_lines("A", "b", n, 1)
    lines.append("return 0;")
    return f"static int {_ldl_name(prefix, f)}(double *A, double *b)", tuple(lines)


def _rhs_lines(f: SolveSpec, index: str, value) -> list[str]:
    """b[index] := sum(sign * term): `value(k, term)` is the C of term k's entry."""
    expr = ""
    for k, (sign, term) in enumerate(f.rhs):
        v = value(k, term)
        expr = (v if sign > 0 else f"-{v}") if not expr else f"{expr} {'+' if sign > 0 else '-'} {v}"
    return [f"b[{index}] = {expr};"]


def _solve_calls(f: SolveSpec, calls: dict[int, Call]) -> list[tuple[Call, str]]:
    """What a SolveSpec's C calls first, each with the arrays it writes: `together` into
    the matrix A and each Call term k's t<k>, or the matrix and the terms apart."""
    if f.together is not None:
        return [(f.together, ", ".join(["A"] + [f"t{k}" for k in calls]))]
    return [(f.matrix, "A")] + [(term, f"t{k}") for k, term in calls.items()]


def _solve_body(prefix: str, f: SolveSpec) -> list[str]:
    """Every call first, into local arrays (`out` may be an argument's memory), then the
    right-hand side, the factorisation and the substitution, and out last."""
    n = f.shape[0]
    calls = {k: term for k, (_, term) in enumerate(f.rhs) if isinstance(term, Call)}
    lines = ["double A[" + str(n * n) + "], b[" + str(n) + "]"
             + "".join(f", t{k}[{n}]" for k in calls) + ";", "int i;"]
    for call, outs in _solve_calls(f, calls):
        lines.append(f"{prefix}_{call.function}({', '.join(call.arguments)}, {outs});")
    lines.append(f"for (i = 0; i < {n}; ++i) "
                 + _rhs_lines(f, "i", lambda k, t: f"t{k}[i]" if k in calls else f"{t}[i]")[0])
    lines.append(f"if ({_ldl_name(prefix, f)}(A, b) != 0) return -1;")
    lines.append(f"for (i = 0; i < {n}; ++i) out[i] = b[i];")
    lines.append("return 0;")
    return lines


def _lane_ldl_lines(n: int) -> list[str]:
    """_factor_lines and _substitute_lines for one lane k of A_l[n * n][LANES] and
    b_l[n][LANES], unrolled with the same operations in the same order (so a lane's
    solution is bit-identical to the single-state function's), but a singular pivot sets
    `bad` instead of returning."""
    def a(e):
        return f"A_l[{e}][k]"
    lines = ["double tol = 0.0, bad = 0.0, mul, d;", "(void)mul;"]
    for i in range(n):          # tol = max_j |M_jj|; NaN wins, as in numpy.max
        lines.append(f"d = fabs({a(i * n + i)}); tol = (d > tol || d != d) ? d : tol;")
    lines.append(f"tol *= {RCOND!r};")
    lines += _eliminate(n, a, "bad = (fabs({d}) <= tol) ? 1.0 : bad;", "mul")
    lines += _substitution(n, a, lambda i: f"b_l[{i}][k]")
    lines.append(" ".join(f"b_l[{i}][k] = x{i};" for i in range(n)) + " bad_l[k] = bad;")
    return lines


def _solve_batch(prefix: str, f: SolveSpec, laned: set[str]) -> tuple[str, ...]:
    """LANES states at a time: the matrix and the called terms by their batch entry
    points (lane loops) into local blocks, transposed into [entry][lane] blocks, and the
    elimination in a lane loop too. `together` only if its batch runs in lanes (`laned`:
    the names of the functions whose batches do), else the separate calls, if theirs do
    (a long chain's dynamics may be over LANE_MAX_OPS where its M and nonlinear effects
    are not)."""
    separate = [f.matrix] + [t for _, t in f.rhs if isinstance(t, Call)]
    if f.together is not None and f.together.function not in laned and all(
            c.function in laned for c in separate):
        f = dataclasses.replace(f, together=None)
    n = f.shape[0]
    sizes = {a.name: a.size for a in f.arguments}
    calls = {k: term for k, (_, term) in enumerate(f.rhs) if isinstance(term, Call)}

    def batch_call(call: Call, into: str) -> str:
        args = ", ".join(f"{a} + i * {sizes[a]}" for a in call.arguments)
        return f"{prefix}_{call.function}_batch((size_t)m, {args}, {into});"

    lines = [f"double A[{LANES * n * n}]" + "".join(f", t{k}[{LANES * n}]" for k in calls)
             + f", A_l[{n * n}][{LANES}], b_l[{n}][{LANES}], bad_l[{LANES}];",
             "size_t i;", "int j, k, m, s, status = 0;",
             f"for (i = 0; i < count; i += {LANES}) {{",
             f"    m = count - i < {LANES} ? (int)(count - i) : {LANES};"]
    lines += ["    " + batch_call(call, outs) for call, outs in _solve_calls(f, calls)]
    lines += [f"    for (k = 0; k < {LANES}; ++k) {{   /* lanes past the end repeat the first state */",
              "        s = k < m ? k : 0;",
              f"        for (j = 0; j < {n * n}; ++j) A_l[j][k] = A[s * {n * n} + j];",
              f"        for (j = 0; j < {n}; ++j) " + _rhs_lines(
                  f, "j", lambda k, t: f"t{k}[s * {n} + j]" if k in calls
                  else f"{t}[(i + (size_t)s) * {n} + j]")[0].replace("b[j]", "b_l[j][k]"),
              "    }", "    EOMGEN_LANE_LOOP", f"    for (k = 0; k < {LANES}; ++k) {{"]
    lines += ["        " + line for line in _lane_ldl_lines(n)]
    lines += ["    }", "    for (k = 0; k < m; ++k) {",
              "        if (bad_l[k] != 0.0) {   /* singular: NaN, which tells the caller which */",
              "            status = -1;",
              f"            for (j = 0; j < {n}; ++j) out[(i + (size_t)k) * {n} + j] = NAN;",
              "            continue;",
              "        }",
              f"        for (j = 0; j < {n}; ++j) out[(i + (size_t)k) * {n} + j] = b_l[j][k];",
              "    }", "}", "return status;"]
    return tuple(lines)


def _batch_doc(f) -> tuple[str, ...]:
    outs = ", ".join(f"{o} count x {size_of(shape)}" for o, (_, shape)
                     in zip(out_names(f), output_shapes(f)))
    lines = [f"{f.name} at `count` states: each argument holds count consecutive vectors "
             f"(count x size), and each output count consecutive results ({outs} doubles)."]
    if can_fail(f):
        lines.append("Returns 0, or -1 when the matrix is singular at some state (a pivot of "
                     f"the elimination without pivoting |d_k| <= {RCOND:g} max_j |M_jj|): that "
                     "state's results from the solve are NaN, the others are solved.")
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


# Names an argument may not have in C (_check_names): the language's keywords, <math.h>'s
# names the code calls, and size_t
_C_WORDS = frozenset("""auto break case char const continue default do double else enum
    extern float for goto if inline int long register restrict return short signed sizeof
    static struct switch typedef union unsigned void volatile while sin cos tan asin acos
    atan atan2 sinh cosh tanh exp log sqrt pow fabs floor ceil isnan NAN INFINITY
    size_t""".split())
# the macros gcc and clang predefine without an underscore in their default (GNU)
# dialects (`linux` is 1 there): the C must compile under -std=gnu17 as under -std=c99
_C_PLATFORM = frozenset("""linux unix i386 i486 i586 i686 sun sparc mips vax m68k mc68000
    mc68010 mc68020 hppa hp9000s800 hp9000s700 hp9000s300 pdp11 ultrix bsd4_2 bsd4_3 sgi
    host_mips MIPSEB MIPSEL ns32000 sequent pyr u3b2 tahoe interdata gcos ibm370
    powerpc PPC i860 mc88000 m88k""".split())
# the fixed locals of the solves' and composites' bodies and batches (the lane loops
# take fresh names instead)
_C_LOCALS = frozenset("count out A b A_l b_l bad_l i j k m s c d e tol mul status bad xr".split())
_C_NUMBERED = re.compile(r"[tx]\d+\Z")        # the solves' t<k> and x<k>
_C_MACROS = re.compile(r"(M|FP|HUGE|MATH|FLT|DBL|LDBL)_\w*\Z")   # <math.h>'s, <float.h>'s


def _check_names(spec: ModuleSpec) -> None:
    """The module's own names are <name>_<function>[_batch] and <NAME>_<CONSTANT> (its
    other helpers end in "_", as no argument does), the shared helpers' eomgen_... and
    EOMGEN_...: an argument may be none of them, nor a
    keyword, a name of <math.h> or <float.h>, or a local of the glue code; a symbol of
    an argument (a local of the functions that read it) none but the locals, which the
    lane code steers clear of."""
    prefix, upper = spec.name, spec.name.upper()
    if upper == "EOMGEN" or upper.startswith("EOMGEN_"):    # eomgen_rows_2_4, EOMGEN_ROWS
        raise SpecError(f"module name {prefix!r}: the C code's own helpers are eomgen_... "
                        "and EOMGEN_...")
    own = {f"EOMGEN_{upper}_H"} | {f"{upper}_{k.upper()}" for k, _ in spec.constants}
    own |= {f"{prefix}_{f.name}{tail}" for f in spec.functions for tail in ("", "_batch")}

    def clash(name: str) -> bool:
        return (name in _C_WORDS or name in _C_PLATFORM or name in own
                or bool(_C_MACROS.match(name))
                or name.startswith(("eomgen_", "EOMGEN_")))
    for f in spec.functions:
        for a in f.arguments:
            if clash(a.name) or a.name in _C_LOCALS or _C_NUMBERED.match(a.name):
                raise SpecError(f"{f.name}: argument name {a.name!r} is a name the C code "
                                "uses (a keyword, <math.h>'s, a local or one of the module's)")
            for x in a.symbols:
                if clash(c_name(x)):
                    raise SpecError(f"{f.name}: symbol {c_name(x)!r} of argument {a.name!r} "
                                    "is a name the C code uses (a keyword, a macro of "
                                    "<math.h> or <float.h>, or one of the module's)")


def emit_c(spec: ModuleSpec, lowered: dict[str, LoweredFunction]) -> dict[str, str]:
    """Render `spec` as {relative path: text}: `<name>.h` and `<name>.c`; SpecError for an
    argument name the C code itself uses."""
    _check_names(spec)
    printer = _Printer()
    prefix = spec.name
    functions, helpers = [], []
    lanes = trig = parted = False
    by_name = {f.name: f for f in spec.functions}
    lane_bodies = {f.name: _lane_batch(prefix, lowered[f.name]) for f in spec.functions
                   if isinstance(f, FunctionSpec)}
    laned = {name for name, body in lane_bodies.items() if body is not None}
    blocked = laned | {f.name for f in spec.functions if isinstance(f, SolveSpec)}
    composite_batches = {}
    for f in spec.functions:
        if isinstance(f, CompositeSpec):
            composite_batches[f.name] = _composite_batch(prefix, f.for_batch(), by_name, blocked)
            if composite_batches[f.name] is not None:
                blocked.add(f.name)
    for f in spec.functions:
        sig, batch_doc, batch_body = _batch(prefix, f)
        if isinstance(f, FunctionSpec):
            lf = lowered[f.name]
            doc = _doc(f) + (f"Cost: {lf.ops}.",)
            split = _split_function(prefix, lf)
            if split is None:
                body = tuple(_function_body(lf, printer))
            else:
                helpers += split[0]
                body, parted = tuple(split[1]), True
            lane = lane_bodies[f.name]
            if lane is not None:
                batch_body, lanes = lane, True
                trig = trig or any("eomgen_sin(" in x or "eomgen_cos(" in x for x in lane)
        elif isinstance(f, CompositeSpec):
            doc, body = _doc(f), tuple(_composite_body(prefix, f, by_name))
            batch_body = composite_batches[f.name] or batch_body
        else:
            doc, body = _doc(f), tuple(_solve_body(prefix, f))
            helpers.append(_ldl_helper(prefix, f))
            batch_body, lanes = _solve_batch(prefix, f, laned), True
        functions.append(_CFunction(f.name, _signature(prefix, f),
                                    tuple(map(c_comment, doc)), body, can_fail(f), sig,
                                    tuple(map(c_comment, batch_doc)), batch_body))
    sizes = _rows_sizes(spec, by_name)
    helpers += [_rows_helper(n, w) for n, w in sizes]
    guard = f"EOMGEN_{prefix.upper()}_H"
    consts = _constants(prefix.upper(), spec.constants)
    lines = tuple(map(c_comment, spec.header))
    doc = (spec.doc + ("",) if spec.doc else ()) + tuple(ops_table(spec, lowered))
    header = render("c/module.h.jinja", header=lines, doc=tuple(map(c_comment, doc)),
                    guard=guard, prefix=prefix.upper(), constants=consts, functions=functions)
    source = render("c/module.c.jinja", header=lines, name=prefix, functions=functions,
                    helpers=helpers, lanes=lanes, trig=trig, parted=parted, rows=bool(sizes),
                    limit=f"{TRIG_LIMIT:g}")
    return {f"{prefix}.h": header, f"{prefix}.c": source}
