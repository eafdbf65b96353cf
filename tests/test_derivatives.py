"""The generated derivatives of the dynamics (issue 16): against Pinocchio's analytical
derivatives, central finite differences of the generated tau and qdd, and each other.

inverse_dynamics_derivatives, forward_dynamics_derivatives, Minv, gravity_derivatives
and linearize, from freshly generated modules (numpy and C)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from eomgen import codegen
from eomgen import load_robot
from eomgen.derive.export import generate
from eomgen.derive.model import derive_model
from eomgen.derive.tables.robot import parse_table
from eomgen.derive.verify.numeric import NumericRobot
from tests.conftest import DATA, GENERATED, ZOO, rel, states
from tests.test_newton_euler import random_table

TOL = 1e-10
RANDOM = [f"random-{conv}-{seed}" for seed in (7, 12) for conv in ("standard", "modified")]


def _robot(name: str, bare: bool = False):
    """A zoo robot or a seeded random table (both conventions, mixed joints); `bare`:
    without motors and friction, which the Pinocchio model does not have."""
    if name.startswith("random-"):
        _, conv, seed = name.split("-")
        robot = parse_table(random_table(int(seed), conv, 5 + int(seed) % 2).encode(),
                            f"{name}.toml", suffix=".toml")
    else:
        robot = load_robot(name)
    if bare:
        zero = sp.S.Zero
        links = tuple(dataclasses.replace(link, motor_inertia=zero, viscous=zero,
                                          coulomb=(zero, zero))
                      for link in robot.links)
        robot = dataclasses.replace(robot, links=links)
    return robot


@pytest.fixture(scope="module")
def derived(tmp_path_factory):
    """(name, bare, backend) -> (robot, loaded module with the derivatives), generated
    fresh into a temporary folder."""
    cache = {}

    def get(name, bare=False, backend="numpy"):
        key = (name, bare)
        if key not in cache:
            robot = _robot(name, bare)
            out = tmp_path_factory.mktemp(f"{name}-derivatives")
            folder, _ = generate(robot, out, model=derive_model(robot, derivatives=True))
            cache[key] = robot, folder
        robot, folder = cache[key]
        return robot, codegen.load(folder, backend=backend)
    return get


def _pinocchio(robot):
    pin = pytest.importorskip("pinocchio")
    from eomgen.derive.verify.pinocchio_model import build
    model, data, _ = build(robot)
    num = NumericRobot(robot)
    model.armature = num.armature          # motor inertia, as Pinocchio models it
    return pin, model, model.createData(), num


def _check_against_pinocchio(robot, gen, count=6, seed=3):
    pin, model, data, num = _pinocchio(robot)
    n = robot.n
    for q, qd, qdd in zip(*states(robot, count=count, seed=seed)):
        dq, dv, da = pin.computeRNEADerivatives(model, data, q, qd, qdd)
        # viscous friction is ours, not Pinocchio's: its derivative is the diagonal G^2 B
        dv = dv + np.diag(num.viscous)
        a, b = gen.inverse_dynamics_derivatives(q, qd, qdd)
        assert a.shape == b.shape == (n, n)
        assert rel(a, dq) < TOL and rel(b, dv) < TOL
        da = np.triu(da) + np.triu(da, 1).T
        assert rel(gen.M(q), da) < TOL
        tau = gen.inverse_dynamics(q, qd, qdd)
        X, Y, Mi = gen.forward_dynamics_derivatives(q, qd, tau)
        # Pinocchio's ABA at the torque left after friction gives the same qdd
        ddq_dq, ddq_dv, ddq_dtau = pin.computeABADerivatives(model, data, q, qd,
                                                             tau - num.friction(qd))
        ddq_dtau = np.triu(ddq_dtau) + np.triu(ddq_dtau, 1).T    # C++ fills the upper half
        ddq_dv = ddq_dv - ddq_dtau @ np.diag(num.viscous)
        assert rel(X, ddq_dq) < TOL and rel(Y, ddq_dv) < TOL and rel(Mi, ddq_dtau) < TOL
        # dynamics_derivatives: h and its derivatives are RNEA's at qdd = 0 (and ours of
        # friction); column j of dM_dq is d(M e_j)/d q = d RNEA(q, 0, e_j)/d q - d g/d q
        M, h, dh_dq, dh_dqd, dM_dq = gen.dynamics_derivatives(q, qd)
        assert dM_dq.shape == (n, n, n)
        zero = np.zeros(n)
        hq, hv, _ = pin.computeRNEADerivatives(model, data, q, qd, zero)
        assert rel(h, pin.rnea(model, data, q, qd, zero) + num.friction(qd)) < TOL
        assert rel(dh_dq, hq) < TOL and rel(dh_dqd, hv + np.diag(num.viscous)) < TOL
        assert rel(M, da) < TOL
        # (the difference cancels gravity's terms: compared at the scale of dM_dq as a whole)
        dg = np.array(pin.computeGeneralizedGravityDerivatives(model, data, q))
        columns = np.stack([np.array(pin.computeRNEADerivatives(model, data, q, zero, e)[0]) - dg
                            for e in np.eye(n)], axis=1)
        assert rel(dM_dq, columns) < TOL
        Minv = pin.computeMinverse(model, data, q)
        assert rel(gen.Minv(q), np.triu(Minv) + np.triu(Minv, 1).T) < TOL
        assert rel(gen.gravity_derivatives(q),
                   pin.computeGeneralizedGravityDerivatives(model, data, q)) < TOL
        A, B = gen.linearize(q, qd, tau)
        assert A.shape == (2 * n, 2 * n) and B.shape == (2 * n, n)
        assert np.array_equal(A[:n], np.hstack([np.zeros((n, n)), np.eye(n)]))
        assert np.array_equal(B[:n], np.zeros((n, n)))
        assert rel(A[n:, :n], ddq_dq) < TOL and rel(A[n:, n:], ddq_dv) < TOL
        assert rel(B[n:], ddq_dtau) < TOL


@pytest.mark.pinocchio
@pytest.mark.parametrize("name", [z for z in ZOO if z != "panda"]
                         + [pytest.param("panda", marks=pytest.mark.slow)])
def test_zoo_without_motors_against_pinocchio(derived, name):
    robot, gen = derived(name, bare=True)
    _check_against_pinocchio(robot, gen)


@pytest.mark.pinocchio
@pytest.mark.parametrize("name", RANDOM)
def test_random_robots_with_motors_against_pinocchio(derived, name):
    """Mixed joints, both conventions, random twists, motor inertia (Pinocchio's
    armature) and viscous friction."""
    robot, gen = derived(name)
    assert set(robot.joint_types) == {"R", "P"}
    _check_against_pinocchio(robot, gen)


def _central(f, x, h=1e-6):
    """(len(f(x)), len(x)): central differences of f at x, column k along x_k."""
    return np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))], axis=-1)


@pytest.mark.parametrize("name", ["planar2r", "stanford", "puma560", "random-modified-12"])
@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_against_finite_differences_with_motors_and_friction(derived, name, backend):
    """The zoo as published (motors, viscous and Coulomb friction); qd away from 0, where
    Coulomb friction is smooth."""
    robot, gen = derived(name, backend=backend)
    assert gen.backend == backend
    for q, qd, qdd in zip(*states(robot, count=4, seed=5)):
        qd = np.where(np.abs(qd) < 0.1, 0.5, qd)
        a, b = gen.inverse_dynamics_derivatives(q, qd, qdd)
        scale = np.abs(gen.M(q)).max() * (1 + np.abs(qd).max()) ** 2 + 1
        assert np.abs(a - _central(lambda x: gen.inverse_dynamics(x, qd, qdd), q)).max() < 1e-6 * scale
        assert np.abs(b - _central(lambda v: gen.inverse_dynamics(q, v, qdd), qd)).max() < 1e-6 * scale
        tau = gen.inverse_dynamics(q, qd, qdd)
        X, Y, Mi = gen.forward_dynamics_derivatives(q, qd, tau)
        fd = lambda x, v, t: gen.forward_dynamics(x, v, t)   # noqa: E731
        s2 = np.abs(X).max() + np.abs(Y).max() + 1
        assert np.abs(X - _central(lambda x: fd(x, qd, tau), q)).max() < 1e-6 * s2
        assert np.abs(Y - _central(lambda v: fd(q, v, tau), qd)).max() < 1e-6 * s2
        assert np.abs(Mi - _central(lambda t: fd(q, qd, t), tau)).max() < 1e-6 * s2
        # dynamics_derivatives against differences of M and h, and d tau/d q of
        # inverse_dynamics_derivatives (a forward-mode pass) against dh_dq + dM_dq . qdd
        M, h, dh_dq, dh_dqd, dM_dq = gen.dynamics_derivatives(q, qd)
        assert rel(M, gen.M(q)) < 1e-14 and rel(h, gen.nonlinear_effects(q, qd)) < 1e-14
        dM = np.stack([_central(lambda x: gen.M(x)[i], q) for i in range(robot.n)])
        assert np.abs(dM_dq - dM).max() < 1e-6 * (np.abs(dM_dq).max() + 1)
        assert np.abs(dh_dq - _central(lambda x: gen.nonlinear_effects(x, qd), q)).max() < 1e-6 * scale
        assert np.abs(dh_dqd - _central(lambda v: gen.nonlinear_effects(q, v), qd)).max() < 1e-6 * scale
        assert rel(dh_dq + np.einsum("ijk,j->ik", dM_dq, qdd), a) < 1e-12
        assert rel(dh_dqd, b) < 1e-13
        # the inverse by numpy, and M^-1 M = I
        assert rel(gen.Minv(q), np.linalg.inv(gen.M(q))) < 1e-9
        assert rel(Mi @ gen.M(q), np.eye(robot.n)) < 1e-9
        G = gen.gravity_derivatives(q)
        assert np.abs(G - _central(gen.gravity, q)).max() < 1e-6 * (np.abs(G).max() + 1)
        assert rel(G, G.T) < 1e-12                   # the Hessian of V


def test_coulomb_friction_contributes_nothing(derived, tmp_path):
    """Coulomb friction is piecewise constant in qd: the derivative of the full tau by qd
    equals that of the robot without Coulomb friction (zero away from qd = 0)."""
    robot, gen = derived("puma560")
    assert any(link.coulomb != (0, 0) for link in robot.links)
    q, qd, qdd = states(robot, count=3, seed=9)
    links = tuple(dataclasses.replace(link, coulomb=(sp.S.Zero, sp.S.Zero)) for link in robot.links)
    smooth = dataclasses.replace(robot, links=links)
    folder, _ = generate(smooth, tmp_path, model=derive_model(smooth, derivatives=True))
    ref = codegen.load(folder, backend="numpy")
    a, b = gen.inverse_dynamics_derivatives(q, qd, qdd)
    ra, rb = ref.inverse_dynamics_derivatives(q, qd, qdd)
    assert np.array_equal(a, ra) and np.array_equal(b, rb)
    # at rest too (where the Coulomb torque jumps)
    z = np.zeros(robot.n)
    assert np.array_equal(gen.inverse_dynamics_derivatives(q[0], z, qdd[0])[1],
                          ref.inverse_dynamics_derivatives(q[0], z, qdd[0])[1])


@pytest.mark.parametrize("name", ["stanford", "random-standard-7", "random-standard-8"])
def test_c_equals_numpy_and_batches_broadcast(derived, name):
    """C and numpy give the same numbers, a batch gives the single-call numbers to
    rounding (it runs in SIMD lanes), and batch axes broadcast. random-standard-8 has only
    prismatic joints: no sin or cos, whose numpy, libm and lane versions may differ in the
    last bit, so there numpy and C agree to the rounding of the FMAs the C compiler may
    fuse (the same operations in the same order, elimination included)."""
    robot, c = derived(name, backend="c")
    _, py = derived(name)
    n = robot.n
    q, qd, qdd = states(robot, count=7, seed=4)
    tau = py.inverse_dynamics(q, qd, qdd)
    calls = {
        "inverse_dynamics_derivatives": (q, qd, qdd),
        "dynamics_derivatives": (q, qd),
        "forward_dynamics_derivatives": (q, qd, tau),
        "linearize": (q, qd, tau),
        "Minv": (q,),
        "gravity_derivatives": (q,),
    }
    for fname, args in calls.items():
        got_c, got_py = getattr(c, fname)(*args), getattr(py, fname)(*args)
        for x, y in zip(*(r if isinstance(r, tuple) else (r,) for r in (got_c, got_py))):
            assert x.shape[0] == 7 and rel(x, y) < 1e-13, fname
            if robot.joint_types == "P" * n:
                assert rel(x, y) < 4e-16, fname
        single = getattr(c, fname)(*(a[3] for a in args))
        for x, y in zip(*(r if isinstance(r, tuple) else (r,) for r in (got_c, single))):
            assert rel(x[3], y) < 1e-14, fname
    # one q against three velocities: (3, n, n)
    a, b = c.inverse_dynamics_derivatives(q[0], qd[:3], qdd[0])
    assert a.shape == b.shape == (3, n, n)
    assert rel(a[2], c.inverse_dynamics_derivatives(q[0], qd[2], qdd[0])[0]) < 1e-14
    A, B = py.linearize(q[0], qd[:3].reshape(3, 1, n), tau[0])
    assert A.shape == (3, 1, 2 * n, 2 * n) and B.shape == (3, 1, 2 * n, n)
    assert rel(A[1, 0], py.linearize(q[0], qd[1], tau[0])[0]) == 0.0


SINGULAR = """
name = "tipless"
convention = "standard"
[[links]]
joint = "revolute"
a = 1.0
alpha = 0.0
d = 0.0
mass = 1.0
com = [-0.5, 0, 0]
[[links]]
joint = "revolute"
a = 1.0
alpha = 0.0
d = 0.0
mass = 0.0
"""


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_singular_M_raises_like_forward_dynamics(tmp_path, backend):
    """A massless last link: M is singular, and every function that solves with it says
    so the way forward_dynamics does."""
    robot = parse_table(SINGULAR.encode(), "tipless.toml", suffix=".toml")
    with pytest.warns(UserWarning, match="singular"):
        folder, _ = generate(robot, tmp_path, model=derive_model(robot, derivatives=True))
    gen = codegen.load(folder, backend=backend)
    q, z = np.array([0.3, 0.2]), np.zeros(2)
    with pytest.raises(np.linalg.LinAlgError, match="singular") as fd:
        gen.forward_dynamics(q, z, z)
    for f in ("forward_dynamics_derivatives", "linearize"):
        with pytest.raises(np.linalg.LinAlgError, match="singular") as err:
            getattr(gen, f)(q, z, z)
        assert type(err.value) is type(fd.value)
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        gen.Minv(np.stack([q, q]))
    # the derivatives of tau need no solve
    assert gen.inverse_dynamics_derivatives(q, z, z)[0].shape == (2, 2)


def test_methods_give_the_same_derivatives(tmp_path):
    """tau written by Newton-Euler, Lagrange or the NOC: the same derivatives (d tau/d q
    differentiates each method's tau; d tau/d qd is 2C + D for all three, checked against
    Pinocchio and central differences in the tests above)."""
    robot = _robot("random-modified-12")
    q, qd, qdd = states(robot, count=3, seed=8)
    got = []
    for method in ("newton-euler", "lagrange", "noc"):
        model = derive_model(robot, method=method, derivatives=True)
        folder, _ = generate(robot, tmp_path / method, model=model)
        gen = codegen.load(folder, backend="numpy")
        got.append(gen.inverse_dynamics_derivatives(q, qd, qdd))
    for other in got[1:]:
        assert rel(other[0], got[0][0]) < 1e-11 and rel(other[1], got[0][1]) < 1e-11


def test_symbolic_inertia_takes_params(tmp_path):
    """With --symbolic-inertia the derivatives take params, and equal the numeric table's."""
    from eomgen.derive.core.inertia import values
    robot = load_robot("puma560")
    model = derive_model(robot, symbolic_inertia=True, derivatives=True)
    folder, _ = generate(robot, tmp_path / "sym", model=model)
    sym = codegen.load(folder, backend="numpy")
    folder, _ = generate(robot, tmp_path / "num", model=derive_model(robot, derivatives=True))
    num = codegen.load(folder, backend="numpy")
    p = np.array([values(robot, {})[name] for name in sym.param_names])
    q, qd, qdd = states(robot, count=3, seed=2)
    for x, y in zip(sym.inverse_dynamics_derivatives(q, qd, qdd, p),
                    num.inverse_dynamics_derivatives(q, qd, qdd)):
        assert rel(x, y) < 1e-12
    tau = num.inverse_dynamics(q, qd, qdd)
    for x, y in zip(sym.linearize(q, qd, tau, p), num.linearize(q, qd, tau)):
        assert rel(x, y) < 1e-11
    assert rel(sym.gravity_derivatives(q, p), num.gravity_derivatives(q)) < 1e-12


