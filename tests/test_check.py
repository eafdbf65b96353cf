"""`eomgen check` judges correctly (derive.verify.check), and a singular or NaN M is handled
the same way by the numpy and the C forward_dynamics."""

from __future__ import annotations

import subprocess
import warnings

import numpy as np
import pytest

from eomgen import codegen
from eomgen.codegen.build import compiler
from eomgen.derive.verify.check import (FD_TOLERANCE, SINGULAR_REFERENCE, TOLERANCE, compare,
                          relative_error, same_shape, sample_states)
from eomgen.derive.export import generate
from eomgen.derive.model import derive_model
from eomgen.derive.tables.load import load_robot
from eomgen.derive.tables.robot import parse_table

no_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc, gcc or clang)")

PENDULUM = """\
name = "pendulum"
gravity = [0.0, -9.81, 0.0]
source = "a 2 kg point mass on a 0.5 m massless rod"
[[links]]
joint = "revolute"
a = 0.5
alpha = 0.0
d = 0.0
mass = 2.0
"""

# 1- and 2-joint robots, each also in the other DH convention (see SMALL below).
TABLES = {
    "pendulum": PENDULUM,
    # gravity along the slide; M constant, Mdot = C = Jdot = 0 exactly
    "slider": """\
name = "slider"
gravity = [0.0, 0.0, -9.81]
[[links]]
joint = "P"
a = 0.0
alpha = 0.0
d = 0.2
mass = 1.5
limits = [0.0, 0.5]
""",
    # offsets everywhere, a full inertia, rotor, gear, friction
    "rotor": """\
name = "rotor"
gravity = [0.0, -9.81, 0.0]
[[links]]
joint = "R"
a = 0.3
alpha = 0.4
d = 0.1
theta = 0.2
mass = 1.2
com = [-0.1, 0.02, 0.03]
inertia = [0.02, 0.03, 0.04, 0.001, 0.002, -0.001]
motor_inertia = 2e-5
gear_ratio = -50
viscous = 1e-4
coulomb = [0.01, -0.02]
""",
    # centre of mass on the joint axis, gravity along it: gravity torque exactly zero
    "spinner": """\
name = "spinner"
gravity = [0.0, 0.0, -9.81]
[[links]]
joint = "R"
a = 0.0
alpha = 0.0
d = 0.4
mass = 3.0
com = [0.0, 0.0, -0.2]
inertia = [0.01, 0.01, 0.02, 0, 0, 0]
""",
    "2r": """\
name = "two_r"
gravity = [0.0, 0.0, -9.81]
[[links]]
joint = "R"
a = 0.25
alpha = "0.5*pi"
d = 0.3
mass = 2.0
com = [-0.1, 0.05, 0.0]
inertia = [0.02, 0.01, 0.03, 0, 0, 0]
viscous = 0.02
[[links]]
joint = "R"
a = 0.4
alpha = 0.3
d = 0.05
theta = 0.1
mass = 1.0
com = [-0.2, 0.0, 0.01]
inertia = [0.001, 0.01, 0.01, 0, 0, 0]
motor_inertia = 1e-4
gear_ratio = 20
coulomb = 0.05
""",
    # a massless first link (its rotor carries joint 1), then a point mass
    "2r_massless_first": """\
name = "two_r_light"
gravity = [0.0, -9.81, 0.0]
[[links]]
joint = "R"
a = 0.5
alpha = 0.0
d = 0.0
motor_inertia = 0.01
[[links]]
joint = "R"
a = 0.4
alpha = 0.0
d = 0.0
mass = 1.0
com = [0.3, 0.0, 0.0]
""",
    "rp": """\
name = "rp"
gravity = [0.0, 0.0, -9.81]
[[links]]
joint = "R"
a = 0.0
alpha = "-0.5*pi"
d = 0.5
mass = 4.0
com = [0.0, 0.1, 0.0]
inertia = [0.05, 0.05, 0.02, 0, 0, 0]
[[links]]
joint = "P"
a = 0.0
alpha = 0.0
d = 0.1
mass = 1.0
com = [0.0, 0.0, -0.05]
inertia = [0.01, 0.01, 0.001, 0, 0, 0]
limits = [0.1, 0.8]
viscous = 2.0
""",
    # a massless slider carrying a pendulum
    "pr_massless_first": """\
name = "pr"
gravity = [0.0, -9.81, 0.0]
[[links]]
joint = "P"
a = 0.0
alpha = "0.5*pi"
d = 0.0
[[links]]
joint = "R"
a = 0.3
alpha = 0.0
d = 0.0
mass = 0.8
com = [-0.1, 0.0, 0.0]
""",
    "pp": """\
name = "pp"
gravity = [0.0, -9.81, 0.0]
[[links]]
joint = "P"
a = 0.0
alpha = "-0.5*pi"
d = 0.0
theta = "-0.5*pi"
mass = 2.0
[[links]]
joint = "P"
a = 0.0
alpha = 0.0
d = 0.0
mass = 1.0
""",
}

