"""The intermediate representation's functions with several outputs and composites:
what `validate` refuses, and the C's promise that outputs may overlap inputs."""

from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pytest
import sympy as sp

from eomgen import codegen
from eomgen.codegen import (IDENTITY, ZERO, Argument, Call, CompositeSpec, Contract, Factor,
                     FunctionSpec, Let, ModuleSpec, Output, Result, Solve)
from eomgen.codegen.build import compiler
from eomgen.codegen.ir import SpecError, validate

x1, x2 = sp.symbols("x1 x2", real=True)
X = Argument("x", (x1, x2))
MATRIX = FunctionSpec("A", "", (X,), Output.from_matrix(sp.Matrix([[2 + x1 ** 2, x2],
                                                                    [x2, 3.0]]), (2, 2)))
PAIR = FunctionSpec("pair", "", (X,), (Output.from_matrix(sp.Matrix([x1 + x2, x1 * x2]), (2,),
                                                         name="s"),
                                       Output.from_matrix(x1 - x2, (), name="d")))


def _module(*functions):
    return ModuleSpec("m", ("test",), (("n", 2),), (MATRIX, PAIR) + functions)


def _c_library(spec, tmp_path, opt="-O2"):
    """The module's C (emitted as codegen writes it) built into a shared library, loaded."""
    import importlib
    from eomgen.codegen.lower import lower_module
    emit_c = importlib.import_module("eomgen.codegen.emit_c")     # the module, not the function
    for name, text in emit_c.emit_c(spec, lower_module(spec)).items():
        (tmp_path / name).write_text(text)
    lib = tmp_path / "m.so"
    subprocess.run([compiler()[0], "-std=c99", opt, "-shared", "-fPIC", str(tmp_path / "m.c"),
                    "-o", str(lib), "-lm"], check=True)
    return ctypes.CDLL(str(lib))


def _composite(steps, outputs, name="solved"):
    return CompositeSpec(name, "", (X,), steps, outputs)


GOOD_STEPS = (Let(("a",), Call("A", ("x",))), Factor("a"), Solve("ai", "a", ((1, IDENTITY),)),
              Solve("y", "a", ((1, "x"),)))


def test_a_valid_module_validates():
    validate(_module(_composite(GOOD_STEPS, (Result("inv", (2, 2), (("ai",),)),
                                            Result("big", (4, 4), ((ZERO, IDENTITY),
                                                                   ("ai", ZERO))),
                                            Result("yy", (2,), (("y",),))))))


@pytest.mark.parametrize("steps, outputs, message", [
    ((Let(("a",), Call("A", ("x",))), Factor("a"), Let(("b",), Call("A", ("a",)))),
     (Result("o", (2, 2), (("b",),)),), "factored matrix"),
    ((Let(("a",), Call("A", ("x",))), Solve("y", "a", ((1, "x"),))),
     (Result("o", (2,), (("y",),)),), "not factored"),
    ((Let(("s", "d"), Call("pair", ("x",))), Let(("a",), Call("A", ("x",))), Factor("a"),
      Solve("y", "a", ((1, "d"),))), (Result("o", (2,), (("y",),)),), "right-hand side"),
    ((Let(("a",), Call("A", ("x",))),), (Result("o", (3, 3), (("a",), (ZERO,))),), "blocks"),
    ((Let(("a",), Call("A", ("x",))),), (Result("a", (2, 2), (("a",),)),), "name of a value"),
    ((Let(("s",), Call("pair", ("x",))),), (Result("o", (2,), (("s",),)),), "2 results"),
    ((Let(("a",), Call("nowhere", ("x",))),), (Result("o", (2, 2), (("a",),)),), "unknown"),
    ((Let(("a",), Call("A", ("x",))), Contract("c", "a", "x")), (Result("o", (2, 2), (("c",),)),),
     "contracts shapes"),
])
def test_validate_refuses(steps, outputs, message):
    with pytest.raises(SpecError, match=message):
        validate(_module(_composite(steps, outputs)))


