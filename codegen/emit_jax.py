"""The JAX emitter: a ModuleSpec becomes the text of one Python module on `jax.numpy`.

The functions have the numpy backend's names, arguments and batch broadcasting, and are
pure (no in-place writes, no Python branches on values), so they compose with `jax.jit`,
`jax.vmap`, `jax.grad`, `jax.jacfwd` and `jax.jacrev`. They compute in float64 when the
user has enabled it (`jax.config.update("jax_enable_x64", True)`), else in float32, with
one warning per function. A singular matrix (the RCOND rule of eomgen.codegen.ir) gives NaN,
as `jax.numpy.linalg` does: JAX functions cannot raise on traced values.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.numpy import JaxPrinter

from .emit_numpy import Dialect, prelude, python_module, solve_rhs, together_lines
from .ir import (IDENTITY, RCOND, ZERO, CompositeSpec, Contract, Factor, Let, ModuleSpec,
                 SolveSpec, SpecError, block_layout, value_shapes)
from .lower import LoweredFunction, lower_module

JNP = "jax.numpy"

SINGULAR = ("A singular matrix (a pivot of its elimination, LDL^T without pivoting, at most "
            f"{RCOND:g} of its largest diagonal entry) gives NaN, as jax.numpy.linalg does.")

CONVENTION = (
    "Every function takes arrays whose last axis is the argument vector; leading (batch)",
    "axes broadcast, and the result has the batch shape followed by its own shape.",
    "Functions are pure jax.numpy: they compose with jax.jit, jax.vmap, jax.grad, jax.jacfwd",
    "and jax.jacrev. They compute in float64 only with jax.config.update(\"jax_enable_x64\",",
    "True); in float32 they warn once. Units are SI.",
)


class _Printer(JaxPrinter):
    """jax.numpy printer with full module names and full float precision."""

    def __init__(self):
        super().__init__({"fully_qualified_modules": True, "inline": True,
                          "allow_unknown_functions": False, "order": "none"})

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Integer(self, expr):
        # a float literal: an int would make an integer array (or overflow int32)
        return repr(float(expr))

    def _print_Abs(self, expr):
        return f"{JNP}.abs({self._print(expr.args[0])})"

    def _refuse(self, expr):
        raise SpecError(f"the JAX backend cannot print {type(expr).__name__}")

    _print_Max = _print_Min = _print_Mod = _print_floor = _print_ceiling = _refuse

    def _print_Piecewise(self, expr):
        # nested where, not select: select with a literal True lowers to reductions
        last = expr.args[-1]
        out = self._print(last.expr) if last.cond == sp.true else f"{JNP}.nan"
        for value, cond in reversed(expr.args[:-1] if last.cond == sp.true else expr.args):
            out = f"{JNP}.where({self._print(cond)}, {self._print(value)}, {out})"
        return out


def _function_lines(lf: LoweredFunction, printer: _Printer) -> list[str]:
    f = lf.spec
    lines = prelude(f, JNP)
    for a in f.arguments:
        for k, s in enumerate(a.symbols):
            lines.append(f"{printer.doprint(s)} = {a.name}[..., {k}]")
    for s, e in lf.locals + lf.temporaries:
        lines.append(f"{printer.doprint(s)} = {printer.doprint(e)}")
    single = len(f.outputs) == 1
    names = []
    for output, entries in lf.outputs():
        name = "out" if single else output.name + "_"
        names.append(name)
        lines.append(f"{name} = _assemble(shape, {output.shape!r}, (")
        # zeros as float literals: weakly typed, they follow the arguments' precision
        lines += [f"    {'0.0' if e == 0 else printer.doprint(e)}," for e in entries]
        lines.append("))")
    lines.append(f"return {', '.join(names)}")
    return lines


def _composite_lines(f: CompositeSpec, functions: dict) -> list[str]:
    """The numpy backend's steps (eomgen.codegen.ir.CompositeSpec), written functionally."""
    shapes = value_shapes(f, functions)
    args = {a.name for a in f.arguments}

    def ref(name: str) -> str:
        return name if name in args else name + "_"

    lines = prelude(f, JNP)
    # zeros and identities in the arguments' precision
    lines.append(f"dtype = {JNP}.result_type({', '.join(a.name for a in f.arguments)})")
    for step in f.steps:
        if isinstance(step, Let):
            call = f"{step.call.function}({', '.join(map(ref, step.call.arguments))})"
            lines.append(f"{', '.join(ref(n) for n in step.names)} = {call}")
        elif isinstance(step, Factor):
            m = ref(step.matrix)
            lines.append(f"{m} = _factor({JNP}.broadcast_to({m}, shape + {shapes[step.matrix]!r}))")
        elif isinstance(step, Contract):   # [i, k] = sum_j T[i, j, k] v[j]
            lines.append(f"{ref(step.name)} = {JNP}.einsum('...ijk,...j->...ik', "
                         f"{ref(step.tensor)}, {ref(step.vector)})")
        else:
            n = shapes[step.matrix][0]
            rhs = solve_rhs([(sign, f"{JNP}.eye({n}, dtype=dtype)" if t == IDENTITY else ref(t))
                             for sign, t in step.rhs])
            lines.append(f"{ref(step.name)} = _substitute({ref(step.matrix)}, "
                         f"{JNP}.broadcast_to({rhs}, shape + {shapes[step.name]!r}))")
    names = []
    for out in f.outputs:
        layout = block_layout(f, out, shapes)
        name = out.name + "_"
        if len(layout) == 1 and layout[0][4] not in (ZERO, IDENTITY):
            lines.append(f"{name} = {JNP}.broadcast_to({ref(layout[0][4])}, shape + {out.shape!r})")
        else:
            lines.append(f"{name} = {JNP}.zeros(shape + {out.shape!r}, dtype=dtype)")
            for r0, c0, h, w, block in layout:
                if block == ZERO:
                    continue
                value = f"{JNP}.eye({h}, dtype=dtype)" if block == IDENTITY else ref(block)
                lines.append(f"{name} = {name}.at[..., {r0}:{r0 + h}, {c0}:{c0 + w}].set({value})")
        names.append(name)
    lines.append(f"return {', '.join(names)}")
    return lines


def _solve_lines(f: SolveSpec) -> list[str]:
    lines = prelude(f, JNP)
    pre, matrix, rhs = together_lines(f)
    lines += pre
    lines.append(f"_A = {JNP}.broadcast_to({matrix}, shape + {f.shape * 2!r})")
    lines.append(f"_b = {JNP}.broadcast_to({solve_rhs(rhs)}, shape + {f.shape!r})")
    lines.append("return _substitute(_factor(_A), _b)")
    return lines


def emit_jax(spec: ModuleSpec, lowered: dict[str, LoweredFunction] | None = None) -> dict[str, str]:
    """Render `spec` as {relative path: text}: `<name>_jax.py`."""
    printer = _Printer()
    lowered = lowered if lowered is not None else lower_module(spec)
    dialect = Dialect("jax/module.py.jinja", CONVENTION, SINGULAR,
                      lambda lf: _function_lines(lf, printer), _composite_lines, _solve_lines)
    return {f"{spec.name}_jax.py": python_module(spec, lowered, dialect)}