def test_model_matrices_are_the_generated_ones():
    """model.dtau_dq, dtau_dqd, dg_dq evaluated symbolically: what the generated code
    computes (a test of lowering and emission; their values are checked against
    Pinocchio, finite differences and a closed form above)."""
    from eomgen.derive.core.evaluate import Evaluator, state_values
    robot = load_robot("planar3r")
    model = derive_model(robot, derivatives=True)
    assert model.derivatives and not derive_model(robot).derivatives
    assert model.dtau_dq.shape == model.dtau_dqd.shape == model.dg_dq.shape == (3, 3)
    from eomgen.derive.export import compile_model
    gen = compile_model(model, "numpy")
    for q, qd, qdd in zip(*states(robot, count=2, seed=6)):
        ev = Evaluator(state_values(3, q, qd, qdd), model.program.definitions)
        a, b = gen.inverse_dynamics_derivatives(q, qd, qdd)
        assert rel(a, ev.matrix(model.forms.dtau_dq)) < 1e-13
        assert rel(b, ev.matrix(model.forms.dtau_dqd)) < 1e-13
        assert rel(gen.gravity_derivatives(q), ev.matrix(model.forms.dg_dq)) < 1e-13


def test_planar2r_closed_form():
    """The 2R arm of point masses at the link ends, by hand: g = [(m1 + m2) g l1 c1 +
    m2 g l2 c12, m2 g l2 c12], so dg/dq = -[[(m1 + m2) g l1 s1 + m2 g l2 s12, m2 g l2 s12],
    [m2 g l2 s12, m2 g l2 s12]]; and d tau/d qd of the Coriolis terms
    h = m2 l1 l2 s2 [-(2 qd1 qd2 + qd2^2), qd1^2]."""
    table = """
name = "pointmass2r"
convention = "standard"
gravity = [0, -9.81, 0]
[[links]]
joint = "revolute"
a = 0.7
alpha = 0.0
d = 0.0
mass = 1.3
[[links]]
joint = "revolute"
a = 0.4
alpha = 0.0
d = 0.0
mass = 0.6
"""
    robot = parse_table(table.encode(), "pointmass2r.toml", suffix=".toml")
    from eomgen.derive.export import compile_model
    gen = compile_model(derive_model(robot, derivatives=True), "numpy")
    m1, m2, l1, l2, g = 1.3, 0.6, 0.7, 0.4, 9.81
    rng = np.random.default_rng(12)
    for _ in range(3):
        q1, q2, v1, v2 = rng.uniform(-2, 2, 4)
        s1, s2, s12 = np.sin(q1), np.sin(q2), np.sin(q1 + q2)
        G = -np.array([[(m1 + m2) * g * l1 * s1 + m2 * g * l2 * s12, m2 * g * l2 * s12],
                       [m2 * g * l2 * s12, m2 * g * l2 * s12]])
        assert rel(gen.gravity_derivatives([q1, q2]), G) < 1e-13
        k = m2 * l1 * l2 * s2
        D = np.array([[-2 * k * v2, -2 * k * (v1 + v2)], [2 * k * v1, 0.0]])
        assert rel(gen.inverse_dynamics_derivatives([q1, q2], [v1, v2], [0, 0])[1], D) < 1e-13


