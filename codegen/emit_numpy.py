"""The numpy emitter: a ModuleSpec becomes the text of one Python module.

Every function takes arrays whose last axis is the argument vector and any leading
(batch) axes, broadcast together; the output has the batch shape followed by its own.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from typing import Any, Callable

import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from .ir import (IDENTITY, RCOND, ZERO, Call, CompositeSpec, Contract, Factor, FunctionSpec,
                 Let, ModuleSpec, SolveSpec, block_layout, output_shapes, value_shapes)
from .lower import LoweredFunction, lower_module, ops_table
from .templating import render
from .text import python_doc

# What a SolveSpec's function does at a singular matrix (the template's _solve).
SINGULAR = ("Raises numpy.linalg.LinAlgError when the matrix is singular: a pivot of its "
            f"elimination (LDL^T, no pivoting) at most {RCOND:g} of its largest diagonal entry.")

# The out= keyword of the numpy and C backends, in their docstrings: for one result, and
# for several.
OUT_DOC = ("an array the result is written into and returned (float64, C-contiguous, "
           "writeable, of the result's shape with the batch axes first); default: a new one",
           "a tuple of arrays the results are written into and returned, one per result "
           "(float64, C-contiguous, writeable, each of its result's shape with the batch axes "
           "first); default: new ones")

# The calling convention of this backend, for the module docstring.
CONVENTION = (
    "Every function takes arrays whose last axis is the argument vector; leading (batch)",
    "axes broadcast, and the result has the batch shape followed by its own shape.",
    "Arrays are row-major numpy arrays of float64. Units are SI. One state (arguments",
    "without batch axes) is computed with Python floats and math, equal to the batch path",
    "to rounding.",
)


class _Printer(NumPyPrinter):
    """NumPy printer with `numpy.` prefixes and full float precision."""

    def __init__(self):
        # order="none": terms print as stored, which is deterministic and much faster
        # than sorting them again.
        super().__init__({"fully_qualified_modules": True, "inline": True,
                          "allow_unknown_functions": False, "order": "none"})

    def _print_Float(self, expr):
        return repr(float(expr))


@dataclass(frozen=True)
class _Function:
    """What the template needs of one function: every line already decided."""

    name: str
    signature: str
    doc: str
    body: tuple[str, ...]
    returns: str = ""       # the return annotation, " -> ...", or nothing


def _index(shape: tuple[int, ...], flat: int) -> str:
    idx = []
    for s in reversed(shape):
        idx.append(flat % s)
        flat //= s
    return ", ".join(str(i) for i in reversed(idx))


def prelude(f, module: str = "numpy") -> list[str]:
    """The first lines of every function (also of the JAX backend, on `module`): each
    argument checked by the module's _argument, and `shape`, the broadcast batch shape
    (numpy: by the module's _batch, whose error names the function and the argument, as
    the C backend's does)."""
    lines = [f"{a.name} = _argument({a.name}, {a.size}, {f.name!r}, {a.name!r})"
             for a in f.arguments]
    if len(f.arguments) == 1:
        lines.append(f"shape = {f.arguments[0].name}.shape[:-1]")
    elif module == "numpy":
        names = tuple(a.name for a in f.arguments)
        lines.append(f"shape = _batch({f.name!r}, {names!r}, {', '.join(names)})")
    else:
        batch = ", ".join(f"{a.name}.shape[:-1]" for a in f.arguments)
        lines.append(f"shape = {module}.broadcast_shapes({batch})")
    return lines


def solve_rhs(terms) -> str:
    """The text of a right-hand side sum(sign * term): each term a Python expression or a
    eomgen.codegen.ir.Call."""
    text = " ".join(("- " if sign < 0 else "+ ") + _term(t) for sign, t in terms)
    return text[2:] if text.startswith("+ ") else "-" + text[2:]


class _ScalarPrinter(PythonCodePrinter):
    """Python floats and `math` for one state; Piecewise as conditional expressions."""

    def __init__(self):
        super().__init__({"fully_qualified_modules": True, "inline": True,
                          "allow_unknown_functions": False, "order": "none"})

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Piecewise(self, expr):
        last = expr.args[-1]
        out = self._print(last.expr) if last.cond == sp.true else "math.nan"
        for value, cond in reversed(expr.args[:-1] if last.cond == sp.true else expr.args):
            out = f"(({self._print(value)}) if ({self._print(cond)}) else ({out}))"
        return out


def scalar_name(f) -> str:
    """The name of a function's one-state path."""
    return f"_{f.name}_1"


def _scalar_signature(f, printer) -> str:
    return ", ".join(printer.doprint(s) for a in f.arguments for s in a.symbols)


def _scalar_lines(lf: LoweredFunction, printer: _ScalarPrinter) -> list[str]:
    """One state as Python floats: the lowered program with `math`, the results as new
    float64 arrays (the shapes of the batch path without batch axes)."""
    lines = [f"{printer.doprint(s)} = {printer.doprint(e)}" for s, e in lf.locals + lf.temporaries]
    results = []
    for output, entries in lf.outputs():
        values = ", ".join("0.0" if e == 0 else printer.doprint(e) for e in entries)
        if output.shape == ():
            results.append(f"numpy.array({values}, dtype=float)")
        elif len(output.shape) == 1:
            results.append(f"numpy.array([{values}], dtype=float)")
        else:
            results.append(f"numpy.array([{values}], dtype=float).reshape({output.shape!r})")
    lines.append(f"return {', '.join(results)}")
    return lines


def _function_lines(lf: LoweredFunction, printer: _Printer) -> list[str]:
    f = lf.spec
    lines = prelude(f)
    batch_shape = lines.pop()
    # one state (no batch axes): the scalar path, about ten times faster than numpy's
    # per-operation overhead on arrays of one element
    single_state = " and ".join(f"{a.name}.ndim == 1" for a in f.arguments)
    unpack = ", ".join(f"*{a.name}.tolist()" for a in f.arguments)
    # (math raises on inf where numpy gives NaN: such a state takes the array path)
    lines += [f"_threads(threads, {f.name!r})", f"if {single_state}:", "    try:",
              f"        return {scalar_name(f)}({unpack})", "    except ValueError:",
              "        pass", batch_shape]
    for a in f.arguments:
        for k, s in enumerate(a.symbols):
            lines.append(f"{printer.doprint(s)} = {a.name}[..., {k}]")
    for s, e in lf.locals + lf.temporaries:
        lines.append(f"{printer.doprint(s)} = {printer.doprint(e)}")
    # one output is `out`; several are <name>_ (a trailing underscore, which no table
    # symbol has, and no Python name of an intermediate: those begin with one), returned
    # as a tuple
    single = len(f.outputs) == 1
    names = []
    for output, entries in lf.outputs():
        name = "out" if single else output.name + "_"
        names.append(name)
        shape = output.shape
        lines.append(f"{name} = numpy.zeros(shape + {shape!r})")
        for k, e in enumerate(entries):
            if e == 0:
                continue
            where = "..." if shape == () else f"..., {_index(shape, k)}"
            lines.append(f"{name}[{where}] = {printer.doprint(e)}")
    lines.append(f"return {', '.join(names)}")
    return lines


def _composite_lines(f: CompositeSpec, functions: dict) -> list[str]:
    """Numeric glue: the steps in order on batch arrays (values are <name>_), then the
    outputs; see eomgen.codegen.ir.CompositeSpec."""
    shapes = value_shapes(f, functions)
    args = {a.name for a in f.arguments}
    solved: set[str] = set()

    def ref(name: str) -> str:
        return name if name in args else name + "_"

    lines = [f"_threads(threads, {f.name!r})"] + prelude(f)
    for step in f.steps:
        if isinstance(step, Let):
            call = f"{step.call.function}({', '.join(map(ref, step.call.arguments))})"
            lines.append(f"{', '.join(ref(n) for n in step.names)} = {call}")
        elif isinstance(step, Factor):
            m = ref(step.matrix)
            lines.append(f"{m} = _factor(numpy.broadcast_to({m}, shape + {shapes[step.matrix]!r}))")
        elif isinstance(step, Contract):   # [i, k] = sum_j T[i, j, k] v[j], a product per batch
            lines.append(f"{ref(step.name)} = (numpy.swapaxes({ref(step.tensor)}, -1, -2) @ "
                         f"{ref(step.vector)}[..., None, :, None])[..., 0]")
        else:
            n = shapes[step.matrix][0]
            rhs = solve_rhs([(sign, f"numpy.eye({n})" if t == IDENTITY else ref(t))
                             for sign, t in step.rhs])
            lines.append(f"{ref(step.name)} = _substitute({ref(step.matrix)}, "
                         f"numpy.broadcast_to({rhs}, shape + {shapes[step.name]!r}))")
            solved.add(step.name)
    names = []
    for out in f.outputs:
        layout = block_layout(f, out, shapes)
        if len(layout) == 1 and layout[0][4] in solved and ref(layout[0][4]) not in names:
            names.append(ref(layout[0][4]))       # already an array of the full batch shape
            continue
        if len(layout) == 1 and layout[0][4] not in (ZERO, IDENTITY):
            lines.append(f"{out.name}_ = numpy.array(numpy.broadcast_to({ref(layout[0][4])}, "
                         f"shape + {out.shape!r}))")
        else:
            lines.append(f"{out.name}_ = numpy.zeros(shape + {out.shape!r})")
            for r0, c0, h, w, block in layout:
                if block == ZERO:
                    continue
                value = f"numpy.eye({h})" if block == IDENTITY else ref(block)
                lines.append(f"{out.name}_[..., {r0}:{r0 + h}, {c0}:{c0 + w}] = {value}")
        names.append(out.name + "_")
    lines.append(f"return {', '.join(names)}")
    return lines


def returns(f) -> str:
    """The docstring's sentence on what a function with several outputs returns."""
    outs = f.outputs
    if len(outs) < 2:
        return ""
    parts = [f"{o.name} (..., {', '.join(map(str, o.shape))})" for o in outs]
    return "Returns the tuple (" + ", ".join(parts) + ")."


def _term(t: str | Call) -> str:
    return t if isinstance(t, str) else f"{t.function}({', '.join(t.arguments)})"


def together_lines(f: SolveSpec, results: str = "") -> tuple[list[str], str, tuple]:
    """A SolveSpec's `together` call as a line binding its results (none without one;
    `results` wraps the call, e.g. CasADi's _results), the matrix's text and the
    right-hand side with each Call term replaced by the name bound to its value."""
    if f.together is None:
        return [], _term(f.matrix), f.rhs
    names, rhs = ["_matrix"], []
    for k, (sign, t) in enumerate(f.rhs):
        if isinstance(t, Call):
            names.append(f"_term{k}")
            rhs.append((sign, f"_term{k}"))
        else:
            rhs.append((sign, t))
    call = f"{results}({_term(f.together)})" if results else _term(f.together)
    # a wrapper returns a tuple, also of one result
    bound = ", ".join(names) + ("," if results and len(names) == 1 else "")
    return [f"{bound} = {call}"], "_matrix", tuple(rhs)


def _solve_lines(f: SolveSpec) -> list[str]:
    lines = [f"_threads(threads, {f.name!r})"] + prelude(f)
    pre, matrix, rhs = together_lines(f)
    lines += pre
    lines.append(f"_A = numpy.broadcast_to({matrix}, shape + {f.shape * 2!r})")
    lines.append(f"_b = numpy.broadcast_to({solve_rhs(rhs)}, shape + {f.shape!r})")
    lines.append("return _solve(_A, _b)")
    return lines


def _out_lines(f) -> list[str]:
    """The first lines of a numpy function: with out=, the call without it, stored."""
    call = ", ".join([a.name for a in f.arguments] + ["threads=threads"])
    return ["if out is not None:", f"    return _store(out, {f.name}({call}), {f.name!r})"]


def docstring(f, extra: str = "", threads: bool = False) -> str:
    args = "\n".join("    " + python_doc(f"{a.name}: array (..., {a.size})"
                                          f"{': ' + a.doc if a.doc else ''}")
                     for a in f.arguments)
    if threads:
        args += "\n    threads: accepted as the C backend takes it; numpy computes on one"
        out = "out: " + OUT_DOC[len(output_shapes(f)) > 1]
        args += "\n    " + "\n        ".join(map(python_doc, textwrap.wrap(out, 80)))
    text = "\n    ".join(map(python_doc, textwrap.wrap(f.doc, 84)))
    text += f"\n\n    Arguments:\n{args}"
    more = "\n    ".join(map(python_doc, textwrap.wrap(extra, 84)))
    return text + (f"\n\n    {more}" if extra else "")


@dataclass(frozen=True)
class Dialect:
    """What one Python backend (numpy, JAX, CasADi) writes for each kind of function: the
    body lines of a lowered FunctionSpec, of a CompositeSpec (given the module's
    {name: function}) and of a SolveSpec; its module docstring's convention lines; the
    sentence on a singular matrix; and how a function's docstring is written."""

    template: str
    convention: tuple[str, ...]
    singular: str
    function_lines: Callable[[LoweredFunction], list[str]]
    composite_lines: Callable[[CompositeSpec, dict[str, Any]], list[str]]
    solve_lines: Callable[[SolveSpec], list[str]]
    doc: Callable[[Any, str], str] | None = None
    # (signature, body) of a FunctionSpec's one-state path `scalar_name(f)`, if any
    scalar: Callable[[LoweredFunction], tuple[str, list[str]]] | None = None
    # parameters after the arguments (numpy: "*" and the C backend's threads=)
    keywords: tuple[str, ...] = ()
    # the annotations of the public signatures, if any: the type of every argument and
    # that of one result (a function of several results returns a tuple of them); a
    # dialect that has them also annotates the constants that the spec types
    argument_type: str = ""
    result_type: str = ""


# The longest line of a `def` before its parameters wrap, as the docstrings wrap.
DEF_WIDTH = 88


def _fill(params: list[str], indent: int, tail: int) -> list[str]:
    """`params` joined by ", " into lines of at most DEF_WIDTH characters after `indent`
    columns, each line followed by a comma but the last by `tail` characters."""
    rows: list[list[str]] = [[]]
    for k, p in enumerate(params):
        end = tail if k == len(params) - 1 else len(",")
        if rows[-1] and indent + len(", ".join(rows[-1] + [p])) + end > DEF_WIDTH:
            rows.append([p])
        else:
            rows[-1].append(p)
    return [", ".join(row) for row in rows]


def _signature(f, dialect: Dialect, annotation: str) -> str:
    """The parameters of the public function `f`: its arguments, annotated if the
    dialect annotates, then the dialect's keywords. Where `def <name>(...)<annotation>:`
    is longer than DEF_WIDTH they wrap at commas, continued under the first; where even
    that is too long (a long name or result), they go on lines of their own below the
    name, indented, and the closing parenthesis on the next."""
    typed = f": {dialect.argument_type}" if dialect.argument_type else ""
    params = [a.name + typed for a in f.arguments] + list(dialect.keywords)
    start = len(f"def {f.name}(")
    aligned = (",\n" + " " * start).join(_fill(params, start, len(f"){annotation}:")))
    if max(map(len, f"def {f.name}({aligned}){annotation}:".splitlines())) <= DEF_WIDTH:
        return aligned
    return "\n    " + ",\n    ".join(_fill(params, 4, 0)) + "\n"


def _returns(f, dialect: Dialect) -> str:
    """The return annotation of the public function `f` (" -> T", or for several results
    " -> tuple[T, T, ...]"), or "" if the dialect does not annotate."""
    if not dialect.result_type:
        return ""
    count = len(output_shapes(f))
    if count == 1:
        return f" -> {dialect.result_type}"
    return f" -> tuple[{', '.join([dialect.result_type] * count)}]"


def python_module(spec: ModuleSpec, lowered: dict[str, LoweredFunction], dialect: Dialect,
                  **context) -> str:
    """The text of `spec` as one Python module in `dialect`: every function's docstring
    and body, the header, the module docstring (convention, the spec's doc, the operation
    counts), the constants and __all__, rendered by the dialect's template with `context`."""
    doc_of = dialect.doc or docstring
    by_name = {f.name: f for f in spec.functions}
    functions = []
    for f in spec.functions:
        if isinstance(f, FunctionSpec):
            lf = lowered[f.name]
            extra = " ".join(filter(None, (returns(f), f"Cost: {lf.ops}.")))
            body = dialect.function_lines(lf)
        elif isinstance(f, CompositeSpec):
            extra = f"{returns(f)} {dialect.singular}".strip()
            body = dialect.composite_lines(f, by_name)
        else:
            extra, body = dialect.singular, dialect.solve_lines(f)
        annotation = _returns(f, dialect)
        functions.append(_Function(f.name, _signature(f, dialect, annotation), doc_of(f, extra),
                                   tuple(body), annotation))
        if isinstance(f, FunctionSpec) and dialect.scalar is not None:
            signature, body = dialect.scalar(lowered[f.name])
            functions.append(_Function(scalar_name(f), signature,
                                       f"`{f.name}` at one state, as Python floats.", tuple(body)))
    doc = dialect.convention + (("",) + spec.doc if spec.doc else ()) + ("",) \
        + tuple(ops_table(spec, lowered))
    types = dict(spec.constant_types) if dialect.argument_type else {}
    constants = [f"{k}: {types[k]} = {v!r}" if k in types else f"{k} = {v!r}"
                 for k, v in spec.constants]
    return render(dialect.template, header=[python_doc(line) for line in spec.header],
                  rcond=f"{RCOND:g}", doc=[python_doc(line) for line in doc],
                  constants=constants, functions=functions,
                  names=[k for k, _ in spec.constants] + [f.name for f in spec.functions],
                  **context)


def emit_numpy(spec: ModuleSpec, lowered: dict[str, LoweredFunction] | None = None) -> dict[str, str]:
    """Render `spec` as {relative path: text}: `<name>.py` and `__init__.py`."""
    printer, scalar = _Printer(), _ScalarPrinter()
    lowered = lowered if lowered is not None else lower_module(spec)
    dialect = Dialect("numpy/module.py.jinja", CONVENTION, SINGULAR,
                      lambda lf: _out_lines(lf.spec) + _function_lines(lf, printer),
                      lambda f, by_name: _out_lines(f) + _composite_lines(f, by_name),
                      lambda f: _out_lines(f) + _solve_lines(f),
                      scalar=lambda lf: (_scalar_signature(lf.spec, scalar),
                                         _scalar_lines(lf, scalar)),
                      # threads= accepted and ignored, so that code written for C runs on
                      # numpy (the fallback of backend="auto"); out= checked as C checks it
                      keywords=("*", "threads: int | None = None",
                                "out: numpy.ndarray | tuple[numpy.ndarray, ...] | None = None"),
                      argument_type="ArrayLike", result_type="numpy.ndarray",
                      doc=lambda f, extra: docstring(f, extra, threads=True))
    module = python_module(spec, lowered, dialect)
    init = render("numpy/__init__.py.jinja", header=[python_doc(line) for line in spec.header],
                  name=spec.name,
                  names=[k for k, _ in spec.constants] + [f.name for f in spec.functions])
    return {f"{spec.name}.py": module, "__init__.py": init}