# M singular at every state. A link with no mass, inertia or rotor at the tip:
MASSLESS_TIP = """\
name = "massless_tip"
[[links]]
joint = "R"
a = 1.0
alpha = 0.0
d = 0.0
mass = 1.0
[[links]]
joint = "R"
a = 0.0
alpha = 0.0
d = 0.0
"""
# A point mass at the centre of a spherical wrist (joints 2-4 meet where it sits, no
# inertia): the wrist rows of M vanish up to round-off; the com's digits leave it ~1e-14 m
# off the centre, so no entry is exactly zero (cond ~1e26; numpy.linalg.solve and a
# partial-pivoting solve return ~1e27 instead of failing).
WRIST = """\
name = "point_wrist"
gravity = [0.0, 0.0, -9.81]
[[links]]
joint = "R"
a = 0.5
alpha = 1.3
d = 0.2
mass = 2.0
com = [-0.25, 0.0, 0.0]
[[links]]
joint = "R"
a = 0.0
alpha = 1.57
d = 0.0
[[links]]
joint = "R"
a = 0.0
alpha = -1.57
d = 0.0
[[links]]
joint = "R"
a = 0.0
alpha = 0.7
d = 0.15
mass = 1.5
com = [0.0, -0.0966326530856, -0.11472632809267327]
"""
SINGULAR = {"massless_tip": MASSLESS_TIP, "point_wrist": WRIST}


def _modified(table: str) -> str:
    return 'convention = "modified"\n' + table


# In the modified convention row i holds a_{i-1}: the pendulum's point mass would sit on
# its own joint axis (M = 0), so its modified twin puts the rod in com instead.
SMALL = dict(TABLES, **{f"{k}_modified": _modified(v) for k, v in TABLES.items()
                        if k != "pendulum"})
SMALL["pendulum_modified"] = _modified(PENDULUM.replace("a = 0.5", "a = 0.0")
                                       + "com = [0.5, 0.0, 0.0]\n")


def build(tmp_path, table, backend="numpy", derivatives=False):
    """(model, loaded module) of a table text, generated into tmp_path."""
    robot = parse_table(table.encode(), "table.toml", suffix=".toml")
    model = derive_model(robot, derivatives=derivatives)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")             # the singular-M warning of generate
        folder, _ = generate(robot, tmp_path / "out", model=model,
                             backend="all" if backend == "c" else "numpy")
    kwargs = {"cache": tmp_path / "cache"} if backend == "c" else {}
    return model, codegen.load(folder, backend=backend, **kwargs)


def failed(rows):
    return sorted({(r.quantity, r.reference) for r in rows if not r.ok})


# -- the error rule ------------------------------------------------------------------


def test_shapes_normalised_or_refused():
    a, b = same_shape(np.ones((6, 1)), np.ones(6))
    assert a.shape == b.shape == (6, 1)
    assert relative_error(np.ones((6, 1)), np.ones(6)) == 0.0
    with pytest.raises(ValueError,
                       match=r"jacobian: cannot compare shape \(6, 2\) with shape \(6,\)"):
        same_shape(np.ones((6, 2)), np.ones(6), "jacobian")


