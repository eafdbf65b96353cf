"""The C backend's SIMD batches (codegen/emit_c.py, LANES): batch entry points run LANES
states at a time, with the module's own sine and cosine. Checked against mpmath (the
sine and cosine, in ulp), against the single-state functions, which use libm (every
function of every kind), and for independence of a state's lane and block."""

from __future__ import annotations

import re
import shutil
import subprocess

import mpmath
import numpy as np
import pytest

from eomgen import codegen
from eomgen.codegen.build import FLAGS
from eomgen.codegen.emit_c import LANES, TRIG_LIMIT
from eomgen import load_robot
from eomgen.derive.export import generate
from tests.conftest import CASES, DATA, REPO, as_tuple, call_arguments

CC = next((c for c in ("cc", "gcc", "clang") if shutil.which(c)), None)
pytestmark = [pytest.mark.cc, pytest.mark.skipif(CC is None, reason="no C compiler on PATH")]
# the binding's fewest states that go to the lanes
MIN_LANES = int(re.search(r"#define MIN_LANES (\d+)", (
    REPO / "codegen" / "templates" / "c" / "binding.c.jinja").read_text()).group(1))


@pytest.fixture(scope="module")
def one_revolute(tmp_path_factory):
    """A 1 m revolute link: fk(q) holds cos(q) at [0, 0] and sin(q) at [1, 0]."""
    folder, _ = generate(load_robot(str(DATA / "one_revolute.toml")),
                         tmp_path_factory.mktemp("lanes-1r"), backend="c")
    return folder, codegen.load(folder, backend="c")


def _lane_sin_cos(gen, x):
    """The lane sine and cosine at every x (a batch of at least MIN_LANES)."""
    T = gen.fk(np.asarray(x, dtype=float).reshape(-1, 1))
    return T[:, 1, 0], T[:, 0, 0]


def _ulps(got, exact) -> float:
    """|got - exact| in units of the last place of exact (mpmath, 160 bits)."""
    return float(abs(mpmath.mpf(float(got)) - exact) / mpmath.mpf(float(np.spacing(abs(float(exact))))))


def _hard_arguments():
    """The doubles nearest k pi/2 and their 3 neighbours each side, for every k of the
    lanes' range: where the reduction cancels most."""
    out = []
    with mpmath.workprec(160):
        for k in range(-int(TRIG_LIMIT / (np.pi / 2)), int(TRIG_LIMIT / (np.pi / 2)) + 1):
            x = float(k * mpmath.pi / 2)
            for step in range(-3, 4):
                y = x
                for _ in range(abs(step)):
                    y = np.nextafter(y, np.copysign(np.inf, step))
                out.append(y)
    return np.array(out)


def test_lane_sine_and_cosine_within_two_ulp(one_revolute):
    _, gen = one_revolute
    rng = np.random.default_rng(51)
    x = np.concatenate([rng.uniform(-4, 4, 6000), rng.uniform(-TRIG_LIMIT, TRIG_LIMIT, 6000),
                        rng.uniform(-1e-3, 1e-3, 500), _hard_arguments(),
                        [0.0, -0.0, 1e-300, 5e-324, 1e-8, TRIG_LIMIT, -TRIG_LIMIT]])
    s, c = _lane_sin_cos(gen, x)
    assert np.isfinite(s).all() and np.isfinite(c).all()      # max() would skip a NaN
    errors = []
    with mpmath.workprec(160):
        for xi, si, ci in zip(x, s, c):
            X = mpmath.mpf(float(xi))
            exact_s, exact_c = mpmath.sin(X), mpmath.cos(X)
            errors += [_ulps(si, exact_s) if exact_s else abs(si), _ulps(ci, exact_c)]
    errors = np.array(errors, float)
    assert (errors <= 2.0).all(), errors.max()


def test_the_sign_of_zero(one_revolute):
    _, gen = one_revolute
    s, c = _lane_sin_cos(gen, [-0.0, 0.0, -0.0, 0.0])
    assert list(np.signbit(s)) == [True, False, True, False] and (c == 1.0).all()


