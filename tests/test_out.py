"""The out= keyword of the numpy and C backends: results written into the caller's arrays
(and returned), the same numbers as without it, the same checks and messages in both
backends, inputs that share memory with out, and the binding's fast path."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from eomgen import codegen
from eomgen import load_robot
from eomgen.derive.export import generate
from eomgen.derive.model import derive_model
from tests.conftest import DATA, rel, states
from tests.test_c_binding import SINGULAR     # a one-link arm without mass: M is singular

needs_cc = pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc", "clang")),
                              reason="no C compiler on PATH")
BACKENDS = ["numpy", pytest.param("c", marks=[pytest.mark.cc, needs_cc])]


@pytest.fixture(scope="module")
def planar3r(tmp_path_factory):
    """A 3R arm freshly generated with the derivatives (functions of one, two and three
    results), and the robot."""
    robot = load_robot("planar3r")
    folder, _ = generate(robot, tmp_path_factory.mktemp("out-3r"),
                         model=derive_model(robot, derivatives=True))
    return robot, folder


@pytest.fixture(scope="module")
def symbolic(tmp_path_factory):
    """The planar 2R with every parameter a symbol: `params` comes last."""
    folder, _ = generate(load_robot(str(DATA / "planar2r_symbolic.toml")),
                         tmp_path_factory.mktemp("out-sym"))
    return folder


def _calls(gen, robot, count, seed):
    """{function: arguments} of every function of `gen` (a numpy module: the C one has
    the same arguments) at `count` states (None: one, without batch axes)."""
    q, qd, qdd = states(robot, count=count or 1, seed=seed)
    if count is None:
        q, qd, qdd = q[0], qd[0], qdd[0]
    values = {"q": q, "qd": qd, "qdd": qdd, "tau": gen.inverse_dynamics(q, qd, qdd) + 0.5}
    calls = {}
    for f in gen.__all__:
        fn = getattr(gen, f)
        if callable(fn):
            code = fn.__code__
            calls[f] = tuple(values[a] for a in code.co_varnames[:code.co_argcount])
    return calls


def _tuple(x):
    return x if isinstance(x, tuple) else (x,)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("count", [None, 1, 3, 9])
def test_out_equals_new_arrays(planar3r, backend, count):
    """Every function, one state and batches below and above the SIMD lanes' threshold:
    the arrays given are returned, every entry is written (they start as NaN), and the
    numbers are those of the call without out= (bit for bit: the same C runs) and of the
    other backend (to rounding)."""
    robot, folder = planar3r
    gen = codegen.load(folder, backend=backend)
    other = codegen.load(folder, backend="numpy")
    calls = _calls(other, robot, count, seed=60)
    assert {"M", "dynamics", "forward_dynamics_derivatives", "linearize"} <= set(calls)
    for f, args in calls.items():
        want = _tuple(getattr(gen, f)(*args))
        outs = tuple(np.full(w.shape, np.nan) for w in want)
        got = getattr(gen, f)(*args, out=outs if len(outs) > 1 else outs[0])
        assert all(g is o for g, o in zip(_tuple(got), outs)), f
        assert isinstance(got, tuple) == (len(outs) > 1), f
        for g, w, o in zip(_tuple(got), want, _tuple(getattr(other, f)(*args))):
            assert np.array_equal(g, w), f
            assert rel(g, o) < 1e-12, f
        if len(outs) == 1:                              # a tuple of one is accepted too
            again = getattr(gen, f)(*args, out=(np.empty(want[0].shape),))
            assert np.array_equal(again, want[0]), f


@pytest.mark.parametrize("backend", BACKENDS)
def test_out_with_broadcasting_and_params(symbolic, backend):
    gen = codegen.load(symbolic, backend=backend)
    robot = load_robot(str(DATA / "planar2r_symbolic.toml"))
    q, qd, qdd = states(robot, count=12, seed=61)
    params = np.linspace(0.5, 2.0, len(gen.param_names))
    q, qd = q.reshape(4, 3, 2), qd[:3]            # (4, 3, n) with (3, n): batch (4, 3)
    tau = gen.inverse_dynamics(q, qd, qdd[:3], params)
    out = np.full((4, 3, 2), np.nan)
    assert gen.inverse_dynamics(q, qd, qdd[:3], params, out=out) is out
    assert np.array_equal(out, tau)
    M_, h_ = np.empty((4, 3, 2, 2)), np.empty((4, 3, 2))
    M, h = gen.dynamics(q, qd, params, out=(M_, h_))
    assert M is M_ and h is h_
    want = gen.dynamics(q, qd, params)            # the same program without out=: exact
    assert np.array_equal(M, want[0]) and np.array_equal(h, want[1])
    assert rel(M, gen.M(q, params)) < 1e-14       # and M's own program, to rounding


@pytest.mark.parametrize("backend", BACKENDS)
def test_out_none_is_no_out(planar3r, backend):
    robot, folder = planar3r
    gen = codegen.load(folder, backend=backend)
    q = states(robot, count=1, seed=62)[0][0]
    assert np.array_equal(gen.M(q, out=None), gen.M(q))


@pytest.mark.parametrize("backend", BACKENDS)
def test_inputs_sharing_memory_with_out(planar3r, backend):
    """out may be (part of) an argument: the results are those of a call with separate
    arrays, in both backends (C copies such an input first), one state and a batch."""
    robot, folder = planar3r
    gen = codegen.load(folder, backend=backend)
    q, qd, qdd = states(robot, count=5, seed=63)
    want = gen.inverse_dynamics(q, qd, qdd)
    buf = q.copy()
    assert np.array_equal(gen.inverse_dynamics(buf, qd, qdd, out=buf), want)
    one = q[2].copy()
    assert np.array_equal(gen.inverse_dynamics(one, one, qdd[2], out=one),
                          gen.inverse_dynamics(q[2], q[2], qdd[2]))
    # M written over a buffer whose first row holds q
    store = np.zeros((3, 3))
    store[0] = q[1]
    assert np.array_equal(gen.M(store[0], out=store), gen.M(q[1]))
    # a batch of M over a buffer that starts with the batch of q: without the copy, the
    # first block of states' M would overwrite the later states' q before they are read
    many = states(robot, count=20, seed=67)[0]
    store = np.zeros((20, 3, 3))
    store.reshape(-1)[:60] = many.reshape(-1)
    assert np.array_equal(gen.M(store.reshape(-1)[:60].reshape(20, 3), out=store), gen.M(many))
    # the 6 x 6 A of linearize over (q, qd) of the state it linearises about
    state = np.zeros((6, 6))
    state[0, :3], state[0, 3:] = q[0], qd[0]
    A_want, B_want = gen.linearize(q[0], qd[0], qdd[0])
    A, B = gen.linearize(state[0, :3], state[0, 3:], qdd[0], out=(state, np.empty((6, 3))))
    assert A is state and np.array_equal(A, A_want) and np.array_equal(B, B_want)


BAD = [
    # (function, out, error, message), n = 3
    ("M", "np.empty((3, 3), dtype=np.float32)", TypeError,
     "M: out must be a float64 array of shape (3, 3), got one of dtype float32"),
    ("M", "[[0.0] * 3] * 3", TypeError, "M: out must be a float64 array of shape (3, 3), got list"),
    ("M", "np.empty((3, 4))", ValueError, "M: out must have shape (3, 3), got (3, 4)"),
    ("M", "np.empty(9)", ValueError, "M: out must have shape (3, 3), got (9,)"),
    ("M", "np.empty((1, 3, 3))", ValueError, "M: out must have shape (3, 3), got (1, 3, 3)"),
    ("M", "np.empty((3, 3)).T", ValueError, "M: out must be C-contiguous and writeable"),
    ("M", "np.empty((3, 6))[:, ::2]", ValueError, "M: out must be C-contiguous and writeable"),
    ("M", "_read_only((3, 3))", ValueError, "M: out must be C-contiguous and writeable"),
    ("M", "np.empty((3, 3), dtype='>f8')", TypeError,
     "M: out must be a float64 array of shape (3, 3), got one of dtype >f8"),
    ("M", "(np.empty((3, 3)), np.empty((3, 3)))", TypeError,
     "M: out must be a float64 array (or a tuple of one), got a tuple of 2"),
    ("gravity", "np.empty(())", ValueError, "gravity: out must have shape (3,), got ()"),
    ("kinetic_energy", "np.empty(1)", ValueError, "kinetic_energy: out must have shape (), got (1,)"),
    ("dynamics", "np.empty((3, 3))", TypeError,
     "dynamics: out must be a tuple of 2 float64 arrays, one per result, got numpy.ndarray"),
    ("dynamics", "(np.empty((3, 3)),)", TypeError,
     "dynamics: out must be a tuple of 2 float64 arrays, one per result, got a tuple of 1"),
    ("dynamics", "(np.empty((3, 3)), np.empty((3, 3)))", ValueError,
     "dynamics: out must have shape (3,), got (3, 3)"),
    ("dynamics", "_sharing()", ValueError, "dynamics: the out arrays must not share memory"),
    # a class defined in Python: C names it by its bare name, numpy must too
    ("dynamics", "_Buffer()", TypeError,
     "dynamics: out must be a tuple of 2 float64 arrays, one per result, got _Buffer"),
    ("M", "_Buffer()", TypeError, "M: out must be a float64 array of shape (3, 3), got _Buffer"),
]


class _Buffer:
    pass


SENTINEL = 7.0


def _read_only(shape):
    a = np.full(shape, SENTINEL)
    a.flags.writeable = False
    return a


def _arrays(out):
    """The numpy arrays in an out= value (an array or a tuple of them)."""
    items = out if isinstance(out, tuple) else (out,)
    return [a for a in items if isinstance(a, np.ndarray)]


def _sharing():
    a = np.empty(12)
    return a[:9].reshape(3, 3), a[8:11]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("function, out, error, message", BAD)
def test_bad_out_refused_alike(planar3r, backend, function, out, error, message):
    """One line naming the function, what out must be and what it got; the same in the
    numpy and the C backend; nothing written into out."""
    robot, folder = planar3r
    gen = codegen.load(folder, backend=backend)
    q, qd = states(robot, count=1, seed=64)[:2]
    args = {"M": (q[0],), "gravity": (q[0],), "kinetic_energy": (q[0], qd[0]),
            "dynamics": (q[0], qd[0])}[function]
    out = eval(out)
    for a in _arrays(out):
        if a.flags.writeable:
            a[...] = SENTINEL
    with pytest.raises(error) as caught:
        getattr(gen, function)(*args, out=out)
    assert str(caught.value) == message
    assert all((a == SENTINEL).all() for a in _arrays(out))


@pytest.mark.parametrize("backend", BACKENDS)
def test_out_batch_shape_must_match(planar3r, backend):
    robot, folder = planar3r
    gen = codegen.load(folder, backend=backend)
    q = states(robot, count=4, seed=65)[0]
    with pytest.raises(ValueError, match=r"M: out must have shape \(4, 3, 3\), got \(3, 3\)"):
        gen.M(q, out=np.empty((3, 3)))
    with pytest.raises(ValueError, match=r"M: out must have shape \(4, 3, 3\), got \(1, 3, 3\)"):
        gen.M(q, out=np.empty((1, 3, 3)))           # out does not broadcast


@pytest.mark.parametrize("backend", BACKENDS)
def test_out_subclass_and_keyword_arguments(planar3r, backend):
    """The slow path of the binding: an ndarray subclass as out, arguments by keyword,
    threads= beside out=."""
    robot, folder = planar3r
    gen = codegen.load(folder, backend=backend)
    q, qd, qdd = states(robot, count=1, seed=66)

    class Sub(np.ndarray):
        pass

    out = np.empty(3).view(Sub)
    got = gen.inverse_dynamics(qdd=qdd[0], qd=qd[0], q=q[0], out=out, threads=1)
    assert got is out
    assert np.array_equal(out, gen.inverse_dynamics(q[0], qd[0], qdd[0]))


@pytest.mark.parametrize("backend", BACKENDS)
def test_singular_with_out(tmp_path, backend):
    """A singular M (a massless link) is the same LinAlgError with out=, one state (the
    fast path) and a batch (its contents are then unspecified)."""
    table = tmp_path / "massless.toml"
    table.write_text(SINGULAR)
    with pytest.warns(UserWarning, match="singular"):
        folder, _ = generate(load_robot(str(table)), tmp_path / "out")
    gen = codegen.load(folder, backend=backend)
    for shape in [(1,), (5, 1)]:
        with pytest.raises(np.linalg.LinAlgError):
            gen.forward_dynamics(np.zeros(shape), np.zeros(shape), np.ones(shape),
                                 out=np.empty(shape))