def test_exact_zero_against_noise_passes_and_real_errors_fail():
    noise = np.array([[3e-11, -1e-11], [0.0, 2e-11]])      # central differences of a constant
    scale = 0.5 * 1.3                                       # max|M| max|qd|
    assert relative_error(np.zeros((2, 2)), noise, scale) <= FD_TOLERANCE
    assert relative_error(np.zeros((2, 2)), noise) > FD_TOLERANCE   # the old rule: 1.0
    assert relative_error(np.zeros((2, 2)), [[1e-3, 0], [0, 0]], scale) > FD_TOLERANCE
    assert relative_error([1.0, 2.0 * (1 + 1e-8)], [1.0, 2.0], 1.0) > TOLERANCE
    assert relative_error([np.nan], [1.0]) == np.inf


# -- every small robot passes ----------------------------------------------------------


@pytest.mark.parametrize("name", sorted(SMALL))
def test_small_robots_pass(tmp_path, name):
    model, gen = build(tmp_path, SMALL[name])
    rows = compare(model, gen, states=6, seed=3)
    assert failed(rows) == []
    quantities = {r.quantity for r in rows}
    assert {"Mdot", "dTdq", "jacobian", "forward_dynamics"} <= quantities
    assert not any(r.reference.startswith(SINGULAR_REFERENCE) for r in rows)


def test_compare_asks_for_the_values_of_symbolic_inertia(tmp_path):
    model = derive_model(load_robot("planar2r"), symbolic_inertia=True)
    folder, _ = generate(model.robot, tmp_path, model=model, backend="numpy")
    with pytest.raises(ValueError, match="values needed for the model's params: m1, mx1"):
        compare(model, codegen.load(folder, backend="numpy"), states=2, use_pinocchio=False)


# -- a wrong module fails ------------------------------------------------------------


class Perturbed:
    """A loaded module whose function `name` is off by a relative 1e-6 in its largest
    entry, at one state only (the call whose first argument is `at`)."""

    def __init__(self, module, name, at):
        self._module, self._name, self._at = module, name, np.asarray(at, dtype=float)
        self.hits = 0

    def __getattr__(self, attr):
        f = getattr(self._module, attr)
        if attr != self._name:
            return f

        def wrong(*args):
            result = f(*args)
            outs = [np.array(r, dtype=float) for r in
                    (result if isinstance(result, tuple) else (result,))]
            if np.array_equal(np.asarray(args[0], dtype=float), self._at):
                self.hits += 1
                for out in outs:         # every result of the function, wrong in one entry
                    flat = out.reshape(-1)
                    flat[np.argmax(np.abs(flat))] *= 1 + 1e-6
            return tuple(outs) if isinstance(result, tuple) else outs[0]
        return wrong


PERTURBED = ["fk", "jacobian", "jacobian_dot", "M", "Mdot", "dTdq", "gravity", "coriolis",
             "friction", "kinetic_energy", "potential_energy", "nonlinear_effects",
             "inverse_dynamics", "forward_dynamics", "dynamics",
             "inverse_dynamics_derivatives", "gravity_derivatives", "Minv",
             "forward_dynamics_derivatives", "linearize"]


@pytest.fixture(scope="module")
def two_r(tmp_path_factory):
    return build(tmp_path_factory.mktemp("two_r"), TABLES["2r"], derivatives=True)


@pytest.mark.parametrize("pinocchio", [False, True])
@pytest.mark.parametrize("name", PERTURBED)
def test_a_wrong_function_at_one_state_fails(two_r, name, pinocchio):
    if pinocchio:
        pytest.importorskip("pinocchio")
    model, good = two_r
    states, k = 4, 1 if not pinocchio else 3      # k = 3: no symbolic rows there
    q, qd, _, _ = sample_states(model, states, seed=0)
    bad = Perturbed(good, name, (qd if name == "friction" else q)[k])
    rows = compare(model, bad, states=states, seed=0, symbolic_states=2,
                   use_pinocchio=pinocchio)
    assert bad.hits > 0
    wrong = {quantity for quantity, _ in failed(rows)}
    assert wrong == {name}, failed(rows)