DRIVER = """#include <math.h>
#include <stdio.h>
#include "one_revolute.h"
int main(void) {
    double q[8] = {0.3, 1.0, 2.0, -2.5, 3.1, -0.7, 100.0, -1000.0}, T[8 * 16];
    int k;
    one_revolute_fk_batch(8, q, T);
    for (k = 0; k < 8; ++k) printf("%.17g %.17g %.17g %.17g\\n", T[16 * k + 4], sin(q[k]),
                                   T[16 * k], cos(q[k]));
    return 0;
}
"""


@pytest.mark.parametrize("flags", [["-ffast-math"], ["-mfpmath=387"]])
def test_builds_that_break_the_rounding_trick_use_libm(one_revolute, tmp_path, flags):
    """-ffast-math folds (y + 1.5 2^52) - 1.5 2^52 to y and x87's excess precision keeps
    it from rounding: the module then takes libm's sine and cosine (else every quadrant
    would be wrong: sin ~ 0, cos ~ 1)."""
    folder, _ = one_revolute
    if flags == ["-mfpmath=387"] and not (__import__("platform").machine() in ("x86_64", "i686")
                                          and "free software foundation" in subprocess.run(
                                              [CC, "--version"], capture_output=True,
                                              text=True).stdout.lower()):
        pytest.skip("x87 code needs gcc on x86")
    (tmp_path / "main.c").write_text(DRIVER)
    exe = tmp_path / "main"
    subprocess.run([CC, "-std=c99", "-O2", *flags, f"-I{folder}", str(tmp_path / "main.c"),
                    str(folder / "one_revolute.c"), "-o", str(exe), "-lm"], check=True,
                   capture_output=True, text=True)
    rows = [list(map(float, line.split())) for line in subprocess.run(
        [str(exe)], check=True, capture_output=True, text=True).stdout.splitlines()]
    assert len(rows) == 8
    for s, want_s, c, want_c in rows:
        assert abs(s - want_s) <= 1e-15 and abs(c - want_c) <= 1e-15, (s, want_s, c, want_c)


@pytest.mark.parametrize("method, polynomial", [(0, True), (1, True), (16, True), (32, True),
                                                (64, True), (2, False), (-1, False), (128, False)])
def test_the_evaluation_methods_that_keep_the_lane_sine(one_revolute, method, polynomial):
    """FLT_EVAL_METHOD as <float.h> reports it: double evaluated as double (0; 1, which
    widens float only; 16, 32, 64: gcc reports 16 in a GNU dialect where the CPU has FP16
    arithmetic) keeps the polynomial sine in the lanes; 2 (x87), -1 (unknown) and 128
    (double as _Float128) take libm's."""
    folder, _ = one_revolute
    text = subprocess.run([CC, "-std=c99", "-E", "-w", "-U__FLT_EVAL_METHOD__",
                           f"-D__FLT_EVAL_METHOD__={method}", str(folder / "one_revolute.c")],
                          check=True, capture_output=True, text=True).stdout
    assert ("eomgen_sin(q1)" in text) == polynomial


def test_beyond_the_range_lanes_are_the_single_state_function(one_revolute):
    """|x| > TRIG_LIMIT, inf and NaN: the lane is recomputed by the single-state function
    (libm), exactly; the other lanes of the block are not disturbed."""
    _, gen = one_revolute
    far = [TRIG_LIMIT * (1 + 1e-15), -2000.0, 1e6, -3e10, 1e300, np.inf, -np.inf, np.nan]
    near = [0.3, -1.2, TRIG_LIMIT, 2.5]
    x = np.array(near[:2] + far[:3] + near[2:] + far[3:])
    T = gen.fk(x.reshape(-1, 1))
    for i, xi in enumerate(x):
        one = gen.fk(np.array([xi]))
        if xi in far or np.isnan(xi):
            assert np.array_equal(T[i], one, equal_nan=True), xi
        else:
            assert np.abs(T[i] - one).max() <= 4e-16, xi


