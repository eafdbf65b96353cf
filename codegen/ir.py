"""The intermediate representation between a derivation and the emitters.

A ModuleSpec is a named, ordered list of functions. Each FunctionSpec declares its
arguments in order (never taken from `free_symbols`, whose order changes with the hash
seed), optional local definitions, and one or several named output arrays of SymPy
expressions, lowered by one common-subexpression pass. A SolveSpec is a function whose
value is the solution x of A x = b, with A and b built from calls to other functions of
the module and from arguments. A CompositeSpec is numeric glue over other functions:
calls, one factorisation of a symmetric matrix, solves with it, contractions of a
three-axis value with a vector, and outputs assembled from blocks (forward-dynamics
derivatives, linearisation), optionally with other steps for the C batch
(`batch_steps`). A function has at most MAX_OUTPUTS results of at most MAX_AXES axes.

Nothing here knows what the functions mean; `validate` checks that every output uses
only symbols that an argument or a local declares.
"""

from __future__ import annotations

import builtins
import dataclasses
import keyword
import math
import re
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


def size_of(shape: tuple[int, ...]) -> int:
    """The number of entries of an array of `shape` (1 for a scalar)."""
    size = 1
    for s in shape:
        size *= s
    return size


@dataclass(frozen=True)
class Output:
    """A returned array: `shape` (() for a scalar), its entries row-major, and its name
    (that of the result in a function with several; "out" for a single one)."""

    shape: tuple[int, ...]
    entries: tuple[sp.Expr, ...]
    doc: str = ""
    name: str = "out"

    @staticmethod
    def from_matrix(m: sp.MatrixBase | sp.Expr, shape: tuple[int, ...], doc: str = "",
                    name: str = "out") -> "Output":
        entries = (sp.sympify(m),) if shape == () else tuple(m)   # Matrix iterates row-major
        if len(entries) != size_of(shape):
            raise ValueError(f"output has {len(entries)} entries, shape {shape} needs "
                             f"{size_of(shape)}")
        return Output(shape, entries, doc, name)


@dataclass(frozen=True)
class FunctionSpec:
    """A function: ordered arguments, its output arrays, and two kinds of named values.

    outputs: one Output (returned as an array), or a tuple of named Outputs (returned
    as a tuple of arrays, in this order), lowered together by one CSE pass.

    locals: emitted first, as named assignments, when the output needs them.
    definitions: named intermediates (a straight-line program); the lowering keeps
    those the output reaches as assignments and runs one common-subexpression pass over
    them and the output together.
    Both are (symbol, expression) pairs, each using only arguments and earlier names.
    """

    name: str
    doc: str
    arguments: tuple[Argument, ...]
    outputs: tuple[Output, ...]
    locals: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()

    def __post_init__(self):
        if isinstance(self.outputs, Output):
            object.__setattr__(self, "outputs", (self.outputs,))

    @property
    def output(self) -> Output:
        """The one output of a single-output function."""
        if len(self.outputs) != 1:
            raise AttributeError(f"{self.name} has {len(self.outputs)} outputs")
        return self.outputs[0]

    @property
    def entries(self) -> tuple[sp.Expr, ...]:
        """Every output's entries, concatenated in order."""
        return tuple(e for o in self.outputs for e in o.entries)


@dataclass(frozen=True)
class Call:
    """A call to another function of the module with some of this one's arguments."""

    function: str
    arguments: tuple[str, ...]


# The most results a function may return (the C binding's fixed arrays), and the most
# axes of one result.
MAX_OUTPUTS = 5
MAX_AXES = 3

# A SolveSpec's matrix is singular when a pivot of Gaussian elimination without pivoting
# (LDL^T of the symmetric matrix) is at most RCOND times its largest diagonal entry;
# every emitter implements this rule.
RCOND = 1e-12


@dataclass(frozen=True)
class SolveSpec:
    """x = solve(matrix, sum(sign * term)); each term an argument name or a Call. The
    matrix is singular by the RCOND rule. `together`, when given, is one call whose
    outputs are, in order, the matrix and the value of each Call term: emitters make it
    instead of those calls (one program, whose intermediates they share)."""

    name: str
    doc: str
    arguments: tuple[Argument, ...]
    matrix: Call
    rhs: tuple[tuple[int, str | Call], ...]
    shape: tuple[int, ...]
    together: Call | None = None

    @property
    def calls(self) -> tuple[Call, ...]:
        """The calls the emitted function makes: `together`, or the matrix's and each
        Call term's."""
        if self.together is not None:
            return (self.together,)
        return (self.matrix,) + tuple(t for _, t in self.rhs if isinstance(t, Call))


