"""Benchmark: the generated derivatives of the dynamics against Pinocchio's analytical ones.

    python bench/derivatives.py [--pin=native|wheel|none] [robot ...]
                                         (default: --pin=native puma560 panda; needs `pin`)

Per robot, in one process, at the same seeded states:
  - generation: the wall time of derive_model(robot, derivatives=True) plus generate(), which
    is what `eomgen generate --derivatives` does (the C build on the first load is apart:
    it is cached after), and the operation counts of the new functions;
  - single calls from Python, microseconds per call (min / median over 7 repeats):
    inverse_dynamics_derivatives vs pinocchio.computeRNEADerivatives,
    forward_dynamics_derivatives vs computeABADerivatives, Minv vs computeMinverse,
    gravity_derivatives vs computeGeneralizedGravityDerivatives, and linearize vs
    computeABADerivatives plus building A and B with numpy (new arrays, as ours returns);
  - a batch of 10 000 states on (N, n) arrays, per state: Pinocchio's Python API has no
    batched derivatives, so its column is one call from Python (a loop would only add
    Python's overhead), not a like-for-like batch;
  - the C functions alone, timed in C (clock_gettime around 100 passes over 256 states,
    built with codegen.build's compiler and flags), inverse_dynamics_derivatives and
    forward_dynamics_derivatives, against Pinocchio's C++ timed the same way:
    computeRNEADerivatives and computeABADerivatives on the same model (joints,
    placements, inertias, armature) read from a file this script writes, checked
    against Pinocchio's Python at the first state. --pin=native (default): header-only,
    g++ -O3 -march=native -DNDEBUG; that build takes about 3 minutes of g++ (every
    algorithm for every joint type) and is cached in codegen.build.cache_dir()/bench,
    so only the first run exceeds ~30 s. --pin=wheel: linked against the wheel's
    libpinocchio_default.so (10 s; the algorithms as the wheel compiled them, as Python
    calls them; no -march=native, which changes Eigen's alignment and breaks the ABI
    with that library); the two measured the same here. --pin=none skips it. It needs
    Eigen's headers, which the pin wheel does not ship: $EIGEN_INCLUDE_DIR, else the
    cmeel-eigen package (`pip install cmeel-eigen`) or /usr/include/eigen3
    (libeigen3-dev); without them, or without g++, it is skipped with a note.
The ratio is ours / Pinocchio's by the minima, both measured in the same run. Pinocchio's
model has our motor inertia as its armature (Puma560), but no friction: our functions
also compute viscous friction's d tau/d qd (and forward dynamics with it), so the
comparison favours Pinocchio slightly. Pinocchio's computeABADerivatives and
computeMinverse fill only the upper triangle of Minv in C++ (the Python binding
completes it); ours return the full matrices.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from eomgen import codegen  # noqa: E402
from eomgen.codegen.build import cache_dir, compile_flags, compiler, cpu_id  # noqa: E402
from eomgen import load_robot  # noqa: E402
from eomgen.derive.export import generate  # noqa: E402
from eomgen.derive.model import derive_model  # noqa: E402
from eomgen.derive.verify.numeric import NumericRobot  # noqa: E402
from eomgen.derive.verify.pinocchio_model import build  # noqa: E402

BATCH = 10000
REPEAT = 7
K, PASSES = 256, 100   # states and passes over them of the in-C timers

# The states of both in-C timers, so both time the same inputs.
STATES_C = "q[i] = 0.001 * i - 0.7; qd[i] = 0.3 - 0.0005 * i; u[i] = 0.1 + 0.0002 * i;"

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{name}.h"
enum {{ K = {K}, N = {n}, P = {passes} }};
static double q[K * N], qd[K * N], u[K * N], o1[4 * N * N], o2[4 * N * N], o3[4 * N * N];
static double now(void) {{ struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }}
int main(void) {{
    int i, r, it, bad = 0; double sink = 0;
    for (i = 0; i < K * N; ++i) {{ {states} }}
    for (r = 0; r < {repeat}; ++r) {{
        double t0 = now();
        for (it = 0; it < P; ++it) for (i = 0; i < K; ++i)
            {name}_inverse_dynamics_derivatives(q + N * i, qd + N * i, u + N * i, o1 + N * N * (i & 3), o2 + N * N * (i & 3));
        double t1 = now();
        for (it = 0; it < P; ++it) for (i = 0; i < K; ++i)
            bad += {name}_forward_dynamics_derivatives(q + N * i, qd + N * i, u + N * i, o1 + N * N * (i & 3), o2 + N * N * (i & 3), o3 + N * N * (i & 3));
        double t2 = now();
        sink += o1[1] + o2[1] + o3[1];
        printf("%.2f %.2f\n", (t1 - t0) / ((double)P * K) * 1e9, (t2 - t1) / ((double)P * K) * 1e9);
    }}
    return (sink == 1234.5) + (bad != 0);
}}
"""