@pytest.mark.parametrize("name", ["planar2r", "random-standard-12"])
def test_c_compiles_strictly_as_c99_and_cpp(derived, name, tmp_path):
    """The C of every new function (several outputs, factor and solves) builds with
    -std=c99 -Wall -Wextra -Wpedantic -Werror, and as C++ through its header."""
    import shutil
    import subprocess
    cc, cxx = shutil.which("gcc") or shutil.which("clang"), shutil.which("g++")
    if cc is None:
        pytest.skip("no C compiler")
    robot = _robot(name)
    folder, _ = generate(robot, tmp_path, model=derive_model(robot, derivatives=True))
    source = folder / f"{robot.name}.c"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-c",
                    str(source), "-o", str(tmp_path / "m.o")], check=True)
    header = (folder / f"{robot.name}.h").read_text()
    assert "double *dtau_dq_, double *dtau_dqd_" in header
    assert f"int {robot.name}_forward_dynamics_derivatives(" in header
    if cxx:
        main = tmp_path / "use.cpp"
        main.write_text(f'#include "{robot.name}.h"\nint main() {{ return 0; }}\n')
        subprocess.run([cxx, "-Wall", "-Werror", "-I", str(folder), "-c", str(main), "-o",
                        str(tmp_path / "use.o")], check=True)