# The steps of a CompositeSpec. Values are named arrays: the arguments, the results of
# calls (the callee's outputs, in order), factored matrices and solutions.
IDENTITY = "I"        # in a Solve's right-hand side: the identity of the matrix's size
ZERO = "0"            # in an assembled output: a block of zeros


@dataclass(frozen=True)
class Let:
    """names := call(...): bind the callee's outputs, in order; the call's arguments are
    names of arguments or of earlier values. A callee that can fail (a SolveSpec or a
    CompositeSpec) makes this function fail too."""

    names: tuple[str, ...]
    call: Call


@dataclass(frozen=True)
class Factor:
    """Factor the symmetric (n, n) value `matrix` in place (LDL^T, Gaussian elimination
    without pivoting); singular by the RCOND rule, which makes the function fail. After
    this the value serves only as a Solve's matrix."""

    matrix: str


@dataclass(frozen=True)
class Solve:
    """name := matrix^-1 sum(sign * term): `matrix` a Factor'ed value, each term the
    name of a value of shape (n,) or (n, k) (all the same), or IDENTITY."""

    name: str
    matrix: str
    rhs: tuple[tuple[int, str], ...]


@dataclass(frozen=True)
class Contract:
    """name := the `tensor` value's middle axis contracted with the `vector` value:
    name[i, k] = sum_j tensor[i, j, k] vector[j], for a tensor (r, m, c) and a vector (m,),
    a value (r, c) (d M/d q . qdd: dM_dq[i, j, k] = d M_ij/d q_k)."""

    name: str
    tensor: str
    vector: str


@dataclass(frozen=True)
class Result:
    """An output assembled from blocks: `blocks` a grid (rows of block names) of values,
    ZERO or IDENTITY; block sizes must fit together into `shape` (two axes, or one for a
    single value of shape (n,))."""

    name: str
    shape: tuple[int, ...]
    blocks: tuple[tuple[str, ...], ...]
    doc: str = ""


@dataclass(frozen=True)
class CompositeSpec:
    """A function computed from other functions of the module by `steps` (Let, Factor,
    Solve, Contract), returning `outputs` (one array, or a tuple for several). It fails
    (LinAlgError, C status -1) when a Factor finds its matrix singular.

    batch_steps, when given, compute the same values of the outputs another way, for the
    C batch entry point, whose calls run in SIMD lanes, where other callees can be
    faster (the Panda's forward_dynamics_derivatives: one state faster through
    dynamics_derivatives, a batch through dynamics and inverse_dynamics_derivatives)."""

    name: str
    doc: str
    arguments: tuple[Argument, ...]
    steps: tuple[Let | Factor | Solve | Contract, ...]
    outputs: tuple[Result, ...]
    matrix: str = "M"      # the function whose matrix is factored, for error messages
    batch_steps: tuple[Let | Factor | Solve | Contract, ...] = ()

    def for_batch(self) -> "CompositeSpec":
        """This composite with its batch_steps as its steps (itself without them)."""
        if not self.batch_steps:
            return self
        return dataclasses.replace(self, steps=self.batch_steps, batch_steps=())


def can_fail(f) -> bool:
    """Whether calling `f` can report a singular matrix."""
    return isinstance(f, (SolveSpec, CompositeSpec))


def output_shapes(f) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """(name, shape) of each result of `f`, in order."""
    if isinstance(f, SolveSpec):
        return (("out", f.shape),)
    return tuple((o.name, o.shape) for o in f.outputs)


