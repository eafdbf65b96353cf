"""Benchmark: the generated C backend against Pinocchio, in one process, same states.

    python bench/c_backend.py [robot ...]        (default: puma560 panda; needs `pin`)

Prints, per robot, nanoseconds per call (min and median over repeats) of
  - single calls from Python, as a user writes them (timeit statements, no lambda): M vs
    pinocchio.crba, inverse_dynamics vs pinocchio.rnea, forward_dynamics vs
    pinocchio.aba, each also with out= (results into preallocated arrays, as Pinocchio
    writes into its Data);
  - a batch of 20 000 states: inverse_dynamics on (20000, n) arrays vs
    pinocchio.rneaInParallel on one thread, forward_dynamics vs abaInParallel, M alone,
    and the throughput of two threads over one;
  - the C functions alone, timed in C (clock_gettime around a loop over 256 states);
  - the binding mechanism: the CPython extension vs ctypes calling the same symbol, and
    vs cffi's API mode when cffi is installed; and the floor of any binding, an extension
    function that only returns a new n x n array (or, with out=, checks and returns it);
and the operation counts of the generated functions. Our M and tau include motor
inertia and friction (Puma560); Pinocchio's do not, so the comparison favours it.
"""

from __future__ import annotations

import ctypes
import json
import statistics
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from eomgen import codegen  # noqa: E402
from eomgen.codegen.build import compile_flags, compiler  # noqa: E402
from eomgen import load_robot  # noqa: E402
from eomgen.derive.tables.robot import zoo_path  # noqa: E402
from eomgen.derive.verify.pinocchio_model import build  # noqa: E402