@pytest.mark.parametrize("name, symbolic", CASES)
def test_batch_is_the_single_state_function_to_rounding(fresh_module, name, symbolic):
    """Every function of every kind (straight-line in lanes; solves with the elimination
    in lanes; composites looping), at batch sizes around the block: each state within
    1e-14 of the single-state call, relative to the largest entry of the batch's results
    (a scalar such as V is a sum whose cancellation one state's own size would not show)."""
    robot = load_robot(name)
    gen = fresh_module(name, "c", symbolic)
    names = [f for f in dir(gen) if not f.startswith("_") and callable(getattr(gen, f))]
    for k, fname in enumerate(names):
        f = getattr(gen, fname)
        args = call_arguments(robot, gen, f, seed=60 + k, count=2 * LANES + 3)
        for count in (MIN_LANES, LANES - 1, LANES, LANES + 1, 2 * LANES + 3):
            batch = as_tuple(f(*[a[:count] if a.ndim == 2 else a for a in args]))
            for i in range(count):
                one = as_tuple(f(*[a[i] if a.ndim == 2 else a for a in args]))
                for o, b in zip(one, batch):
                    assert np.abs(b[i] - o).max() <= 1e-14 * np.abs(b).max(), (fname, count, i)


def test_a_state_does_not_depend_on_its_lane_or_block(fresh_module):
    """The same states shifted by 1..LANES positions (every lane, and the padded tail of a
    block): bit-identical results."""
    robot = load_robot("planar3r")
    gen = fresh_module("planar3r", "c")
    for fname in ("M", "inverse_dynamics", "forward_dynamics", "jacobian", "dynamics"):
        f = getattr(gen, fname)
        args = call_arguments(robot, gen, f, seed=70, count=3 * LANES)
        want = as_tuple(f(*args))
        for shift in range(1, LANES + 1):
            got = as_tuple(f(*[a[shift:] for a in args]))
            assert all(np.array_equal(g, w[shift:]) for g, w in zip(got, want)), (fname, shift)


def test_broadcast_batches_run_in_lanes_like_contiguous_ones(fresh_module):
    robot = load_robot("planar3r")
    gen = fresh_module("planar3r", "c")
    q, qd, qdd = call_arguments(robot, gen, gen.inverse_dynamics, seed=71, count=2 * LANES + 1)
    want = gen.inverse_dynamics(q, np.tile(qd[0], (len(q), 1)), qdd)
    assert np.array_equal(gen.inverse_dynamics(q, qd[0], qdd), want)


def test_every_small_straight_line_function_runs_in_lanes(fresh_module):
    """The Puma 560's straight-line functions, all of at most LANE_MAX_OPS operations (the
    derivatives: 2 305), get a lane loop. (The test for calls that do not vectorise once
    read an identifier at the end of one statement and a parenthesis at the start of the
    next as a call, and left coriolis and kinetic_energy, whose statements end in the half
    velocities, in the plain loop.)"""
    fresh_module("puma560", "numpy")
    source = (fresh_module.folder[("puma560", False)] / "puma560.c").read_text()
    bodies = dict(re.findall(r"^(?:void|int) puma560_(\w+)_batch\(size_t count[^)]*\)\n\{\n(.*?)\n\}",
                             source, re.S | re.M))
    small = ["fk", "jacobian", "jacobian_dot", "M", "Mdot", "dTdq", "gravity", "coriolis",
             "friction", "kinetic_energy", "potential_energy", "nonlinear_effects", "dynamics",
             "inverse_dynamics", "gravity_derivatives", "inverse_dynamics_derivatives"]
    plain = [f for f in small if "LANES states at a time" not in bodies[f]]
    assert not plain, plain


@pytest.mark.skipif(CC is None or "free software foundation" not in subprocess.run(
    [CC, "--version"], capture_output=True, text=True).stdout.lower(), reason="gcc's report")
def test_gcc_vectorises_every_lane_loop(fresh_module):
    """Every lane loop of a fresh planar 3R is vectorised (gcc -fopt-info-vec): a call
    left in one (a function the compiler would not inline) would silently cost 4x."""
    fresh_module("planar3r", "c")
    folder = fresh_module.folder[("planar3r", False)]
    source = folder / "planar3r.c"
    loops = [i + 1 for i, line in enumerate(source.read_text().splitlines())
             if line.strip() == "EOMGEN_LANE_LOOP"]
    flags = [f for f in FLAGS if f not in ("-fPIC", "-shared")]   # without -march=native:
    run = subprocess.run([CC, *flags, "-c", str(source), "-o", "/dev/null",   # SSE2 at least
                          "-fopt-info-vec-optimized"], capture_output=True, text=True)
    vectorised = {int(m) for m in re.findall(r"planar3r\.c:(\d+):\d+: optimized: loop vectorized",
                                             run.stderr)}
    missed = [line for line in loops if line + 1 not in vectorised]
    assert loops and not missed, missed