# Pinocchio's side: the model from a text file (n; gravity; per joint: R or P, parent,
# placement rotation row-major and translation, mass, centre of mass, inertia about it
# row-major, armature), then the same loops over the same states.
PIN_TIMER = r"""
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <string>
using namespace pinocchio;
static double now() { timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(int argc, char **argv) {
    std::ifstream in(argv[1]);
    int N; Eigen::Vector3d g; in >> N >> g[0] >> g[1] >> g[2];
    Model model; model.gravity.linear(g);
    Eigen::VectorXd armature(N);
    for (int j = 0; j < N; ++j) {
        std::string type; int parent; Eigen::Matrix3d R, I; Eigen::Vector3d p, c; double m;
        in >> type >> parent;
        for (int a = 0; a < 9; ++a) in >> R(a / 3, a % 3);
        in >> p[0] >> p[1] >> p[2] >> m >> c[0] >> c[1] >> c[2];
        for (int a = 0; a < 9; ++a) in >> I(a / 3, a % 3);
        in >> armature[j];
        std::string name = "joint" + std::to_string(j + 1);
        JointIndex id = type == "R" ? model.addJoint(parent, JointModelRZ(), SE3(R, p), name)
                                    : model.addJoint(parent, JointModelPZ(), SE3(R, p), name);
        model.appendBodyToJoint(id, Inertia(m, c, I), SE3::Identity());
    }
    if (!in || model.nv != N) return 2;
    model.armature = armature;
    Data data(model);
    const int K = atoi(argv[2]), P = atoi(argv[3]), repeat = atoi(argv[4]);
    Eigen::MatrixXd Q(N, K), V(N, K), U(N, K);
    double *q = Q.data(), *qd = V.data(), *u = U.data();
    for (int i = 0; i < K * N; ++i) { STATES }
    computeRNEADerivatives(model, data, Q.col(0), V.col(0), U.col(0));
    computeABADerivatives(model, data, Q.col(0), V.col(0), U.col(0));
    printf("check");   // d tau/d q and d qdd/d q at the first state, for the caller to compare
    for (int a = 0; a < N * N; ++a) printf(" %.17g", data.dtau_dq(a / N, a % N));
    for (int a = 0; a < N * N; ++a) printf(" %.17g", data.ddq_dq(a / N, a % N));
    printf("\n");
    double sink = 0;
    for (int r = 0; r < repeat; ++r) {
        double t0 = now();
        for (int it = 0; it < P; ++it) for (int i = 0; i < K; ++i) {
            computeRNEADerivatives(model, data, Q.col(i), V.col(i), U.col(i));
            sink += data.dtau_dq(0, 1);
        }
        double t1 = now();
        for (int it = 0; it < P; ++it) for (int i = 0; i < K; ++i) {
            computeABADerivatives(model, data, Q.col(i), V.col(i), U.col(i));
            sink += data.ddq_dq(0, 1);
        }
        double t2 = now();
        printf("%.2f %.2f\n", (t1 - t0) / ((double)P * K) * 1e9, (t2 - t1) / ((double)P * K) * 1e9);
    }
    return sink == 1234.5;
}
"""


def per_call(f, number: int | None = None, repeat: int = REPEAT) -> tuple[float, float]:
    """(min, median) microseconds per call of f over `repeat` runs of `number` calls
    (by default enough calls for about 30 ms a run)."""
    if number is None:
        once = timeit.timeit(f, number=50) / 50
        number = max(200, int(0.03 / max(once, 1e-9)))
    times = [t / number * 1e6 for t in timeit.repeat(f, number=number, repeat=repeat)]
    return min(times), statistics.median(times)


def _min_median(rows: list[tuple[float, ...]], column: int) -> tuple[float, float]:
    values = [r[column] / 1000 for r in rows]                 # ns -> µs
    return min(values), statistics.median(values)


def _run_timer(cmd: list[str]) -> tuple[list[tuple[float, ...]], np.ndarray | None]:
    """The rows of ns a timer printed, and the numbers of its "check" line if any."""
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    rows, check = [], None
    for line in out.splitlines():
        if line.startswith("check"):
            check = np.array(line.split()[1:], dtype=float)
        elif line:
            rows.append(tuple(map(float, line.split())))
    return rows, check