def test_validate_refuses_cycles_and_bad_output_names():
    a = _composite((Let(("b",), Call("b", ("x",))),), (Result("o", (2, 2), (("b",),)),), "a")
    b = _composite((Let(("a",), Call("a", ("x",))),), (Result("o", (2, 2), (("a",),)),), "b")
    with pytest.raises(SpecError, match="cycle"):
        validate(_module(a, b))
    bad = FunctionSpec("f", "", (X,), (Output.from_matrix(x1, (), name="t3_"),
                                       Output.from_matrix(x2, (), name="u")))
    with pytest.raises(SpecError, match="plain identifier"):
        validate(_module(bad))
    many = FunctionSpec("f", "", (X,), tuple(Output.from_matrix(x1, (), name=f"o{k}")
                                             for k in range(6)))
    with pytest.raises(SpecError, match="at most 5"):
        validate(_module(many))
    deep = FunctionSpec("f", "", (X,), (Output((1, 1, 1, 1), (x1,), name="o"),))
    with pytest.raises(SpecError, match="4 axes, at most 3"):
        validate(_module(deep))


def test_validate_refuses_a_type_of_no_constant_and_one_that_is_not_plain():
    import dataclasses
    good = dataclasses.replace(_module(), constant_types=(("n", "int"),))
    validate(good)
    with pytest.raises(SpecError, match="not a constant"):
        validate(dataclasses.replace(good, constant_types=(("m", "int"),)))
    with pytest.raises(SpecError, match="not a plain annotation"):
        validate(dataclasses.replace(good, constant_types=(("n", "int = 3\nimport os"),)))


@pytest.mark.parametrize("name", ["lambda", "_x", "x_", "a b", "x;y", "\u00e4", ""])
def test_validate_refuses_names_that_are_not_plain(name):
    """Function and argument names are pasted into every backend as identifiers."""
    y = Argument(name, (x1, x2))
    with pytest.raises(SpecError, match="argument name .* not a plain identifier"):
        validate(_module(FunctionSpec("f", "", (y,), Output.from_matrix(x1, ()))))
    with pytest.raises(SpecError, match="function name .* not a plain identifier"):
        validate(_module(FunctionSpec(name, "", (X,), Output.from_matrix(x1, ()))))


@pytest.mark.parametrize("name", ["out", "threads", "numpy", "math", "shape", "len", "float",
                                  "jax", "casadi", "dtype"])
def test_validate_refuses_an_argument_named_as_the_python_code(name):
    """An argument named as a keyword of the generated API, a module the Python backends
    import, one of their glue locals or a builtin would shadow it (or repeat `out`)."""
    y = Argument(name, (x1, x2))
    with pytest.raises(SpecError, match=f"argument name '{name}' is a name the generated code"):
        validate(_module(FunctionSpec("f", "", (y,), Output.from_matrix(x1 * x2, ()))))


@pytest.mark.parametrize("name", ["m", "double", "t1", "x0", "count", "sin", "status", "size_t",
                                  "eomgen_sin", "EOMGEN_LANE_LOOP", "m_f", "M_N", "xr"])
def test_c_refuses_an_argument_named_as_its_own_code(name, tmp_path):
    """An argument named as a C keyword, a <math.h> function, a local of the solves
    and composites, a function or constant of the module (m_..., M_...) or a shared
    helper (eomgen_..., EOMGEN_...) would not compile or would shadow it: the C emitter
    says so, numpy takes it."""
    y = Argument(name, (x1, x2))
    spec = _module(FunctionSpec("f", "", (y,), Output.from_matrix(x1 * x2, ())))
    with pytest.raises(SpecError, match=f"argument name '{name}' is a name the C code uses"):
        codegen.generate(spec, tmp_path / "c", meta={}, backend="c")
    folder, _ = codegen.generate(spec, tmp_path / "numpy", meta={}, backend="numpy")
    assert codegen.load(folder, backend="numpy").f([2.0, 3.0]) == 6.0