def test_singular_disagreement_fails(two_r):
    """A module that calls a regular M singular, at one state."""
    model, good = two_r
    q, *_ = sample_states(model, 3, seed=0)

    class Raises:
        def __getattr__(self, attr):
            return getattr(good, attr)

        def forward_dynamics(self, x, *args):
            if np.array_equal(x, q[2]):
                raise np.linalg.LinAlgError("singular")
            return good.forward_dynamics(x, *args)

    rows = compare(model, Raises(), states=3, seed=0)
    bad = failed(rows)
    assert len(bad) == 1 and bad[0][0] == "forward_dynamics", bad
    assert bad[0][1].startswith(f"{SINGULAR_REFERENCE} at 0 of 3 states")


# -- singular M ----------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(SINGULAR))
def test_singular_numpy_raises_and_compare_reports_a_row(tmp_path, name):
    model, gen = build(tmp_path, SINGULAR[name])
    q, qd, _, tau = sample_states(model, 5, seed=1)
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        gen.forward_dynamics(q, qd, tau)
    for k in range(5):
        with pytest.raises(np.linalg.LinAlgError, match="singular"):
            gen.forward_dynamics(q[k], qd[k], tau[k])
    rows = compare(model, gen, states=5, seed=0)
    assert failed(rows) == []
    singular = [r for r in rows if r.reference.startswith(SINGULAR_REFERENCE)]
    assert [(r.quantity, r.reference) for r in singular] == \
        [("forward_dynamics", f"{SINGULAR_REFERENCE} at 5 of 5 states")]
    assert not any(r.quantity == "forward_dynamics" and r not in singular for r in rows)

    class Solves:        # the old partial-pivoting solve: huge numbers, no error
        def __getattr__(self, attr):
            return getattr(gen, attr)

        def forward_dynamics(self, x, v, t):
            return np.linalg.lstsq(gen.M(x), t - gen.nonlinear_effects(x, v), rcond=None)[0]

    bad = failed(compare(model, Solves(), states=5, seed=0))
    assert bad == [("forward_dynamics", f"{SINGULAR_REFERENCE} at 5 of 5 states; "
                                        "the module says 0")]


@pytest.mark.cc
@no_cc
@pytest.mark.parametrize("name", sorted(SINGULAR))
def test_singular_c_raises(tmp_path, name):
    model, gen = build(tmp_path, SINGULAR[name], backend="c")
    assert gen.backend == "c"
    q, qd, _, tau = sample_states(model, 5, seed=1)
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        gen.forward_dynamics(q, qd, tau)
    for k in range(5):
        with pytest.raises(np.linalg.LinAlgError, match="singular"):
            gen.forward_dynamics(q[k], qd[k], tau[k])
    rows = compare(model, gen, states=3, seed=0)
    assert failed(rows) == []
    assert any(r.reference == f"{SINGULAR_REFERENCE} at 3 of 3 states" for r in rows)


# -- NaN in, NaN out -------------------------------------------------------------------


def _nan_cases(model):
    """(args, whether the output must be NaN): a NaN in q, qd or tau at state 1 of 3.
    M and nonlinear_effects do not depend on q1 (a rotation about gravity), so that NaN
    may vanish; the backends must still agree."""
    q, qd, _, tau = sample_states(model, 3, seed=2)
    for which in range(3):
        for j in range(model.robot.n):
            args = [q.copy(), qd.copy(), tau.copy()]
            args[which][1, j] = np.nan
            yield args, (which, j) != (0, 0)