def c_alone(folder: Path, name: str, n: int, tmp: Path):
    """((min, median) µs of inverse_dynamics_derivatives, of forward_dynamics_derivatives),
    the C functions alone."""
    main = tmp / f"timer_{name}.c"
    main.write_text(TIMER.format(name=name, n=n, K=K, passes=PASSES, repeat=REPEAT,
                                 states=STATES_C))
    exe = tmp / f"timer_{name}"
    subprocess.run([*compiler(), *compile_flags(), f"-I{folder}", str(main),
                    str(folder / f"{name}.c"), "-o", str(exe), "-lm"], check=True)
    rows, _ = _run_timer([str(exe)])
    return _min_median(rows, 0), _min_median(rows, 1)


def _eigen_include() -> Path | None:
    candidates = [os.environ.get("EIGEN_INCLUDE_DIR")]
    candidates += [str(Path(p) / "cmeel.prefix" / "include" / "eigen3") for p in sys.path if p]
    candidates += ["/usr/include/eigen3", "/usr/local/include/eigen3"]
    return next((Path(c) for c in candidates if c and (Path(c) / "Eigen" / "Core").is_file()),
                None)


def _pinocchio_prefix() -> Path | None:
    """The pin wheel's cmeel.prefix (include/pinocchio, lib/libpinocchio_default.so)."""
    return next((Path(p) / "cmeel.prefix" for p in sys.path if p and
                 (Path(p) / "cmeel.prefix/include/pinocchio/algorithm/rnea-derivatives.hpp")
                 .is_file()), None)


# The compile definitions of the wheel's pinocchio CMake target (pinocchioTargets.cmake).
PIN_DEFINES = ("-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")


def _private(path: Path, regular: bool = True) -> bool:
    """Whether path (a regular file, else a directory) is ours and nobody else may
    write it, nor its directory: a cached executable we are about to run."""
    try:
        stats = [os.stat(path.parent), os.lstat(path)]
    except OSError:
        return False
    if any(st.st_uid != os.getuid() or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
           for st in stats):
        return False
    return (stat.S_ISREG if regular else stat.S_ISDIR)(stats[1].st_mode)