def test_numpy_returns_a_tuple_and_copies_a_value_returned_twice(tmp_path):
    spec = _module(_composite(GOOD_STEPS, (Result("p", (2, 2), (("ai",),)),
                                           Result("q", (2, 2), (("ai",),)))))
    folder, _ = codegen.generate(spec, tmp_path, meta={}, backend="numpy")
    m = codegen.load(folder, backend="numpy")
    s, d = m.pair([1.0, 2.0])
    assert np.array_equal(s, [3.0, 2.0]) and d == -1.0
    p, q = m.solved([1.0, 2.0])
    A = m.A([1.0, 2.0])
    assert np.allclose(p @ A, np.eye(2)) and p is not q and np.array_equal(p, q)


@pytest.mark.skipif(compiler() is None, reason="no C compiler")
def test_c_outputs_may_overlap_the_inputs(tmp_path):
    """forward_dynamics and a composite called with out = the memory of an argument give
    the numbers of separate buffers (every input is read before an output is written)."""
    from eomgen import robot_from_dict
    from eomgen.derive.export import generate
    from eomgen.derive.model import derive_model
    arm = robot_from_dict(name="arm", gravity=[0, -9.81, 0], links=[
        dict(joint="R", a=0.5, alpha=0, d=0, mass=2.0),
        dict(joint="R", a=0.4, alpha=0, d=0, mass=1.0)])
    folder, _ = generate(arm, tmp_path / "gen", model=derive_model(arm, derivatives=True))
    lib = tmp_path / "arm.so"
    subprocess.run([compiler()[0], "-std=c99", "-O1", "-shared", "-fPIC", str(folder / "arm.c"),
                    "-o", str(lib), "-lm"], check=True)
    c = ctypes.CDLL(str(lib))
    P = ctypes.POINTER(ctypes.c_double)

    def buf(values):
        return (ctypes.c_double * len(values))(*values)
    q, qd, tau = [0.3, -0.7], [0.5, 1.1], [1.0, -2.0]
    ref = buf([0.0, 0.0])
    assert c.arm_forward_dynamics(buf(q), buf(qd), buf(tau), ref) == 0
    for which in range(3):                       # out over q, qd, then tau
        args = [buf(q), buf(qd), buf(tau)]
        assert c.arm_forward_dynamics(*args, ctypes.cast(args[which], P)) == 0
        assert list(args[which]) == list(ref)
    outs = [buf([0.0] * 4) for _ in range(3)]
    assert c.arm_forward_dynamics_derivatives(buf(q), buf(qd), buf(tau), *outs) == 0
    want = [list(o) for o in outs]
    assert all(any(v != 0.0 for v in w) for w in want)
    for which in range(3):                       # each output over q, qd, then tau
        for slot in range(3):
            args = [buf(v) for v in (q, qd, tau)]
            args[which] = buf((q, qd, tau)[which] + [0.0, 0.0])   # room for 4 doubles
            results = [buf([0.0] * 4) for _ in range(3)]
            results[slot] = args[which]
            assert c.arm_forward_dynamics_derivatives(*args, *results) == 0
            assert [list(r) for r in results] == want, (which, slot)


@pytest.mark.skipif(compiler() is None, reason="no C compiler")
def test_c_a_value_solved_before_an_argument_is_read_again_is_not_computed_in_out(tmp_path):
    """A composite whose output y is solved before a later Solve reads the argument x: y is
    not computed in its out (which may be x's memory), in the single-state function and
    in the batch. (Only calls were counted as reading arguments once.)"""
    late = _composite((Let(("a",), Call("A", ("x",))), Factor("a"),
                       Solve("y", "a", ((1, IDENTITY),)), Solve("z", "a", ((1, "x"),))),
                      (Result("yy", (2, 2), (("y",),)), Result("zz", (2,), (("z",),))),
                      name="late")
    c = _c_library(_module(late), tmp_path, "-O1")
    x = np.array([0.3, -0.7])
    A = np.array([[2 + x[0] ** 2, x[1]], [x[1], 3.0]])
    for call in (lambda *a: c.m_late(*a), lambda *a: c.m_late_batch(ctypes.c_size_t(1), *a)):
        big = np.zeros(4)
        big[:2] = x                                # yy over x's memory
        zz = np.zeros(2)
        assert call(big.ctypes.data_as(ctypes.c_void_p), big.ctypes.data_as(ctypes.c_void_p),
                    zz.ctypes.data_as(ctypes.c_void_p)) == 0
        assert np.allclose(big.reshape(2, 2), np.linalg.inv(A), rtol=1e-14)
        assert np.allclose(zz, np.linalg.solve(A, x), rtol=1e-14)


