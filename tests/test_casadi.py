"""The CasADi backend: casadi.Functions with the numpy module's values, differentiated
by CasADi into the generated derivatives, callable with MX, mapped over batches and
embedded in casadi.Opti."""

from __future__ import annotations

import inspect
import subprocess
import sys

import numpy as np
import pytest

casadi = pytest.importorskip("casadi")

from eomgen import codegen  # noqa: E402
from eomgen import load_robot  # noqa: E402
from tests.conftest import REPO, rel, states  # noqa: E402
from tests.conftest import CASES, as_tuple as _tuple, call_arguments as _arguments  # noqa: E402


def _numpy(values, shapes):
    return tuple(np.asarray(v.full()).reshape(s) for v, s in zip(_tuple(values), shapes))


@pytest.mark.parametrize("name, symbolic", CASES)
def test_every_function_equals_numpy(fresh_module, name, symbolic):
    """At seeded states, one by one (DM in, DM out), every function equals the numpy
    backend to 1e-12 relative; the Functions' inputs and outputs are named as the numpy
    arguments and the manifest's results."""
    robot = load_robot(name)
    num, cas = fresh_module(name, "numpy", symbolic), fresh_module(name, "casadi", symbolic)
    assert cas.backend == "casadi" and cas.n == num.n and cas.__all__ == num.__all__
    for k, fname in enumerate(f for f in num.__all__ if callable(getattr(num, f))):
        f = getattr(cas, fname)
        assert isinstance(f, casadi.Function), fname
        assert f.name_in() == [p.name for p in inspect.signature(getattr(num, fname)).parameters.values()
                               if p.kind is p.POSITIONAL_OR_KEYWORD]
        args = _arguments(robot, num, getattr(num, fname), seed=k, count=3)
        for i in range(3):
            one = [a[i] if a.ndim == 2 else a for a in args]
            want = _tuple(getattr(num, fname)(*one))
            got = _numpy(f(*one), cas.shapes[fname])
            assert [w.shape for w in want] == [g.shape for g in got], fname
            assert all(rel(g, w) < 1e-12 for g, w in zip(got, want)), fname