def test_byte_identical_under_hash_seeds(tmp_path):
    """The derivative functions are as deterministic as the rest: the same bytes under
    two hash seeds."""
    import os
    import subprocess
    import sys
    from tests.conftest import REPO
    texts = []
    for seed in ("0", "12345"):
        out = tmp_path / seed
        subprocess.run([sys.executable, "-m", "eomgen", "generate", "stanford", "--derivatives",
                        "-o", str(out), "-q"], check=True, cwd=REPO, capture_output=True,
                       env={**os.environ, "PYTHONHASHSEED": seed})
        texts.append({p.name: p.read_bytes() for p in (out / "stanford").iterdir()})
    assert texts[0] == texts[1] and len(texts[0]) == 5


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_dynamics_returns_M_and_h_together(backend):
    """dynamics(q, qd): the pair of M and nonlinear_effects, as a tuple, in one CSE pass,
    for every robot (also without --derivatives), batched and by keyword."""
    gen = codegen.load(GENERATED / "puma560", backend=backend)
    robot = load_robot("puma560")
    q, qd, _ = states(robot, count=5, seed=10)
    M, h = gen.dynamics(q, qd)
    assert M.shape == (5, 6, 6) and h.shape == (5, 6)
    assert rel(M, gen.M(q)) < 1e-14 and rel(h, gen.nonlinear_effects(q, qd)) < 1e-14
    M1, h1 = gen.dynamics(qd=qd[2], q=q[2])
    assert rel(M1, M[2]) < 1e-14 and rel(h1, h[2]) < 1e-14     # C: batches run in SIMD lanes
    with pytest.raises(ValueError, match="dynamics: qd must have shape"):
        gen.dynamics(q, qd[:, :5])