def test_a_solve_with_its_terms_from_one_call(tmp_path):
    """SolveSpec.together: the matrix and the right-hand side's Call terms from one
    multi-output function (forward_dynamics from dynamics) give the numbers of the
    separate calls, in numpy and C, one state and a batch; validate refuses a call of
    the wrong shapes."""
    from eomgen.codegen import SolveSpec
    h = FunctionSpec("h", "", (X,), Output.from_matrix(sp.Matrix([x1 * x2, x2 - 1]), (2,)))
    both = FunctionSpec("both", "", (X,), (
        Output.from_matrix(sp.Matrix([[2 + x1 ** 2, x2], [x2, 3.0]]), (2, 2), name="A"),
        Output.from_matrix(sp.Matrix([x1 * x2, x2 - 1]), (2,), name="h")))
    rhs = ((1, "x"), (-1, Call("h", ("x",))))
    apart = SolveSpec("apart", "", (X,), Call("A", ("x",)), rhs, (2,))
    fused = SolveSpec("fused", "", (X,), Call("A", ("x",)), rhs, (2,), together=Call("both", ("x",)))
    spec = ModuleSpec("m", ("test",), (("n", 2),), (MATRIX, h, both, apart, fused))
    validate(spec)
    with pytest.raises(SpecError, match="returns shapes"):
        validate(ModuleSpec("m", ("test",), (("n", 2),), (MATRIX, h, PAIR, SolveSpec(
            "bad", "", (X,), Call("A", ("x",)), rhs, (2,), together=Call("pair", ("x",))))))
    folder, _ = codegen.generate(spec, tmp_path, meta={}, backend="all")
    xs = np.random.default_rng(84).normal(size=(9, 2))
    want = [np.linalg.solve([[2 + a * a, b], [b, 3.0]], [a - a * b, b - (b - 1)]) for a, b in xs]
    for backend in ("numpy", "c"):
        m = codegen.load(folder, backend=backend)
        assert np.allclose(m.fused(xs), want, rtol=1e-13, atol=0)
        assert np.allclose(m.fused(xs[0]), want[0], rtol=1e-13, atol=0)
        assert np.allclose(m.fused(xs), m.apart(xs), rtol=1e-14, atol=0)
    text = (folder / "m.c").read_text()
    assert "m_both(x, A, t1);" in text and "m_both_batch(" in text


def test_a_solve_batch_calls_apart_when_only_the_parts_run_in_lanes(tmp_path, monkeypatch):
    """A `together` function over LANE_MAX_OPS has no lane loop; the batch then takes the
    matrix and the terms from their own (laned) batches, the single state from `together`
    (as for the Panda's dynamics, 1 235 operations against M's 469 and h's 780, when
    LANE_MAX_OPS was 1 100)."""
    import importlib
    from eomgen.codegen import SolveSpec
    from eomgen.codegen.lower import lower_module
    emit_c = importlib.import_module("eomgen.codegen.emit_c")     # the module, not the function
    h = FunctionSpec("h", "", (X,), Output.from_matrix(sp.Matrix([x1 * x2, x2 - 1]), (2,)))
    both = FunctionSpec("both", "", (X,), (
        Output.from_matrix(sp.Matrix([[2 + x1 ** 2, x2], [x2, 3.0]]), (2, 2), name="A"),
        Output.from_matrix(sp.Matrix([x1 * x2, x2 - 1]), (2,), name="h")))
    fused = SolveSpec("fused", "", (X,), Call("A", ("x",)), ((1, "x"), (-1, Call("h", ("x",)))),
                      (2,), together=Call("both", ("x",)))
    spec = ModuleSpec("m", ("test",), (("n", 2),), (MATRIX, h, both, fused))
    ops = {k: lf.ops.total for k, lf in lower_module(spec).items()}
    assert ops["both"] > max(ops["A"], ops["h"])
    monkeypatch.setattr(emit_c, "LANE_MAX_OPS", max(ops["A"], ops["h"]))
    files = emit_c.emit_c(spec, lower_module(spec))
    text = files["m.c"]
    batch = text[text.index("int m_fused_batch("):]
    assert "m_A_batch((size_t)m" in batch and "m_h_batch((size_t)m" in batch
    assert "m_both_batch" not in batch
    assert "m_both(x, A, t1);" in text
    if compiler() is None:
        return
    for name, source in files.items():             # and it computes the solve
        (tmp_path / name).write_text(source)
    lib = tmp_path / "m.so"
    subprocess.run([compiler()[0], "-std=c99", "-O1", "-shared", "-fPIC", str(tmp_path / "m.c"),
                    "-o", str(lib), "-lm"], check=True)
    c = ctypes.CDLL(str(lib))
    count = 2 * emit_c.LANES + 3                   # two blocks and a tail
    xs = np.random.default_rng(85).normal(size=(count, 2))
    want = [np.linalg.solve([[2 + a * a, b], [b, 3.0]], [a - a * b, b - (b - 1)]) for a, b in xs]
    got = np.zeros((count, 2))
    assert c.m_fused_batch(ctypes.c_size_t(count), xs.ctypes.data_as(ctypes.c_void_p),
                           got.ctypes.data_as(ctypes.c_void_p)) == 0
    assert np.allclose(got, want, rtol=1e-13, atol=0)