def _check_nan(model, gens):
    for args, nan in _nan_cases(model):
        outs = [g.forward_dynamics(*args) for g in gens]
        for out in outs:
            assert np.isnan(out[1]).all() == nan
            assert np.isfinite(out[[0, 2]]).all()
        for out in outs[1:]:
            np.testing.assert_allclose(out, outs[0], rtol=1e-12, atol=1e-12)   # NaN == NaN
        singles = [g.forward_dynamics(args[0][1], args[1][1], args[2][1]) for g in gens]
        assert all(np.isnan(s).all() == nan for s in singles)
    for g in gens:
        assert np.isnan(g.forward_dynamics([np.nan] * model.robot.n, [0.0] * model.robot.n,
                                           [1.0] * model.robot.n)).all()


# No mass anywhere: the slider (joint 1) moves nothing, M_11 = 0 at every q, while the
# inertia of link 3 makes M_22 depend on q3.
INERTIA_ONLY = """\
name = "inertia_only"
[[links]]
joint = "P"
a = 0.0
alpha = 0.0
d = 0.0
[[links]]
joint = "R"
a = 0.0
alpha = "0.5*pi"
d = 0.0
inertia = [0.1, 0.2, 0.3, 0, 0, 0]
[[links]]
joint = "R"
a = 0.0
alpha = 0.0
d = 0.0
inertia = [0.1, 0.06, 0.05, 0, 0, 0]
"""


def _check_nan_singular(tmp_path, backend):
    """A NaN pivot is not singular, and NaN in the diagonal makes the threshold NaN (as
    numpy.max): NaN comes out where M(q) is NaN, even with a zero pivot before it; a
    singular M that NaN does not reach still raises."""
    _, wrist = build(tmp_path / "w", WRIST, backend)
    _, tip = build(tmp_path / "t", MASSLESS_TIP, backend)
    _, light = build(tmp_path / "i", INERTIA_ONLY, backend)
    assert wrist.backend == tip.backend == light.backend == backend
    assert np.isnan(wrist.forward_dynamics([np.nan] * 4, [0.0] * 4, [1.0] * 4)).all()
    assert np.isnan(wrist.forward_dynamics(np.full((2, 4), np.nan), np.zeros(4), np.ones(4))).all()
    with pytest.raises(np.linalg.LinAlgError):       # M does not depend on q
        tip.forward_dynamics([np.nan, 0.1], [0.0, 0.0], [1.0, 1.0])
    with pytest.raises(np.linalg.LinAlgError):
        light.forward_dynamics([0.1, 0.2, 0.3], [0.0] * 3, [1.0] * 3)
    assert np.isnan(light.forward_dynamics([0.1, 0.2, np.nan], [0.0] * 3, [1.0] * 3)).all()


def test_nan_in_nan_out_numpy(tmp_path):
    model, gen = build(tmp_path, TABLES["2r"])
    _check_nan(model, [gen])
    _check_nan_singular(tmp_path, "numpy")


@pytest.mark.cc
@no_cc
def test_nan_in_nan_out_c_agrees(tmp_path):
    model, c = build(tmp_path, TABLES["2r"], backend="c")
    py = codegen.load(tmp_path / "out" / "two_r", backend="numpy")
    assert c.backend == "c"
    _check_nan(model, [py, c])
    _check_nan_singular(tmp_path, "c")


