"""The C backend from Python (codegen.load(..., backend="c")): same API and numbers as
numpy and Pinocchio, argument checks, the build cache, and the no-compiler path."""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings

import numpy as np
import pytest

from eomgen import codegen
from eomgen.codegen import BuildError
from eomgen import load_robot
from tests.conftest import GENERATED, REPO, ZOO, rel, states

pytestmark = [pytest.mark.cc, pytest.mark.skipif(
    not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler on PATH")]


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("eomgen-cache")


@pytest.fixture(scope="session")
def c_module(cache):
    loaded = {}

    def get(name):
        if name not in loaded:
            loaded[name] = codegen.load(GENERATED / name, backend="c", cache=cache)
        return loaded[name]
    return get


def _calls(robot, q, qd, qdd, tau):
    return {
        "fk": (q,), "jacobian": (q,), "jacobian_dot": (q, qd), "M": (q,), "Mdot": (q, qd),
        "dTdq": (q, qd), "gravity": (q,), "coriolis": (q, qd), "friction": (qd,),
        "kinetic_energy": (q, qd), "potential_energy": (q,), "nonlinear_effects": (q, qd),
        "inverse_dynamics": (q, qd, qdd), "forward_dynamics": (q, qd, tau),
    }


@pytest.mark.parametrize("name", ZOO)
def test_c_matches_numpy(name, c_module, zoo_module):
    robot = load_robot(name)
    c, py = c_module(name), zoo_module(name)
    assert c.backend == "c" and py.backend == "numpy"
    assert (c.name, c.n, c.joint_types, c.convention, c.param_names) == \
        (py.name, py.n, py.joint_types, py.convention, py.param_names)
    assert sorted(c.__all__) == sorted(py.__all__)
    q, qd, qdd = states(robot, count=8, seed=21)
    tau = py.inverse_dynamics(q, qd, qdd) + 1.0
    for fn, args in _calls(robot, q, qd, qdd, tau).items():
        got_batch = getattr(c, fn)(*args)            # the batch entry point
        want_batch = getattr(py, fn)(*args)
        assert got_batch.shape == want_batch.shape, fn
        assert rel(got_batch, want_batch) < 1e-12, fn
        single = tuple(a[3] for a in args)
        got, want = getattr(c, fn)(*single), getattr(py, fn)(*single)
        assert got.shape == want.shape, fn
        assert rel(got, want) < 1e-12, fn


@pytest.mark.pinocchio
@pytest.mark.parametrize("name", ZOO)
def test_c_matches_pinocchio(name, c_module):
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.verify.numeric import NumericRobot
    from eomgen.derive.verify.pinocchio_model import build
    robot = load_robot(name)
    c = c_module(name)
    num = NumericRobot(robot)
    pm, data, _ = build(robot, {})
    q, qd, qdd = states(robot, count=5, seed=22)
    taus = c.inverse_dynamics(q, qd, qdd)            # batch
    for k in range(len(q)):
        M = pin.crba(pm, data, q[k])
        M = np.triu(M) + np.triu(M, 1).T + np.diag(num.armature)
        assert rel(c.M(q[k]), M) < 1e-10
        want = pin.rnea(pm, data, q[k], qd[k], qdd[k]) + num.armature * qdd[k] + num.friction(qd[k])
        assert rel(c.inverse_dynamics(q[k], qd[k], qdd[k]), want) < 1e-10
        assert rel(taus[k], want) < 1e-10
        assert rel(c.forward_dynamics(q[k], qd[k], want), qdd[k]) < 1e-9


def test_broadcasting_and_conversions(c_module, zoo_module):
    c, py = c_module("puma560"), zoo_module("puma560")
    rng = np.random.default_rng(23)
    q = rng.uniform(-1, 1, (3, 4, 6))
    qd, qdd = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, (4, 6))
    got = c.inverse_dynamics(q, qd, qdd)                       # (3,4) x () x (4,) batch axes
    assert got.shape == (3, 4, 6)
    assert rel(got, py.inverse_dynamics(q, qd, qdd)) < 1e-12
    wide = rng.uniform(-1, 1, (6, 12))
    strided = wide[:, ::2].T                                   # not contiguous: copied
    assert not strided.flags.c_contiguous
    assert rel(c.M(strided), py.M(np.ascontiguousarray(strided))) < 1e-12
    frozen = np.array(q[0, 0])
    frozen.flags.writeable = False                             # read-only input is fine
    assert rel(c.M(frozen), py.M(frozen)) < 1e-12
    assert rel(c.M([0, 1, 2, 0, 1, 2]), py.M(np.array([0, 1, 2, 0, 1, 2.0]))) < 1e-12  # ints
    assert rel(c.M(np.float32([0.1] * 6)), py.M(np.full(6, np.float32(0.1), float))) < 1e-12
    assert rel(c.inverse_dynamics(qdd=qdd[0], q=q[0, 0], qd=qd), py.inverse_dynamics(q[0, 0], qd, qdd[0])) < 1e-12
    assert c.M(np.zeros((0, 6))).shape == (0, 6, 6)
    nan = np.full(6, np.nan)                                   # NaN in, NaN out (where q enters)
    assert np.isnan(c.M(nan)).any()
    assert (np.isnan(c.M(nan)) == np.isnan(py.M(nan))).all()


@pytest.mark.parametrize("backend", ["c", "numpy"])
@pytest.mark.parametrize("call, error, message", [
    (lambda m: m.M(np.zeros(5)), ValueError, r"M: q must have shape \(\.\.\., 6\), got \(5,\)"),
    (lambda m: m.M(1.0), ValueError, r"M: q must have shape \(\.\.\., 6\), got \(\)"),
    (lambda m: m.M(np.zeros((2, 7))), ValueError, r"got \(2, 7\)"),
    (lambda m: m.M(np.zeros(6, complex)), TypeError, r"M: q must be a float64 array"),
    (lambda m: m.M(["a"] * 6), ValueError, r"could not convert string to float"),
    (lambda m: m.M(), TypeError, r"^M\(\) missing 1 required positional argument: 'q'$"),
    (lambda m: m.inverse_dynamics(np.zeros(6)), TypeError, r"^inverse_dynamics\(\) missing 2 "
     r"required positional arguments: 'qd' and 'qdd'$"),
    (lambda m: m.inverse_dynamics(), TypeError, r"^inverse_dynamics\(\) missing 3 required "
     r"positional arguments: 'q', 'qd', and 'qdd'$"),
    (lambda m: m.inverse_dynamics(qd=np.zeros(6)), TypeError, r"^inverse_dynamics\(\) missing 2 "
     r"required positional arguments: 'q' and 'qdd'$"),
    (lambda m: m.M(np.zeros(6), np.zeros(6)), TypeError,
     r"^M\(\) takes 1 positional argument but 2 were given$"),
    (lambda m: m.coriolis(np.zeros(6), np.zeros(6), np.zeros(6), threads=None), TypeError,
     r"^coriolis\(\) takes 2 positional arguments but 3 positional arguments \(and 1 "
     r"keyword-only argument\) were given$"),
    (lambda m: m.coriolis(np.zeros(6), np.zeros(6), np.zeros(6)), TypeError,
     r"^coriolis\(\) takes 2 positional arguments but 3 were given$"),
    (lambda m: m.M(x=np.zeros(6)), TypeError, r"unexpected keyword argument 'x'"),
    (lambda m: m.M(np.zeros(6), q=np.zeros(6)), TypeError, r"multiple values for argument 'q'"),
    (lambda m: m.inverse_dynamics(np.zeros((2, 6)), np.zeros((3, 6)), np.zeros(6)), ValueError,
     r"^inverse_dynamics: the batch shapes of the arguments do not broadcast \(qd has 3 along "
     r"batch axis 0, another has 2\)$"),
    (lambda m: m.inverse_dynamics(np.zeros((4, 1, 6)), np.zeros((5, 6)), np.zeros((4, 3, 6))),
     ValueError, r"^inverse_dynamics: the batch shapes of the arguments do not broadcast \(qdd "
     r"has 3 along batch axis 1, another has 5\)$"),
])
def test_refuses_bad_arguments(c_module, backend, call, error, message):
    """Both backends refuse a bad call with the same words (Python's own for the
    signature), naming the function and the argument."""
    module = c_module("puma560") if backend == "c" else codegen.load(
        GENERATED / "puma560", backend="numpy")
    with pytest.raises(error, match=message):
        call(module)


class _Interrupting:
    """A number whose conversion is interrupted (Ctrl-C while numpy reads a list)."""

    def __float__(self):
        raise KeyboardInterrupt


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_conversion_errors_are_numpys(cache, backend):
    """An argument numpy converts only unsafely (complex, object, strings, longdouble)
    is a TypeError naming the function and the argument, with numpy's error as its cause
    in C; any other error of the conversion (a ragged list's ValueError, a KeyboardInterrupt
    or MemoryError raised inside it) is raised as it was, as numpy raises it; threads=
    that is no integer scalar names the function."""
    m = codegen.load(GENERATED / "planar2r", backend=backend, cache=cache)
    for bad in (np.zeros(2, complex), np.array([0.3, 0.5], object), np.zeros(2, np.longdouble),
                np.array(["1", "2"])):
        with pytest.raises(TypeError, match=r"M: q must be a float64 array \(\.\.\., 2\), "
                                            r"convertible by a safe cast") as info:
            m.M(bad)
        assert backend == "numpy" or info.value.__cause__ is not None
    with pytest.raises(ValueError):
        m.M([[0.3, 0.5], [1.0]])
    with pytest.raises(KeyboardInterrupt):
        m.M([_Interrupting(), 1.0])
    with pytest.raises(OverflowError):
        m.M([10 ** 400, 1.0])
    with pytest.raises(TypeError, match=r"M: threads must be a positive integer, got array\(\[2\]\)"):
        m.M([0.3, 0.5], threads=np.array([2]))
    assert np.array_equal(m.M(np.array([0.3, 0.5], np.float32)), m.M([np.float32(0.3), np.float32(0.5)]))


SINGULAR = """name = "massless"
convention = "standard"
[[links]]
joint = "revolute"
a = 1.0
alpha = 0.0
d = 0.0
mass = 0.0
"""


def _generate(table, tmp_path):
    path = tmp_path / "massless.toml"
    path.write_text(table)
    out = tmp_path / "out"
    subprocess.run([sys.executable, "-m", "eomgen", "generate", str(path), "-o", str(out), "-q"],
                   check=True, cwd=REPO)
    return out / "massless"


def test_singular_mass_matrix_raises(tmp_path, cache):
    folder = _generate(SINGULAR, tmp_path)
    for backend in ("c", "numpy"):
        m = codegen.load(folder, backend=backend, cache=cache)
        with pytest.raises(np.linalg.LinAlgError):
            m.forward_dynamics([0.1], [0.0], [1.0])
        with pytest.raises(np.linalg.LinAlgError):
            m.forward_dynamics(np.zeros((3, 1)), np.zeros((3, 1)), np.ones((3, 1)))


def test_cache_reused_and_rebuilt(tmp_path):
    folder = tmp_path / "planar2r"
    shutil.copytree(GENERATED / "planar2r", folder)
    cache = tmp_path / "cache"
    first = codegen.build_extension(folder, cache=cache)
    stamp = first.stat().st_mtime_ns
    again = codegen.build_extension(folder, cache=cache)
    assert again == first and again.stat().st_mtime_ns == stamp      # reused, not rebuilt
    source = folder / "planar2r.c"
    source.write_text(source.read_text() + "\n/* changed */\n")
    rebuilt = codegen.build_extension(folder, cache=cache)
    assert rebuilt != first and rebuilt.is_file() and first.is_file()
    assert not any(p.name.startswith(".build-") for p in cache.rglob("*"))
    assert not any(p.suffix == ".so" for p in folder.iterdir())      # never in the user's tree


def test_no_compiler(tmp_path, monkeypatch, zoo_module):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(BuildError, match="needs a C compiler"):
        codegen.load(GENERATED / "planar2r", backend="c", cache=tmp_path / "empty")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = codegen.load(GENERATED / "planar2r", cache=tmp_path / "empty")   # auto
    assert m.backend == "numpy"
    assert len(caught) == 1 and "needs a C compiler" in str(caught[0].message)
    assert rel(m.M([0.1, 0.2]), zoo_module("planar2r").M([0.1, 0.2])) < 1e-15


def test_cached_build_needs_no_compiler(tmp_path, monkeypatch, cache, c_module):
    c_module("planar2r")                               # built into the session cache
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert codegen.load(GENERATED / "planar2r", backend="c", cache=cache).backend == "c"


def test_signature_and_docs(c_module):
    import inspect
    m = c_module("puma560")
    assert str(inspect.signature(m.inverse_dynamics)) == "(q, qd, qdd, *, threads=None, out=None)"
    numpy_module = codegen.load(GENERATED / "puma560", backend="numpy")

    def parameters(f):          # the numpy module's annotations aside (C's text has none)
        return [(p.name, p.kind, p.default) for p in inspect.signature(f).parameters.values()]
    assert parameters(numpy_module.inverse_dynamics) == parameters(m.inverse_dynamics)
    q = np.zeros(6)
    assert np.array_equal(numpy_module.inverse_dynamics(q, q, q, threads=2),
                          numpy_module.inverse_dynamics(q, q, q))
    assert "Newton-Euler" in m.inverse_dynamics.__doc__