def test_a_together_call_of_the_matrix_alone_in_every_python_backend(tmp_path):
    """`together` may return the matrix only (no Call term): CasADi's wrapper returns a
    tuple of one, which must be unpacked (a review found the module failing at import)."""
    from eomgen.codegen import SolveSpec
    casadi = pytest.importorskip("casadi")
    s = SolveSpec("s", "", (X,), Call("A", ("x",)), ((1, "x"),), (2,), together=Call("A", ("x",)))
    spec = ModuleSpec("m", ("test",), (("n", 2),), (MATRIX, s))
    validate(spec)
    folder, _ = codegen.generate(spec, tmp_path, meta={}, backend="numpy,casadi")
    want = np.linalg.solve([[2 + 0.09, -0.4], [-0.4, 3.0]], [0.3, -0.4])
    assert np.allclose(codegen.load(folder, backend="numpy").s([0.3, -0.4]), want, rtol=1e-14)
    got = codegen.load(folder, backend="casadi").s(casadi.DM([0.3, -0.4]))
    assert np.allclose(np.array(got).ravel(), want, rtol=1e-14)


def test_validate_refuses_constants_that_are_not_finite():
    """inf or nan in an output or a local (a derivation whose constants overflowed)
    has no number to print in any backend."""
    t = sp.Symbol("t")
    for bad in (sp.oo, sp.Float(float("inf")), sp.nan, sp.zoo, sp.Float("1e400"),
                sp.Integer(10) ** 400, sp.Rational(1, 10 ** 400) * sp.Integer(10) ** 800):
        with pytest.raises(SpecError, match="has a constant that is not finite"):
            validate(_module(FunctionSpec("f", "", (X,), Output.from_matrix(x1 * bad, ()))))
        with pytest.raises(SpecError, match="local t has a constant that is not finite"):
            validate(_module(FunctionSpec("f", "", (X,), Output.from_matrix(t + x1, ()),
                                          definitions=((t, x2 * bad),))))
        # the same local name, finite in one function and not in the next
        good = FunctionSpec("g", "", (X,), Output.from_matrix(t + x1, ()), definitions=((t, x2),))
        with pytest.raises(SpecError, match="f: local t has a constant that is not finite"):
            validate(_module(good, FunctionSpec("f", "", (X,), Output.from_matrix(t + x1, ()),
                                                definitions=((t, x2 * bad),))))
    validate(_module(FunctionSpec("f", "", (X,), Output.from_matrix(x1 * sp.Float("1e300"), ()))))