def value_shapes(f: CompositeSpec, functions: dict) -> dict[str, tuple[int, ...]]:
    """{value name: shape} of every argument and step result of the composite `f`, given
    the module's {name: function}; SpecError when a step does not fit."""
    shapes: dict[str, tuple[int, ...]] = {a.name: (a.size,) for a in f.arguments}
    factored: set[str] = set()

    def known(name: str, where: str) -> tuple[int, ...]:
        if name not in shapes:
            raise SpecError(f"{f.name}: {where} uses unknown value {name!r}")
        return shapes[name]

    def new(name: str, shape: tuple[int, ...]) -> None:
        _plain(name, f"{f.name}: value name", strict=False)
        if name in shapes or name in functions:
            raise SpecError(f"{f.name}: value {name!r} is defined twice or is a function")
        shapes[name] = shape

    for step in f.steps:
        if isinstance(step, Let):
            callee = functions.get(step.call.function)
            if callee is None or callee is f:
                raise SpecError(f"{f.name}: calls unknown function {step.call.function!r}")
            if set(step.call.arguments) & factored:
                raise SpecError(f"{f.name}: passes a factored matrix to {callee.name}")
            got = [known(a, "a call") for a in step.call.arguments]
            want = [(a.size,) for a in callee.arguments]
            if got != want:
                raise SpecError(f"{f.name}: {callee.name} takes shapes {want}, given {got}")
            results = output_shapes(callee)
            if len(results) != len(step.names):
                raise SpecError(f"{f.name}: {callee.name} has {len(results)} results, "
                                f"{len(step.names)} names given")
            for name, (_, shape) in zip(step.names, results):
                new(name, shape)
        elif isinstance(step, Factor):
            shape = known(step.matrix, "a Factor")
            if len(shape) != 2 or shape[0] != shape[1] or step.matrix in factored:
                raise SpecError(f"{f.name}: cannot factor {step.matrix!r} of shape {shape}")
            factored.add(step.matrix)
        elif isinstance(step, Solve):
            if step.matrix not in factored:
                raise SpecError(f"{f.name}: {step.matrix!r} is not factored")
            n = shapes[step.matrix][0]
            terms = {(n, n) if t == IDENTITY else known(t, "a Solve") for _, t in step.rhs}
            if len(terms) != 1 or len(next(iter(terms))) not in (1, 2) \
                    or next(iter(terms))[0] != n or not step.rhs:
                raise SpecError(f"{f.name}: the right-hand side of {step.name} has shapes "
                                f"{sorted(terms)}, needs one shape ({n},) or ({n}, k)")
            if any(t in factored for _, t in step.rhs):
                raise SpecError(f"{f.name}: {step.name} adds a factored matrix")
            new(step.name, next(iter(terms)))
        elif isinstance(step, Contract):
            tensor = known(step.tensor, "a Contract")
            vector = known(step.vector, "a Contract")
            if len(tensor) != 3 or vector != tensor[1:2] or {step.tensor, step.vector} & factored:
                raise SpecError(f"{f.name}: {step.name} contracts shapes {tensor} and {vector}, "
                                "needs (r, m, c) and (m,)")
            new(step.name, (tensor[0], tensor[2]))
        else:
            raise SpecError(f"{f.name}: unknown step {step!r}")
    for out in f.outputs:
        block_layout(f, out, shapes, factored)
    return shapes


def block_layout(f: CompositeSpec, out: Result, shapes: dict,
                 factored=()) -> list[tuple[int, int, int, int, str]]:
    """[(row offset, column offset, rows, columns, block)] of an assembled output, after
    checking that the blocks fit its shape; a one-axis output is one (n,) value."""
    if len(out.shape) == 1:
        if len(out.blocks) != 1 or len(out.blocks[0]) != 1 \
                or shapes.get(out.blocks[0][0]) != out.shape:
            raise SpecError(f"{f.name}: {out.name} must be one value of shape {out.shape}")
        return [(0, 0, out.shape[0], 1, out.blocks[0][0])]
    if len(out.shape) != 2:
        raise SpecError(f"{f.name}: {out.name} must have one or two axes")
    grid = out.blocks
    if not grid or any(len(r) != len(grid[0]) for r in grid) or not grid[0]:
        raise SpecError(f"{f.name}: the blocks of {out.name} are not a grid")
    if any(b in factored for r in grid for b in r):
        raise SpecError(f"{f.name}: {out.name} uses a factored matrix")
    for r in grid:
        for b in r:
            if b not in (ZERO, IDENTITY) and len(shapes.get(b, ())) != 2:
                raise SpecError(f"{f.name}: block {b!r} of {out.name} is not a known matrix")
    # sizes from the named blocks, then identities (square), then the one remainder
    rows: list[int | None] = [None] * len(grid)
    widths: list[int | None] = [None] * len(grid[0])

    def settle(sizes: list[int | None], axis: int) -> None:
        for i in range(len(sizes)):
            line = grid[i] if axis == 0 else [r[i] for r in grid]
            seen = {shapes[b][axis] for b in line if b not in (ZERO, IDENTITY)}
            if len(seen) > 1:
                raise SpecError(f"{f.name}: the blocks of {out.name} do not line up")
            if seen:
                sizes[i] = seen.pop()

    settle(rows, 0)
    settle(widths, 1)
    for i, r in enumerate(grid):
        for j, b in enumerate(r):
            if b == IDENTITY:
                size = rows[i] if rows[i] is not None else widths[j]
                rows[i] = widths[j] = size
    for sizes, total in ((rows, out.shape[0]), (widths, out.shape[1])):
        if sizes.count(None) == 1:
            sizes[sizes.index(None)] = total - sum(s for s in sizes if s is not None)
    heights = [s for s in rows if s is not None]
    lengths = [s for s in widths if s is not None]
    if len(heights) < len(rows) or len(lengths) < len(widths) \
            or (sum(heights), sum(lengths)) != out.shape or min(heights + lengths) <= 0:
        raise SpecError(f"{f.name}: the blocks of {out.name} do not make shape {out.shape}")
    blocks_ok = all(b in (ZERO, IDENTITY) or shapes[b] == (heights[i], lengths[j])
                    for i, r in enumerate(grid) for j, b in enumerate(r))
    if not blocks_ok:
        raise SpecError(f"{f.name}: a block of {out.name} does not fit its row and column")
    layout: list[tuple[int, int, int, int, str]] = []
    r0 = 0
    for height, row in zip(heights, grid):
        c0 = 0
        for width, block in zip(lengths, row):
            if block == IDENTITY and height != width:
                raise SpecError(f"{f.name}: an identity block of {out.name} is not square")
            layout.append((r0, c0, height, width, block))
            c0 += width
        r0 += height
    return layout