def test_batches_of_the_solving_derivatives_with_a_singular_state(tmp_path):
    """The C batches of forward_dynamics_derivatives, linearize and Minv run LANES states
    at a time (the calls by their lane batches, the solves state by state): a singular
    state anywhere in a block (its first, last, or the first of the next) makes the batch
    return -1, gives the singular state NaN where its results come from a solve (all of
    them but linearize's zero and identity blocks) and leaves every other state what the
    single-state function gives; from Python, the LinAlgError of forward_dynamics. The
    outputs start as 7.0: neither untouched memory nor another state's values pass."""
    import ctypes
    from eomgen.codegen.emit_c import LANES
    from tests.test_threads import _singular_params
    robot = load_robot(str(DATA / "planar2r_symbolic.toml"))
    folder, _ = generate(robot, tmp_path, backend="c", model=derive_model(robot, derivatives=True))
    gen = codegen.load(folder, backend="c")
    lib = ctypes.CDLL(gen.__file__)
    count = 2 * LANES + 3
    q, qd, tau = states(robot, count=count, seed=41)
    for at in (0, LANES - 1, LANES, count - 1):
        params = _singular_params(gen, count, at)
        for name in ("forward_dynamics", "forward_dynamics_derivatives", "linearize", "Minv"):
            f = getattr(gen, name)
            args = (q, params) if name == "Minv" else (q, qd, tau, params)
            with pytest.raises(np.linalg.LinAlgError, match="singular"):
                f(*args)
            shapes = [r.shape for r in _results(f(*(a[(at + 1) % count] for a in args)))]
            outs = [np.full((count,) + shape, 7.0) for shape in shapes]
            batch = getattr(lib, f"{gen.name}_{name}_batch")
            batch.restype = ctypes.c_int
            flat = [np.ascontiguousarray(a, dtype=float) for a in args]
            status = batch(ctypes.c_size_t(count), *(a.ctypes.data_as(ctypes.c_void_p) for a in flat + outs))
            assert status == -1, (name, at)
            if name == "linearize":     # A = [[0, I], [dqdd_dq, dqdd_dqd]], B = [[0], [Minv]]
                n = robot.n
                A, B = outs[0][at], outs[1][at]
                assert np.array_equal(A[:n], np.hstack([np.zeros((n, n)), np.eye(n)]))
                assert np.array_equal(B[:n], np.zeros((n, n)))
                assert np.isnan(A[n:]).all() and np.isnan(B[n:]).all(), (name, at)
            else:
                assert all(np.isnan(b[at]).all() for b in outs), (name, at)
            for i in set(range(count)) - {at}:
                one = _results(f(*(a[i] for a in args)))
                for o, b in zip(one, outs):
                    assert np.abs(b[i] - o).max() <= 1e-14 * np.abs(o).max(), (name, at, i)


def _results(x):
    return x if isinstance(x, tuple) else (x,)