def test_c_refuses_a_symbol_named_as_its_own_code(tmp_path):
    """A symbol of an argument is a local of the C that reads it: a macro of <float.h>,
    a helper of the module or a name of the module's own would break the build."""
    for name in ("DBL_MAX", "FLT_EVAL_METHOD", "EOMGEN_ROUND", "eomgen_sin", "m_A", "m_A_batch",
                 "M_N", "EOMGEN_M_H"):
        y = Argument("y", (sp.Symbol(name), x2))
        spec = _module(FunctionSpec("f", "", (y,), Output.from_matrix(sp.Symbol(name) * x2, ())))
        with pytest.raises(SpecError, match=f"symbol '{name}' of argument 'y' is a name the C"):
            codegen.generate(spec, tmp_path / name, meta={}, backend="c")


@pytest.mark.parametrize("module", ["eomgen", "EOMGEN", "eomgen_x"])
def test_c_refuses_a_module_named_as_its_helpers(module, tmp_path):
    """A module named eomgen would define eomgen_<function> and EOMGEN_<CONSTANT>: the
    names of the C code's own helpers and macros (eomgen_rows_2_4, EOMGEN_ROWS)."""
    spec = ModuleSpec(module, ("test",), (("rows", 2),), (MATRIX, PAIR))
    with pytest.raises(SpecError, match=f"module name '{module}': the C code's own helpers"):
        codegen.generate(spec, tmp_path / "out", meta={}, backend="c")


@pytest.mark.skipif(compiler() is None, reason="no C compiler")
def test_c_solves_a_right_hand_side_of_several_terms_and_odd_width(tmp_path):
    """Solves of several columns whose right-hand side mixes a value, a negated value and
    the identity, 2 and 3 columns wide (padded to 4): numpy's solve, single state and
    batch (one state singular: -1, NaN in its slot, the others unaffected)."""
    B = FunctionSpec("B", "", (X,), Output.from_matrix(sp.Matrix([[x1, 1.5], [x1 * x2, -x2]]),
                                                      (2, 2)))
    W = FunctionSpec("W", "", (X,), Output.from_matrix(sp.Matrix([[1.0, x2, x1 - x2],
                                                                  [x1, 2.0, -0.5]]), (2, 3)))
    f = _composite((Let(("a",), Call("A", ("x",))), Let(("b",), Call("B", ("x",))),
                    Let(("w",), Call("W", ("x",))), Factor("a"),
                    Solve("y", "a", ((-1, "b"), (1, IDENTITY))),
                    Solve("z", "a", ((-1, "w"),))),
                   (Result("yy", (2, 2), (("y",),)), Result("zz", (2, 3), (("z",),))), name="mixed")
    c = _c_library(_module(B, W, f), tmp_path)
    # A = [[2 + x1^2, x2], [x2, 3]] is singular at x1 = 0, x2 = sqrt(6)
    xs = np.array([[0.3, -0.7], [0.0, np.sqrt(6.0)], [1.2, 0.4], [-0.5, 2.0], [2.0, 1.0]])
    ptr = lambda a: a.ctypes.data_as(ctypes.c_void_p)    # noqa: E731
    yy, zz = np.full((5, 2, 2), 7.0), np.full((5, 2, 3), 7.0)
    assert c.m_mixed_batch(ctypes.c_size_t(5), ptr(xs), ptr(yy), ptr(zz)) == -1
    for k, (u, v) in enumerate(xs):
        if k == 1:
            assert np.isnan(yy[k]).all() and np.isnan(zz[k]).all()
            continue
        A = np.array([[2 + u ** 2, v], [v, 3.0]])
        Bk = np.array([[u, 1.5], [u * v, -v]])
        Wk = np.array([[1.0, v, u - v], [u, 2.0, -0.5]])
        assert np.allclose(yy[k], np.linalg.solve(A, np.eye(2) - Bk), rtol=1e-14, atol=1e-15)
        assert np.allclose(zz[k], np.linalg.solve(A, -Wk), rtol=1e-14, atol=1e-15)
        y1, z1 = np.full((2, 2), 7.0), np.full((2, 3), 7.0)
        assert c.m_mixed(ptr(xs[k]), ptr(y1), ptr(z1)) == 0
        assert np.array_equal(y1, yy[k]) and np.array_equal(z1, zz[k])