@dataclass(frozen=True)
class ModuleSpec:
    """A module: its name, header lines, constants (name, value) and functions; the
    Python type of some constants (name, annotation text), which the Python emitters
    that annotate write (a constant without one is written without an annotation)."""

    name: str
    header: tuple[str, ...]
    constants: tuple[tuple[str, object], ...]
    functions: tuple[FunctionSpec | SolveSpec | CompositeSpec, ...]
    doc: tuple[str, ...] = field(default=())
    constant_types: tuple[tuple[str, str], ...] = field(default=())


# A constant's type: names, subscripts and unions (`tuple[tuple[float, float] | None, ...]`).
_ANNOTATION = re.compile(r"[A-Za-z_][A-Za-z0-9_.\[\], |()]*\Z")


class SpecError(ValueError):
    """A ModuleSpec that the emitters cannot emit."""


def _plain(name, what: str, strict: bool = True) -> None:
    """Names pasted into the backends' code must be plain identifiers: no leading or
    trailing underscore, which the emitters' own names use. `strict` (function and
    argument names, which every backend's signatures carry): also ASCII and no Python
    keyword."""
    if (not isinstance(name, str) or not name.isidentifier() or name.startswith("_")
            or name.endswith("_")
            or strict and (not name.isascii() or keyword.iskeyword(name))):
        raise SpecError(f"{what} {name!r} is not a plain identifier")


# Names the Python backends' function bodies use besides the arguments: the API's
# keywords, the modules they import, their glue locals, and Python's builtins (an
# argument of that name would shadow them, or repeat a parameter).
PYTHON_RESERVED = frozenset({"out", "threads", "numpy", "math", "operator", "jax", "casadi",
                             "warnings", "shape", "dtype", "ArrayLike", "annotations"}
                            | set(dir(builtins)))


_NOT_FINITE = (sp.zoo, sp.oo, sp.S.NegativeInfinity, sp.nan)


def _check_finite(function: str, what: str, expr: sp.Expr) -> None:
    """No backend can print an infinite or undefined constant, nor a number beyond
    float64's range (Float("1e400"), 10**400), as a number."""
    bad = expr.has(*_NOT_FINITE)
    for number in () if bad else expr.atoms(sp.Float, sp.Rational):
        try:
            bad = not math.isfinite(float(number))
        except OverflowError:
            bad = True
        if bad:
            break
    if bad:
        raise SpecError(f"{function}: {what} has a constant that is not finite in float64")