@pytest.mark.cc
@no_cc
def test_c_matches_numpy_and_compiles_strictly(tmp_path):
    model, c = build(tmp_path, TABLES["rp"], backend="c")
    py = codegen.load(tmp_path / "out" / "rp", backend="numpy")
    q, qd, _, tau = sample_states(model, 20, seed=4)
    np.testing.assert_allclose(c.forward_dynamics(q, qd, tau), py.forward_dynamics(q, qd, tau),
                               rtol=1e-12, atol=1e-12)
    source = tmp_path / "out" / "rp" / "rp.c"
    r = subprocess.run([*compiler(), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                        "-c", str(source), "-o", str(tmp_path / "rp.o")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# -- _solve ----------------------------------------------------------------------------


def test_solve_agrees_with_numpy_linalg(tmp_path):
    _, gen = build(tmp_path, PENDULUM)
    solve = gen._solve
    rng = np.random.default_rng(7)
    for n in range(1, 8):
        for batch in [(), (1,), (5,), (3, 4)]:
            B = rng.normal(size=batch + (n, n))
            A = B @ np.swapaxes(B, -1, -2) + 0.5 * np.eye(n)
            b = rng.normal(size=batch + (n,))
            want = np.linalg.solve(A, b[..., None])[..., 0]
            got = solve(np.broadcast_to(A, A.shape), np.broadcast_to(b, b.shape))
            assert got.shape == want.shape
            assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
    A = np.array([[[2.0, 1.0], [1.0, 2.0]], [[1.0, 1.0], [1.0, 1.0]]])
    with pytest.raises(np.linalg.LinAlgError, match="singular matrix at 1 of 2 states"):
        solve(A, np.ones((2, 2)))
    near = np.array([[1.0, 1.0], [1.0, 1.0 + 1e-13]])       # pivot 1e-13 of the diagonal
    with pytest.raises(np.linalg.LinAlgError):
        solve(near, np.ones(2))
    assert np.isfinite(solve(np.array([[1.0, 1.0], [1.0, 1.0 + 1e-11]]), np.ones(2))).all()
    assert solve(np.zeros((0, 3, 3)), np.zeros((0, 3))).shape == (0, 3)


# -- singular M at generate time ---------------------------------------------------------

def test_generate_warns_when_m_is_singular_everywhere(tmp_path):
    from eomgen.derive.errors import TableWarning
    with pytest.warns(TableWarning, match="singular at every sampled state"):
        generate(parse_table(MASSLESS_TIP.encode(), "tip.toml", suffix=".toml"), tmp_path,
                 backend="numpy")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        generate(load_robot("planar2r"), tmp_path, backend="numpy")


def test_the_singular_rule_is_a_pivot_below_1e_12_of_the_diagonal():
    from eomgen.derive.core.pivots import singular
    # pivots of diag(2, d) are 2 and d; of [[1, 1], [1, 1 + e]] they are 1 and e
    assert singular(np.diag([2.0, 1.9e-12])) and not singular(np.diag([2.0, 2.1e-12]))
    assert singular(np.array([[1.0, 1.0], [1.0, 1.0 + 1e-13]]))
    assert not singular(np.array([[1.0, 1.0], [1.0, 1.0 + 1e-9]]))
    assert not singular(np.array([[1e-3, 1.0], [1.0, 1e-3]]))     # indefinite, regular


def test_check_says_when_pinocchio_is_not_used(tmp_path):
    """Without Pinocchio importable, `eomgen check` says it was not used and how to add it
    (a shadowing package that fails to import stands in for its absence)."""
    import os
    import subprocess
    import sys
    from tests.conftest import REPO
    fake = tmp_path / "site"
    (fake / "pinocchio").mkdir(parents=True)
    (fake / "pinocchio" / "__init__.py").write_text("raise ImportError('no pinocchio here')\n")
    env = {**os.environ, "PYTHONPATH": f"{fake}{os.pathsep}{REPO}"}
    r = subprocess.run([sys.executable, "-m", "eomgen", "check", "planar2r", "--states", "2", "-q",
                        "--backend", "numpy"], capture_output=True, text=True, env=env, cwd=REPO)
    assert r.returncode == 0 and "0 failed" in r.stdout, r.stderr
    assert "eomgen: Pinocchio not used: it is not installed (pip install pin" in r.stderr
    assert "Pinocchio" not in r.stdout                 # no row claims it
    pytest.importorskip("pinocchio")
    r = subprocess.run([sys.executable, "-m", "eomgen", "check", "planar2r", "--states", "2", "-q",
                        "--backend", "numpy"], capture_output=True, text=True, cwd=REPO)
    assert "Pinocchio not used" not in r.stderr and "Pinocchio" in r.stdout