def test_c_takes_arguments_that_merely_start_as_the_module(tmp_path):
    """Only the module's actual names clash: a robot named `base` keeps its argument
    base_params, one named pb1 the base-parameter symbols _pb1 (C: pb1_)."""
    from eomgen.codegen.lower import lower_module
    for module, symbol in (("base", sp.Symbol("_pb1")), ("pb1", sp.Symbol("_pb1"))):
        y = Argument("base_params", (symbol, x2))
        spec = ModuleSpec(module, ("test",), (("n", 2),),
                          (FunctionSpec("f", "", (y,), Output.from_matrix(symbol * x2, ())),))
        files = codegen.emit_c(spec, lower_module(spec))
        assert f"{module}_f(const double *base_params" in files[f"{module}.c"]


@pytest.mark.skipif(compiler() is None, reason="no C compiler")
def test_c_solves_of_several_columns_share_one_substitution_per_size(tmp_path):
    """Two composites that each solve for a 2 x 2 inverse: the module defines the row
    substitution for that size once (called by both, single state and batch), and a
    module with no such solve defines none; the inverses are numpy's."""
    import importlib
    from eomgen.codegen.lower import lower_module
    emit_c = importlib.import_module("eomgen.codegen.emit_c")     # the module, not the function
    inverses = [_composite((Let(("a",), Call("A", ("x",))), Factor("a"),
                            Solve("ai", "a", ((1, IDENTITY),))),
                           (Result("inv", (2, 2), (("ai",),)),), name=name)
                for name in ("first", "second")]
    spec = _module(*inverses)
    text = emit_c.emit_c(spec, lower_module(spec))["m.c"]
    assert text.count("EOMGEN_ROWS eomgen_rows_2_4(") == 1
    assert text.count("eomgen_rows_2_4(a_") >= 4     # a_ and, per state, a_s
    plain = _module(_composite(GOOD_STEPS[:2] + GOOD_STEPS[3:], (Result("yy", (2,), (("y",),)),)))
    assert "eomgen_rows" not in emit_c.emit_c(plain, lower_module(plain))["m.c"]
    (tmp_path / "m.c").write_text(text)
    (tmp_path / "m.h").write_text(emit_c.emit_c(spec, lower_module(spec))["m.h"])
    lib = tmp_path / "m.so"
    subprocess.run([compiler()[0], "-std=c99", "-O2", "-shared", "-fPIC", str(tmp_path / "m.c"),
                    "-o", str(lib), "-lm"], check=True)
    c = ctypes.CDLL(str(lib))
    xs = np.array([[0.3, -0.7], [1.2, 0.4], [-0.5, 2.0]])
    for name in ("first", "second"):
        out = np.full((3, 2, 2), 7.0)
        assert getattr(c, f"m_{name}_batch")(ctypes.c_size_t(3), xs.ctypes.data_as(ctypes.c_void_p),
                                             out.ctypes.data_as(ctypes.c_void_p)) == 0
        one = np.full((2, 2), 7.0)
        assert getattr(c, f"m_{name}")(xs[1].ctypes.data_as(ctypes.c_void_p),
                                       one.ctypes.data_as(ctypes.c_void_p)) == 0
        for k, x in enumerate(xs):
            A = np.array([[2 + x[0] ** 2, x[1]], [x[1], 3.0]])
            assert np.allclose(out[k], np.linalg.inv(A), rtol=1e-14, atol=0)
        assert np.array_equal(one, out[1])


TENSOR = FunctionSpec("T", "", (X,), (Output((2, 2, 2), (x1, sp.Float(2.0), x2, x1 * x2,
                                                         sp.Float(1.5), -x1, x2 ** 2,
                                                         sp.Float(3.0)), name="t"),))