@pytest.mark.parametrize("name", ["planar3r", pytest.param("puma560", marks=pytest.mark.slow)])
def test_casadi_jacobian_equals_the_generated_derivatives(fresh_module, name):
    """CasADi's own differentiation of the SX program of inverse_dynamics (and of
    forward_dynamics, through the unrolled LDL^T) against the generated derivatives."""
    robot = load_robot(name)
    cas, num = fresh_module(name, "casadi"), fresh_module(name, "numpy")
    n = robot.n
    q, qd, qdd = (casadi.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    tau = cas.inverse_dynamics(q, qd, qdd)
    jac = casadi.Function("dtau", [q, qd, qdd], [casadi.jacobian(tau, q), casadi.jacobian(tau, qd)])
    x, v, a = (s[0] for s in states(robot, count=1, seed=4))
    got = [g.full() for g in jac(x, v, a)]
    want = num.inverse_dynamics_derivatives(x, v, a)
    assert rel(got[0], want[0]) < 1e-10 and rel(got[1], want[1]) < 1e-10
    t = num.inverse_dynamics(x, v, a)
    tt = casadi.SX.sym("tau", n)
    qdd_ = cas.forward_dynamics(q, qd, tt)
    jf = casadi.Function("jf", [q, qd, tt], [casadi.jacobian(qdd_, casadi.vertcat(q, qd, tt))])
    X, Y, Z = num.forward_dynamics_derivatives(x, v, t)
    assert rel(jf(x, v, t).full(), np.hstack([X, Y, Z])) < 1e-9


def test_mx_map_and_symbolic_params(fresh_module):
    """MX arguments build a graph that evaluates to the numbers; f.map(N) is the batch;
    with --symbolic-inertia the parameters are an input like any other."""
    robot = load_robot("planar3r")
    cas, num = fresh_module("planar3r", "casadi"), fresh_module("planar3r", "numpy")
    q, qd, qdd = states(robot, count=5, seed=12)
    x = casadi.MX.sym("x", 3)
    graph = casadi.Function("g", [x], [cas.M(x) @ x + cas.gravity(x)])
    assert rel(graph(q[0]).full().ravel(), num.M(q[0]) @ q[0] + num.gravity(q[0])) < 1e-12
    mapped = cas.inverse_dynamics.map(5)(q.T, qd.T, qdd.T).full().T     # states as columns
    assert rel(mapped, num.inverse_dynamics(q, qd, qdd)) < 1e-12
    sym = fresh_module("planar3r", "casadi", symbolic=True)
    assert sym.M.name_in() == ["q", "params"]
    num_sym = fresh_module("planar3r", "numpy", symbolic=True)
    pi = np.linspace(0.5, 1.5, len(num_sym.param_names))
    assert rel(sym.M(q[1], pi).full(), num_sym.M(q[1], pi)) < 1e-12


def test_embedded_in_opti(fresh_module):
    """casadi.Opti with IPOPT, inverse_dynamics as its equality constraint, finds the
    forward dynamics that the numpy backend computes by elimination."""
    robot = load_robot("planar3r")
    cas, num = fresh_module("planar3r", "casadi"), fresh_module("planar3r", "numpy")
    q, qd, tau = (s[0] for s in states(robot, count=1, seed=13))
    opti = casadi.Opti()
    qdd = opti.variable(3)
    opti.minimize(casadi.sumsqr(qdd))
    opti.subject_to(cas.inverse_dynamics(q, qd, qdd) == tau)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    sol = opti.solve()
    assert rel(sol.value(qdd), num.forward_dynamics(q, qd, tau)) < 1e-8


def test_singular_M_gives_nan(fresh_module):
    cas = fresh_module("planar3r", "casadi", symbolic=True)
    q = np.array([0.1, 0.2, 0.3])
    assert np.all(np.isnan(cas.forward_dynamics(q, q, q, np.zeros(len(cas.param_names))).full()))


def test_cli_generates_and_checks_the_named_backends(tmp_path):
    run = [sys.executable, "-m", "eomgen"]
    out = subprocess.run(run + ["check", "planar2r", "--backend", "casadi", "--backend", "jax",
                                "--no-pinocchio", "-q"], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "planar2r (casadi):" in out.stdout and "planar2r (jax):" in out.stdout
    assert "planar2r (numpy)" not in out.stdout
    bad = subprocess.run(run + ["generate", "planar2r", "--backend", "c,fortran", "-o",
                                str(tmp_path)], cwd=REPO, capture_output=True, text=True)
    assert bad.returncode == 2 and not list(tmp_path.iterdir())
    assert bad.stderr.strip().count("\n") == 0 and "unknown backend 'fortran'" in bad.stderr
    ok = subprocess.run(run + ["generate", "planar2r", "--backend", "casadi", "-o", str(tmp_path),
                               "-q"], cwd=REPO, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert sorted(p.name for p in (tmp_path / "planar2r").iterdir()) == [
        "__init__.py", "manifest.json", "planar2r.py", "planar2r_casadi.py"]
    assert codegen.load(tmp_path / "planar2r", backend="casadi").M.n_in() == 1


@pytest.mark.parametrize("backend", ["casadi", "jax"])
def test_compile_model_with_an_optional_backend(backend):
    pytest.importorskip(backend)
    from eomgen.derive.export import compile_model
    from eomgen.derive.model import derive_model
    gen = compile_model(derive_model(load_robot("planar2r")), backend)
    assert gen.backend == backend and gen.n == 2
    M = gen.M(np.array([0.3, -0.2]))
    assert np.shape(M.full() if backend == "casadi" else M) == (2, 2)


def test_check_sees_nan_at_a_singular_M_as_singular(tmp_path):
    """JAX and CasADi give NaN where numpy raises: the check reads it as singular, so a
    massless last link passes as it does on numpy."""
    run = [sys.executable, "-m", "eomgen", "check", "tests/data/planar2r_symbolic.toml",
           "--param", "m2=0", "--param", "I2=0", "--states", "3", "--no-pinocchio", "-q",
           "--backend", "jax,casadi"]
    out = subprocess.run(run, cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.count("M singular") >= 2


def test_names_the_backends_use_are_reserved_and_unprintable_terms_refused():
    import sympy as sp
    from eomgen import TableError, robot_from_dict
    for name in ("jax", "casadi", "abs"):
        with pytest.raises(TableError, match="reserved"):
            robot_from_dict(name="x", links=[{"joint": "R", "a": name, "alpha": 0, "d": 0}])
    from eomgen.codegen import Argument, FunctionSpec, ModuleSpec, Output, emit_casadi, emit_jax
    from eomgen.codegen.ir import SpecError
    x = sp.Symbol("x1", real=True)
    q = Argument("q", (x,))

    def module(expr, out="out", fname="f"):
        f = FunctionSpec(fname, "", (q,), Output((), (expr,), name=out))
        return ModuleSpec("m", (), (), (f,), ())
    for emit in (emit_casadi, emit_jax):
        with pytest.raises(SpecError, match="cannot print Max"):
            emit(module(sp.Max(x, 1)))
    with pytest.raises(SpecError, match="distinct input and output names"):
        emit_casadi(module(x, out="q"))
    with pytest.raises(SpecError, match="not a name CasADi accepts"):
        emit_casadi(module(x, fname="jac"))