def validate(spec: ModuleSpec) -> None:
    """Raise SpecError if a function or argument name is no plain identifier, or a
    function uses an undeclared symbol or calls an unknown one."""
    names = set()
    finite: set[tuple[sp.Symbol, sp.Expr]] = set()     # locals found finite (shared programs)
    for f in spec.functions:
        _plain(f.name, "function name")
        if f.name in names:
            raise SpecError(f"function {f.name!r} defined twice")
        names.add(f.name)
        arg_names = [a.name for a in f.arguments]
        for name in arg_names:
            _plain(name, f"{f.name}: argument name")
            if name in PYTHON_RESERVED:
                raise SpecError(f"{f.name}: argument name {name!r} is a name the generated "
                                "code uses (a keyword of the API, a module or a builtin)")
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
                if (sym, expr) not in finite:
                    _check_finite(f.name, f"local {sym}", expr)
                    finite.add((sym, expr))
            for index, e in enumerate(f.entries):
                _check_finite(f.name, f"output entry {index}", e)
            used = set().union(*(e.free_symbols for e in f.entries))
            missing = used - declared
            if missing:
                raise SpecError(f"{f.name}: output uses undeclared symbols {sorted(map(str, missing))}")
            out_names = [o.name for o in f.outputs]
            if len(set(out_names)) != len(out_names) or not out_names:
                raise SpecError(f"{f.name}: outputs need distinct names")
    functions = {f.name: f for f in spec.functions}
    for f in spec.functions:
        results = [name for name, _ in output_shapes(f)]
        if len(results) > MAX_OUTPUTS:
            raise SpecError(f"{f.name}: {len(results)} outputs, at most {MAX_OUTPUTS}")
        for name, shape in output_shapes(f):
            if len(shape) > MAX_AXES:
                raise SpecError(f"{f.name}: output {name} has {len(shape)} axes, at most "
                                f"{MAX_AXES}")
        for name in results:
            _plain(name, f"{f.name}: output name", strict=False)
    _check_acyclic(functions)
    for f in spec.functions:
        if isinstance(f, CompositeSpec):
            out_names = [o.name for o in f.outputs]
            if len(set(out_names)) != len(out_names) or not out_names:
                raise SpecError(f"{f.name}: outputs need distinct names")
            for g in (f, f.for_batch()) if f.batch_steps else (f,):
                if set(out_names) & set(value_shapes(g, functions)):
                    raise SpecError(f"{f.name}: an output has the name of a value")
        if isinstance(f, SolveSpec):
            calls = [f.matrix] + [t for _, t in f.rhs if isinstance(t, Call)]
            if f.together is not None:
                calls.append(f.together)
                if f.together.function in functions:
                    shapes = [shape for _, shape in output_shapes(functions[f.together.function])]
                    want = [f.shape * 2] + [f.shape] * (len(calls) - 2)
                    if shapes != want:
                        raise SpecError(f"{f.name}: {f.together.function} returns shapes {shapes}, "
                                        f"not the matrix's and the terms' {want}")
            for c in calls:
                if c.function not in names:
                    raise SpecError(f"{f.name}: calls unknown function {c.function!r}")
                for a in c.arguments:
                    if a not in [x.name for x in f.arguments]:
                        raise SpecError(f"{f.name}: passes undeclared argument {a!r}")
    constants = {k for k, _ in spec.constants}
    for k, annotation in spec.constant_types:
        if k not in constants:
            raise SpecError(f"a type is given for {k!r}, which is not a constant")
        if not _ANNOTATION.match(annotation):
            raise SpecError(f"{k}: the type {annotation[:80]!r} is not a plain annotation")


def callees(f) -> list[str]:
    """The names of the functions `f` calls (none for a FunctionSpec), in order."""
    if isinstance(f, SolveSpec):
        # every call an emitter may make: C's batch calls apart when `together` has no lanes
        names = [f.matrix.function] + [t.function for _, t in f.rhs if isinstance(t, Call)]
        return names + ([f.together.function] if f.together is not None else [])
    if isinstance(f, CompositeSpec):
        return [s.call.function for s in f.steps + f.batch_steps if isinstance(s, Let)]
    return []


def _check_acyclic(functions: dict) -> None:
    """SpecError when functions call each other in a cycle (A calls B calls A)."""
    state: dict[str, int] = {}            # 1: on the current path, 2: done

    def visit(name: str, path: tuple[str, ...]) -> None:
        if state.get(name) == 2 or name not in functions:
            return
        if state.get(name) == 1:
            raise SpecError(f"functions call each other in a cycle: {' -> '.join(path + (name,))}")
        state[name] = 1
        for c in callees(functions[name]):
            visit(c, path + (name,))
        state[name] = 2
    for name in functions:
        visit(name, ())


def needed_locals(f: FunctionSpec, exprs=None, pairs=None) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """The `pairs` (default: locals) of `f` that `exprs` (default: its output) reach,
    in definition order."""
    exprs = f.entries if exprs is None else exprs
    pairs = f.locals if pairs is None else pairs
    used = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
    keep = []
    for sym, expr in reversed(pairs):
        if sym in used:
            keep.append((sym, expr))
            used |= expr.free_symbols
    return tuple(reversed(keep))