def test_a_contraction_in_every_backend(tmp_path):
    """Contract: c[i, k] = sum_j T[i, j, k] x[j] of a three-axis value (a public output of
    three axes too), numpy, C (one state, a batch, out=), JAX and CasADi where installed,
    against numpy's einsum of T."""
    f = _composite((Let(("t",), Call("T", ("x",))), Contract("c", "t", "x")),
                   (Result("out", (2, 2), (("c",),)),), name="tx")
    spec = _module(TENSOR, f)
    validate(spec)
    backends = ["numpy", "c"] + [b for b, m in (("jax", "jax"), ("casadi", "casadi"))
                                 if __import__("importlib").util.find_spec(m)]
    folder, _ = codegen.generate(spec, tmp_path, meta={}, backend=",".join(backends))
    xs = np.array([[0.3, -0.7], [1.2, 0.4], [-0.5, 2.0]])
    want_t = np.array([[[[u, 2.0], [v, u * v]], [[1.5, -u], [v * v, 3.0]]] for u, v in xs])
    want = np.einsum("nijk,nj->nik", want_t, xs)
    for backend in backends:
        m = codegen.load(folder, backend=backend)
        if backend == "jax":
            import jax
            jax.config.update("jax_enable_x64", True)      # as tests/test_jax.py does
        if backend == "casadi":
            import casadi
            for k, x in enumerate(xs):
                got = np.array(m.tx(casadi.DM(x)))
                assert np.allclose(got, want[k], rtol=1e-14, atol=1e-15), backend
                t = np.array(m.T(casadi.DM(x))).reshape(2, 2, 2)   # r x (m c): [i, j c + k]
                assert np.allclose(t, want_t[k], rtol=1e-14), backend
            continue
        assert np.allclose(np.asarray(m.T(xs)), want_t, rtol=1e-14), backend
        assert np.allclose(np.asarray(m.tx(xs)), want, rtol=1e-14, atol=1e-15), backend
        assert np.allclose(np.asarray(m.tx(xs[1])), want[1], rtol=1e-14, atol=1e-15), backend
        if backend == "c":
            out = np.full((3, 2, 2), 7.0)
            assert m.tx(xs, out=out) is out and np.allclose(out, want, rtol=1e-14, atol=1e-15)
            t = np.full((3, 2, 2, 2), 7.0)
            assert m.T(xs, out=t) is t and np.allclose(t, want_t, rtol=1e-14)


def test_batch_steps_run_in_the_c_batch_and_are_validated(tmp_path):
    """A composite's batch_steps are what the C batch entry point runs (here, on purpose,
    the solve of another matrix, so that the two paths can be told apart); its steps run
    for one state and in numpy. validate checks the batch_steps too."""
    import dataclasses
    A2 = FunctionSpec("A2", "", (X,), Output.from_matrix(sp.Matrix([[4 + x1 ** 2, x2],
                                                                    [x2, 3.0]]), (2, 2)))
    f = CompositeSpec("s", "", (X,), (Let(("a",), Call("A", ("x",))), Factor("a"),
                                      Solve("y", "a", ((1, "x"),))),
                      (Result("out", (2,), (("y",),)),),
                      batch_steps=(Let(("a",), Call("A2", ("x",))), Factor("a"),
                                   Solve("y", "a", ((1, "x"),))))
    spec = _module(A2, f)
    validate(spec)
    bad = dataclasses.replace(f, batch_steps=(Let(("a",), Call("nowhere", ("x",))),))
    with pytest.raises(SpecError, match="unknown"):
        validate(_module(A2, bad))
    clash = dataclasses.replace(f, batch_steps=(Let(("out",), Call("A2", ("x",))), Factor("out"),
                                                Solve("y", "out", ((1, "x"),))))
    with pytest.raises(SpecError, match="name of a value"):
        validate(_module(A2, clash))
    folder, _ = codegen.generate(spec, tmp_path, meta={}, backend="numpy,c")
    c, py = codegen.load(folder, backend="c"), codegen.load(folder, backend="numpy")
    xs = np.array([[0.3, -0.7], [1.2, 0.4], [-0.5, 2.0]] * 4)      # 12 states: a lane block
    one = [np.linalg.solve([[2 + u * u, v], [v, 3.0]], [u, v]) for u, v in xs]
    two = [np.linalg.solve([[4 + u * u, v], [v, 3.0]], [u, v]) for u, v in xs]
    assert np.allclose(c.s(xs, threads=1), two, rtol=1e-14)
    assert np.allclose([c.s(x) for x in xs], one, rtol=1e-14)
    assert np.allclose(py.s(xs), one, rtol=1e-14)