def pin_timer(mode: str, tmp: Path) -> tuple[Path | None, str]:
    """Pinocchio's C++ timer (None and why not, when it cannot be had).

    "native": header-only, -O3 -march=native, like ours (about 3 minutes of g++ here:
    every algorithm is instantiated for every joint type), cached in
    codegen.build.cache_dir()/bench by a hash of the source, command and CPU;
    "wheel": against the wheel's libpinocchio_default.so, the algorithms as the wheel
    compiled them, the ones Python calls (10 s; without -march=native, which changes
    Eigen's alignment and breaks the ABI with the library); "none": skipped."""
    if mode == "none":
        return None, "skipped (--pin=none)"
    cxx = shutil.which("g++") or shutil.which("c++")
    eigen, prefix = _eigen_include(), _pinocchio_prefix()
    if cxx is None or eigen is None or prefix is None:
        missing = [what for what, have in (("g++", cxx), ("Eigen's headers", eigen),
                                           ("Pinocchio's headers", prefix)) if have is None]
        return None, ("skipped: no " + ", ".join(missing) +
                      " (Eigen: pip install cmeel-eigen, or $EIGEN_INCLUDE_DIR)")
    source_text = PIN_TIMER.replace("STATES", STATES_C)
    flags = ["-std=c++17", "-O3", "-DNDEBUG", *PIN_DEFINES, f"-I{prefix / 'include'}",
             f"-I{eigen}"]
    if mode == "native":
        flags += ["-march=native"]
        libs = []
        what = "header-only, g++ -O3 -march=native"
    else:
        flags += ["-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]
        libs = [f"-L{prefix / 'lib'}", "-lpinocchio_default", f"-Wl,-rpath,{prefix / 'lib'}"]
        what = "the wheel's libpinocchio_default.so (g++ -O3 for the loops)"
    key = hashlib.sha256("\0".join([source_text, cxx, *flags, *libs, cpu_id()]).encode())
    cache = cache_dir() / "bench"
    exe = cache / f"pin_timer_{mode}_{key.hexdigest()[:16]}"
    if _private(exe):
        return exe, what + " (cached)"
    try:
        cache.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError:
        pass
    if not _private(cache, regular=False):
        exe = tmp / exe.name                         # no private cache: build for this run
    source = tmp / "pin_timer.cpp"
    source.write_text(source_text)
    print(f"compiling Pinocchio's timer ({what}; once, cached after) ...", flush=True)
    start = time.perf_counter()
    staged = tmp / "pin_timer.staged"
    result = subprocess.run([cxx, *flags, str(source), "-o", str(staged), *libs],
                            capture_output=True, text=True)
    if result.returncode != 0:
        return None, "skipped: g++ failed: " + (result.stderr.strip().splitlines() or ["?"])[-1]
    shutil.move(str(staged), str(exe))
    return exe, f"{what} (compiled in {time.perf_counter() - start:.0f} s)"


def pin_model_file(pm, path: Path) -> None:
    """Write the Pinocchio model `pm` (revolute/prismatic z joints in a chain) as the text
    PIN_TIMER reads."""
    fmt = "%.17g"
    lines = [f"{pm.nv} " + " ".join(fmt % x for x in pm.gravity.linear)]
    for j in range(1, pm.njoints):
        kind = {"JointModelRZ": "R", "JointModelPZ": "P"}[pm.joints[j].shortname()]
        M, inertia = pm.jointPlacements[j], pm.inertias[j]
        numbers = [*M.rotation.ravel(), *M.translation, inertia.mass, *inertia.lever,
                   *inertia.inertia.ravel(), pm.armature[j - 1]]
        lines.append(f"{kind} {pm.parents[j]} " + " ".join(fmt % x for x in numbers))
    path.write_text("\n".join(lines) + "\n")


def c_states(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first state of the in-C timers (STATES_C at i < n)."""
    i = np.arange(n)
    return 0.001 * i - 0.7, 0.3 - 0.0005 * i, 0.1 + 0.0002 * i


def pin_alone(exe: Path, pm, tmp: Path):
    """((min, median) µs of computeRNEADerivatives, of computeABADerivatives) in C++,
    after checking its derivatives at the first state against Pinocchio's Python."""
    import pinocchio as pin
    model_file = tmp / "model.txt"
    pin_model_file(pm, model_file)
    rows, check = _run_timer([str(exe), str(model_file), str(K), str(PASSES), str(REPEAT)])
    data = pm.createData()
    q, qd, u = c_states(pm.nv)
    expected = np.concatenate([pin.computeRNEADerivatives(pm, data, q, qd, u)[0].ravel(),
                               pin.computeABADerivatives(pm, data, q, qd, u)[0].ravel()])
    assert check is not None and np.allclose(check, expected, rtol=1e-9, atol=1e-9), \
        "the C++ model differs from the Python one"
    return _min_median(rows, 0), _min_median(rows, 1)


def bench(name: str, tmp: Path, pin_exe: Path | None) -> None:
    import pinocchio as pin
    robot = load_robot(name)
    n = robot.n
    start = time.perf_counter()
    model = derive_model(robot, derivatives=True)
    derived = time.perf_counter()
    folder, lowered = generate(robot, tmp / name, model=model, force=True)
    generated = time.perf_counter()
    gen = codegen.load(folder, backend="c")
    loaded = time.perf_counter()
    ops = {f: lowered[f].ops.total for f in lowered}

    pm, data, _ = build(robot)
    pm.armature = NumericRobot(robot).armature
    data = pm.createData()
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-1, 1, (3, n))
    tau = gen.inverse_dynamics(q, qd, qdd)
    # The same physics up to friction: d tau/d q and M^-1 agree with Pinocchio's.
    assert np.allclose(gen.inverse_dynamics_derivatives(q, qd, qdd)[0],
                       pin.computeRNEADerivatives(pm, data, q, qd, qdd)[0], rtol=1e-8, atol=1e-8)
    assert np.allclose(gen.Minv(q), pin.computeMinverse(pm, data, q), rtol=1e-8, atol=1e-8)

    eye = np.eye(n)

    def pin_linearize():
        dq, dv, minv = pin.computeABADerivatives(pm, data, q, qd, tau)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = eye
        A[n:, :n] = dq
        A[n:, n:] = dv
        B = np.zeros((2 * n, n))
        B[n:] = minv
        return A, B

    rows = []

    def row(what, ours, theirs, count=""):
        rows.append((what, f"{ours[0]:.2f} / {ours[1]:.2f}",
                     f"{theirs[0]:.2f} / {theirs[1]:.2f}" if theirs else "",
                     f"{ours[0] / theirs[0]:.2f}" if theirs else "", str(count)))

    # one state: dynamics_derivatives, LDL^T, the solves and dM/dq . qdd (n^3 multiply-
    # adds); a batch calls dynamics and inverse_dynamics_derivatives instead
    fdd_ops = f"{ops['dynamics_derivatives']} + LDLᵀ + 4 solves + dM·q̈"
    pin_single = (per_call(lambda: pin.computeRNEADerivatives(pm, data, q, qd, qdd)),
                   per_call(lambda: pin.computeABADerivatives(pm, data, q, qd, tau)))
    row("inverse_dynamics_derivatives / computeRNEADerivatives",
        per_call(lambda: gen.inverse_dynamics_derivatives(q, qd, qdd)), pin_single[0],
        ops["inverse_dynamics_derivatives"])
    row("forward_dynamics_derivatives / computeABADerivatives",
        per_call(lambda: gen.forward_dynamics_derivatives(q, qd, tau)), pin_single[1], fdd_ops)
    # out= (the caller's arrays, as Pinocchio writes into its Data): no new result arrays
    outs = tuple(np.empty((n, n)) for _ in range(3))
    row("  inverse_dynamics_derivatives with out=",
        per_call(lambda: gen.inverse_dynamics_derivatives(q, qd, qdd, out=outs[:2])),
        pin_single[0], ops["inverse_dynamics_derivatives"])
    row("  forward_dynamics_derivatives with out=",
        per_call(lambda: gen.forward_dynamics_derivatives(q, qd, tau, out=outs)),
        pin_single[1], fdd_ops)
    row("Minv / computeMinverse", per_call(lambda: gen.Minv(q)),
        per_call(lambda: pin.computeMinverse(pm, data, q)), f"{ops['M']} + LDLᵀ + 1 solve")
    row("gravity_derivatives / computeGeneralizedGravityDerivatives",
        per_call(lambda: gen.gravity_derivatives(q)),
        per_call(lambda: pin.computeGeneralizedGravityDerivatives(pm, data, q)),
        ops["gravity_derivatives"])
    row("linearize / computeABADerivatives + A, B in numpy",
        per_call(lambda: gen.linearize(q, qd, tau)), per_call(pin_linearize), fdd_ops)

    Q, QD, QDD = rng.uniform(-1, 1, (3, BATCH, n))
    TAU = gen.inverse_dynamics(Q, QD, QDD)
    single = {r[0].split(" / ")[0]: r for r in rows}
    for what, call in (("inverse_dynamics_derivatives", lambda: gen.inverse_dynamics_derivatives(Q, QD, QDD)),
                       ("forward_dynamics_derivatives", lambda: gen.forward_dynamics_derivatives(Q, QD, TAU)),
                       ("linearize", lambda: gen.linearize(Q, QD, TAU))):
        ours = [t / BATCH for t in per_call(call, 1, 5)]
        theirs = tuple(float(x) for x in single[what][2].split(" / "))
        row(f"{what}, batch of {BATCH}, per state (Pinocchio: one Python call)", ours, theirs)

    idd_c, fdd_c = c_alone(folder, gen.name, n, tmp)
    pin_c = pin_alone(pin_exe, pm, tmp) if pin_exe else (None, None)
    row("inverse_dynamics_derivatives, C alone / computeRNEADerivatives, C++ alone", idd_c,
        pin_c[0])
    row("forward_dynamics_derivatives, C alone / computeABADerivatives, C++ alone", fdd_c,
        pin_c[1])

    print(f"\n{name} (n = {n}): µs per call, min / median of {REPEAT} repeats "
          "(ratio = eomgen / Pinocchio, by min)\n")
    print(f"generation: derive_model(derivatives=True) {derived - start:.1f} s + generate "
          f"{generated - derived:.1f} s = {generated - start:.1f} s; then codegen.load "
          f"{loaded - generated:.1f} s (the C build, on a cache miss)\n")
    print("| function | eomgen C (µs) | Pinocchio (µs) | ratio | ops |")
    print("|---|---:|---:|---:|---:|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


def main(argv: list[str]) -> None:
    modes = [a.split("=", 1)[1] for a in argv if a.startswith("--pin=")] or ["native"]
    if modes[-1] not in ("native", "wheel", "none"):
        raise SystemExit(f"--pin= takes native, wheel or none, not {modes[-1]!r}")
    names = [a for a in argv if not a.startswith("--")] or ["puma560", "panda"]
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="eomgen-bench-deriv-") as tmp:
        tmp = Path(tmp)
        pin_exe, note = pin_timer(modes[-1], tmp)
        print(f"Pinocchio C++ timer: {note}")
        for name in names:
            bench(name, tmp, pin_exe)
    print(f"\ntotal: {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