BATCH = 20000

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{name}.h"
enum {{ K = 256, N = {n} }};
static double q[K * N], qd[K * N], qdd[K * N], out[4 * N * N];
static double now(void) {{ struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }}
int main(void) {{
    int i, r, it; double sink = 0;
    for (i = 0; i < K * N; ++i) {{ q[i] = 0.001 * i - 0.7; qd[i] = 0.3 - 0.0005 * i; qdd[i] = 0.1 + 0.0002 * i; }}
    for (r = 0; r < 7; ++r) {{
        double t0 = now();
        for (it = 0; it < 200; ++it) for (i = 0; i < K; ++i) {name}_M(q + N * i, out + N * N * (i & 3));
        double t1 = now();
        for (it = 0; it < 200; ++it) for (i = 0; i < K; ++i) {name}_inverse_dynamics(q + N * i, qd + N * i, qdd + N * i, out + N * (i & 3));
        double t2 = now();
        sink += out[1];
        printf("%.2f %.2f\n", (t1 - t0) / (200.0 * K) * 1e9, (t2 - t1) / (200.0 * K) * 1e9);
    }}
    return sink == 1234.5;
}}
"""


def per_call(f, number, repeat=7, names=None):
    """(min, median) ns of one call of f: a callable, or a statement (a call as a user
    writes it, without a lambda's ~30 ns around it) evaluated in `names`."""
    times = [t / number * 1e9 for t in timeit.repeat(f, number=number, repeat=repeat,
                                                    globals=names)]
    return min(times), statistics.median(times)


def interleaved(statements, names, number=20000, rounds=7):
    """{statement: (min, median) ns per call}, the statements timed in turn, `rounds`
    times: a burst of load on this shared VM then slows one round of every statement,
    not all the repeats of one."""
    times = {s: [] for s in statements}
    for _ in range(rounds):
        for s in statements:
            times[s].append(timeit.timeit(s, number=number, globals=names) / number * 1e9)
    return {s: (min(t), statistics.median(t)) for s, t in times.items()}


def c_alone(folder: Path, name: str, n: int) -> tuple[tuple[float, float], tuple[float, float]]:
    cc = compiler()
    with tempfile.TemporaryDirectory() as tmp:
        main = Path(tmp) / "timer.c"
        main.write_text(TIMER.format(name=name, n=n))
        exe = Path(tmp) / "timer"
        subprocess.run([*cc, *compile_flags(), f"-I{folder}", str(main), str(folder / f"{name}.c"),
                        "-o", str(exe), "-lm"], check=True)
        rows = [tuple(map(float, line.split()))
                for line in subprocess.run([str(exe)], check=True, capture_output=True,
                                           text=True).stdout.split("\n") if line]
    m, t = zip(*rows)
    return (min(m), statistics.median(m)), (min(t), statistics.median(t))


def ctypes_M(lib_path: str, name: str, n: int):
    lib = ctypes.CDLL(lib_path)
    f = getattr(lib, f"{name}_M")
    f.argtypes, f.restype = [ctypes.c_void_p, ctypes.c_void_p], None

    def M(q):   # the same checks as the extension: convert, check the shape, new output
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (n,):
            raise ValueError(f"M: q must have shape ({n},)")
        out = np.empty((n, n))
        f(q.ctypes.data, out.ctypes.data)
        return out
    return M


def rigid_variant(name: str, tmp: Path) -> Path:
    """The zoo table without motors and friction (what pinocchio.rnea models), generated
    into tmp; returns the generated folder."""
    import tomllib

    from eomgen.derive.export import generate
    import warnings

    from eomgen.derive.errors import TableWarning
    warnings.filterwarnings("ignore", category=TableWarning)   # the zoo's documented values
    data = tomllib.loads(zoo_path(name).read_text())
    data["name"] = f"{name}_rigid"
    for link in data["links"]:
        for key in ("motor_inertia", "gear_ratio", "viscous", "coulomb"):
            link.pop(key, None)
    table = tmp / f"{name}_rigid.json"
    table.write_text(json.dumps(data))
    return generate(load_robot(str(table)), tmp / "out")[0]


def cffi_M(folder: Path, name: str, n: int, tmp: Path):
    """M through cffi's API mode (compiled from the same source), with the same checks;
    None when cffi is not installed."""
    try:
        import cffi
    except ImportError:
        return None
    ffi = cffi.FFI()
    ffi.cdef(f"void {name}_M(const double *q, double *out);")
    module = f"_bench_cffi_{name}"
    ffi.set_source(module, f'#include "{name}.h"', sources=[str(folder / f"{name}.c")],
                   include_dirs=[str(folder)], extra_compile_args=list(compile_flags()), libraries=["m"])
    ffi.compile(tmpdir=str(tmp), verbose=False)
    sys.path.insert(0, str(tmp))
    lib = __import__(module).lib
    f = getattr(lib, f"{name}_M")

    def M(q):
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (n,):
            raise ValueError(f"M: q must have shape ({n},)")
        out = np.empty((n, n))
        f(ffi.from_buffer("double[]", q), ffi.from_buffer("double[]", out))
        return out
    return M


FLOOR = r"""
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
/* What any binding of M(q) must do at least: take one exact float64 array of n entries
   and return a new n x n array (left uninitialised: no computation); and with out=, take
   it by keyword, check it is an exact C-contiguous writeable float64 array of n x n
   entries and return it. */
static PyObject *floor_M(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{{
    npy_intp dims[2] = {{{n}, {n}}};
    (void)self;
    if (nargs != 1 || !PyArray_CheckExact(args[0]) || PyArray_TYPE((PyArrayObject *)args[0]) != NPY_DOUBLE
        || PyArray_SIZE((PyArrayObject *)args[0]) != {n}) {{
        PyErr_SetString(PyExc_TypeError, "floor_M: one float64 array of {n}");
        return NULL;
    }}
    return PyArray_SimpleNew(2, dims, NPY_DOUBLE);
}}
static PyObject *floor_M_out(PyObject *self, PyObject *const *args, Py_ssize_t nargs,
                             PyObject *kwnames)
{{
    PyArrayObject *o;
    (void)self;
    if (nargs != 1 || !kwnames || PyTuple_GET_SIZE(kwnames) != 1 || !PyArray_CheckExact(args[0])
        || PyArray_TYPE((PyArrayObject *)args[0]) != NPY_DOUBLE
        || PyArray_SIZE((PyArrayObject *)args[0]) != {n} || !PyArray_CheckExact(args[1])) {{
        PyErr_SetString(PyExc_TypeError, "floor_M_out: one float64 array of {n}, and out=");
        return NULL;
    }}
    o = (PyArrayObject *)args[1];
    if (PyArray_TYPE(o) != NPY_DOUBLE || !PyArray_ISCARRAY(o) || PyArray_SIZE(o) != {n} * {n}) {{
        PyErr_SetString(PyExc_TypeError, "floor_M_out: out must be a float64 array of {n} x {n}");
        return NULL;
    }}
    Py_INCREF(o);
    return (PyObject *)o;
}}
static PyMethodDef methods[] = {{{{"M", (PyCFunction)(void (*)(void))floor_M, METH_FASTCALL, ""}},
                                 {{"M_out", (PyCFunction)(void (*)(void))floor_M_out,
                                   METH_FASTCALL | METH_KEYWORDS, ""}},
                                 {{NULL, NULL, 0, NULL}}}};
static struct PyModuleDef module = {{PyModuleDef_HEAD_INIT, "{module}", "", -1, methods}};
PyMODINIT_FUNC PyInit_{module}(void) {{ import_array(); return PyModule_Create(&module); }}
"""


def floor_M(n: int, tmp: Path):
    """The binding floor (FLOOR): CPython extension functions that take q and return a
    new n x n array, or take q and out= and return out, without computing anything,
    built with the extension's flags; (the first, the second)."""
    import importlib.util
    import sysconfig
    module = f"_bench_floor{n}"
    src = tmp / f"{module}.c"
    src.write_text(FLOOR.format(n=n, module=module))
    so = tmp / (module + sysconfig.get_config_var("EXT_SUFFIX"))
    subprocess.run([*compiler(), *compile_flags(), "-shared", "-fPIC",
                    f"-I{sysconfig.get_paths()['include']}", f"-I{np.get_include()}",
                    str(src), "-o", str(so)], check=True)
    spec = importlib.util.spec_from_file_location(module, so)
    lib = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(lib)
    return lib.M, lib.M_out


def bench(name: str, folder: Path | None = None) -> list[tuple[str, str, str, str]]:
    import pinocchio as pin
    folder = folder or REPO / "generated" / name
    robot = load_robot(name)
    n = robot.n
    gen = codegen.load(folder, backend="c")
    model, data, _ = build(robot, {})
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-1, 1, (3, n))
    rows = []

    def row(what, ours, theirs):
        rows.append((what, f"{ours[0]:.0f} / {ours[1]:.0f}",
                     f"{theirs[0]:.0f} / {theirs[1]:.0f}" if theirs else "",
                     f"{ours[0] / theirs[0]:.2f}" if theirs else ""))

    M_out, tau_out, qdd_out = np.empty((n, n)), np.empty(n), np.empty(n)
    tau0 = gen.inverse_dynamics(q, qd, qdd) + 1.0
    names = {"gen": gen, "pin": pin, "model": model, "data": data, "q": q, "qd": qd,
             "qdd": qdd, "tau0": tau0, "M_out": M_out, "tau_out": tau_out, "qdd_out": qdd_out}

    single = interleaved([
        "pin.crba(model, data, q)", "pin.rnea(model, data, q, qd, qdd)",
        "pin.aba(model, data, q, qd, tau0)", "gen.M(q)", "gen.M(q, out=M_out)",
        "gen.inverse_dynamics(q, qd, qdd)", "gen.inverse_dynamics(q, qd, qdd, out=tau_out)",
        "gen.forward_dynamics(q, qd, tau0)", "gen.forward_dynamics(q, qd, tau0, out=qdd_out)"],
        names)

    def call(statement):
        return single[statement] if statement in single else per_call(statement, 20000,
                                                                     names=names)

    crba, rnea = call("pin.crba(model, data, q)"), call("pin.rnea(model, data, q, qd, qdd)")
    aba = call("pin.aba(model, data, q, qd, tau0)")
    row("M(q), one call from Python", call("gen.M(q)"), crba)
    row("  the same with out= (no new array)", call("gen.M(q, out=M_out)"), crba)
    row("inverse_dynamics, one call from Python", call("gen.inverse_dynamics(q, qd, qdd)"), rnea)
    row("  the same with out=", call("gen.inverse_dynamics(q, qd, qdd, out=tau_out)"), rnea)
    row("forward_dynamics vs aba, one call from Python",
        call("gen.forward_dynamics(q, qd, tau0)"), aba)
    row("  the same with out=", call("gen.forward_dynamics(q, qd, tau0, out=qdd_out)"), aba)
    Q, QD, QDD = rng.uniform(-1, 1, (3, BATCH, n))
    pool = pin.ModelPool(model, 1)
    Qf, QDf, QDDf = (np.asfortranarray(x.T) for x in (Q, QD, QDD))
    tau = np.zeros((n, BATCH), order="F")
    # one thread each (threads=1: ours would split the batch across the cores by default;
    # bench/threads.py compares two)
    ours = [t / BATCH for t in per_call(lambda: gen.inverse_dynamics(Q, QD, QDD, threads=1), 1, 9)]
    theirs = [t / BATCH for t in per_call(lambda: pin.rneaInParallel(1, pool, Qf, QDf, QDDf, tau),
                                          1, 9)]
    row(f"inverse_dynamics, batch of {BATCH}, per state, 1 thread", ours, theirs)
    TAU = gen.inverse_dynamics(Q, QD, QDD) + rng.uniform(-1, 1, (BATCH, n))
    TAUf = np.asfortranarray(TAU.T)
    ours = [t / BATCH for t in per_call(lambda: gen.forward_dynamics(Q, QD, TAU, threads=1), 1, 9)]
    theirs = [t / BATCH for t in per_call(lambda: pin.abaInParallel(1, pool, Qf, QDf, TAUf), 1, 9)]
    row(f"forward_dynamics vs abaInParallel, batch of {BATCH}, per state, 1 thread", ours, theirs)
    row(f"M, batch of {BATCH}, per state, 1 thread",
        [t / BATCH for t in per_call(lambda: gen.M(Q, threads=1), 1, 9)], None)
    two = [t / BATCH for t in per_call(lambda: gen.inverse_dynamics(Q, QD, QDD, threads=2), 1, 9)]
    one = [t / BATCH for t in per_call(lambda: gen.inverse_dynamics(Q, QD, QDD, threads=1), 1, 9)]
    rows.append((f"inverse_dynamics, batch of {BATCH}: throughput of 2 threads / 1 thread",
                 f"{one[0] / two[0]:.2f}x", "", ""))
    cname = gen.name
    m_alone, t_alone = c_alone(folder, cname, n)
    row("M, C alone", m_alone, None)
    row("inverse_dynamics, C alone", t_alone, None)
    via_ctypes = ctypes_M(gen.__file__, cname, n)
    assert np.array_equal(via_ctypes(q), gen.M(q))
    row("M via ctypes on the same .so (vs the extension)", per_call(lambda: via_ctypes(q), 20000),
        per_call(lambda: gen.M(q), 20000))
    with tempfile.TemporaryDirectory() as tmp:
        names["floor"], names["floor_out"] = floor_M(n, Path(tmp))
        row("binding floor: an extension that returns a new n x n array and computes "
            "nothing (vs M from Python)", call("floor(q)"), call("gen.M(q)"))
        row("  and with out=: it checks out and returns it (vs M with out=)",
            call("floor_out(q, out=M_out)"), call("gen.M(q, out=M_out)"))
    with tempfile.TemporaryDirectory() as tmp:
        via_cffi = cffi_M(folder, cname, n, Path(tmp))
        if via_cffi is not None:
            assert np.array_equal(via_cffi(q), gen.M(q))
            row("M via cffi API mode (vs the extension)", per_call(lambda: via_cffi(q), 20000),
                per_call(lambda: gen.M(q), 20000))
    return rows


def main(argv: list[str]) -> None:
    names = argv or ["puma560", "panda"]
    runs = [(name, None) for name in names]
    tmp = Path(tempfile.mkdtemp(prefix="eomgen-bench-"))
    if "puma560" in names:
        runs.append(("puma560", rigid_variant("puma560", tmp)))
    for name, folder in runs:
        rows = bench(name, folder)
        folder = folder or REPO / "generated" / name
        ops = json.loads((folder / "manifest.json").read_text())["operations"]
        label = folder.name + (" (no motors, no friction: the same physics as pinocchio.rnea)"
                               if folder.name.endswith("_rigid") else "")
        print(f"\n{label}: ns per call, min / median (ratio = ours / theirs, by min)\n")
        print("| measurement | eomgen C | Pinocchio (or extension) | ratio |")
        print("|---|---:|---:|---:|")
        for r in rows:
            print("| " + " | ".join(r) + " |")
        print("\noperations: " + ", ".join(f"{k} {v['total']}" for k, v in sorted(ops.items())))


if __name__ == "__main__":
    main(sys.argv[1:])
