"""Benchmark: the generated JAX and CasADi backends beside C and numpy, in one process,
at the same seeded states.

    python bench/jax_casadi.py [--quick] [--no-derivatives] [robot ...]
                                      (default: puma560 panda; needs jax and casadi)

Per robot, the module is generated (derive_model(robot, derivatives=True), then
generate(..., backend="numpy,c,jax,casadi") into a temporary folder) and loaded with
each backend. First, at one seeded state, the JAX, C and CasADi results of
inverse_dynamics, M, forward_dynamics and inverse_dynamics_derivatives must agree with
numpy's to 1e-10 (relative to the largest entry, or absolute below 1), and
jax.jacfwd(inverse_dynamics) with the generated derivatives, and every batch result
timed below with C's on the same batch; otherwise the script stops with a message. Then, microseconds per state (batches) or per call (single states),
min / median over 7 repeats (3 with --quick):
  - batches of 10 000 seeded states, (10000, n) arrays: the C extension, numpy, the
    jitted JAX function (jax.jit(f), arguments already on the device, up to
    block_until_ready), jax.jit(jax.vmap(f)) of the same function called unbatched,
    and CasADi's f.map(10000) serial and f.map(10000, "thread", 2), on n x 10000 DM
    arguments converted beforehand; for inverse_dynamics and forward_dynamics, and for
    the derivatives: the generated inverse_dynamics_derivatives (C, numpy, JAX) beside
    jax.jit(jax.vmap(jax.jacfwd(inverse_dynamics, argnums=(0, 1)))), JAX's own
    forward-mode derivative of the generated inverse_dynamics;
  - single states: the C extension, numpy, the jitted JAX function on (n,) device
    arrays (its latency; beside that of a jitted x + 1, JAX's dispatch floor) and the
    CasADi Function called with numbers, numpy arrays (each converted to DM on the
    call) and DM (the result is a DM either way);
  - the ratio to C of the same row kind (batch per state, or single call), by minima.
Compile and build times, in seconds: for each jitted JAX variant, the wall time of its
first call (tracing, lowering to StableHLO, XLA's compile and one run), split by JAX's
monitoring events; a jacfwd whose first call takes more than 60 s is not timed further
(a note says so; the compile itself is not interrupted). For CasADi, codegen.load of
the casadi backend, which builds every casadi.Function from SX at import (min / median
over as many fresh imports as repeats). And the generation time and the C build (cached
in codegen.build's cache after the first run).

--no-derivatives generates without derivatives (faster; no derivative rows). XLA's CPU
backend may split a batch across the cores (its compiled HLO says
outer_dimension_partitions); C, numpy and CasADi's serial map use one. A note line
gives the machine (CPU count and model, load average at the start) and the versions.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from eomgen import codegen  # noqa: E402
from eomgen import load_robot  # noqa: E402
from eomgen.derive.export import generate  # noqa: E402
from eomgen.derive.model import derive_model  # noqa: E402

BATCH = 10000
REPEAT = 7
QUICK_REPEAT = 3
TOLERANCE = 1e-10
JACFWD_LIMIT = 60.0       # seconds of first call after which jacfwd is not timed further

# JAX's monitoring events of a first call: tracing, lowering, XLA's compile.
EVENTS = (("trace", "/jax/core/compile/jaxpr_trace_duration"),
          ("lower", "/jax/core/compile/jaxpr_to_mlir_module_duration"),
          ("compile", "/jax/core/compile/backend_compile_duration"))


def per_call(f, number: int | None = None, repeat: int = REPEAT) -> tuple[float, float]:
    """(min, median) microseconds per call of f over `repeat` runs of `number` calls
    (by default enough calls for about 30 ms a run)."""
    if number is None:
        once = timeit.timeit(f, number=20) / 20
        number = max(20, int(0.03 / max(once, 1e-9)))
    times = [t / number * 1e6 for t in timeit.repeat(f, number=number, repeat=repeat)]
    return min(times), statistics.median(times)


def per_state(f, repeat: int) -> tuple[float, float]:
    """(min, median) microseconds per state of f, one call on a batch of BATCH states."""
    f()                                                   # warm: allocation, caches
    best, median = per_call(f, 1, repeat)
    return best / BATCH, median / BATCH


class Events:
    """The durations of JAX's compile events, summed by stage since the last reset."""

    def __init__(self, jax):
        self.seconds: dict[str, float] = {}
        jax.monitoring.register_event_duration_secs_listener(self._record)

    def _record(self, event: str, duration: float, **kwargs) -> None:
        self.seconds[event] = self.seconds.get(event, 0.0) + duration

    def first_call(self, call) -> dict[str, float]:
        """{stage: s} of call(), the first call of a fresh jitted function, and "total"."""
        self.seconds = {}
        start = time.perf_counter()
        call()
        total = time.perf_counter() - start
        return {**{stage: self.seconds.get(event, 0.0) for stage, event in EVENTS},
                "total": total}


def check(what: str, got, expected) -> None:
    """Stop unless `got` equals `expected` to TOLERANCE (relative to the largest entry
    of expected, absolute below 1)."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    if got.shape != expected.shape:
        raise SystemExit(f"{what}: shape {got.shape}, numpy's is {expected.shape}")
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    error = float(np.max(np.abs(got - expected), initial=0.0))
    if not error <= TOLERANCE * scale:                    # also catches NaN
        raise SystemExit(f"{what}: differs from numpy by {error:.3g} (more than "
                         f"{TOLERANCE:g} x {scale:.3g}) at the seeded state; not timing it")


def casadi_values(cas, name: str, *args) -> tuple[np.ndarray, ...]:
    """The CasADi function `name` at numpy arguments, as numpy arrays of numpy's shapes."""
    out = getattr(cas, name)(*args)
    out = out if isinstance(out, tuple) else (out,)
    return tuple(np.array(o).reshape(shape) for o, shape in zip(out, cas.shapes[name]))


def load_casadi(folder: Path, repeat: int):
    """(module, (min, median) s of codegen.load(folder, "casadi"), first load s): each
    load after the first is a fresh import (the module is dropped from sys.modules)."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        cas = codegen.load(folder, backend="casadi")
        times.append(time.perf_counter() - start)
        if len(times) < repeat:
            del sys.modules[cas.__name__]
    return cas, (min(times), statistics.median(times)), times[0]


def bench(name: str, tmp: Path, repeat: int, derivatives: bool, events: Events) -> None:
    import casadi
    import jax
    import jax.numpy as jnp

    robot = load_robot(name)
    n = robot.n
    start = time.perf_counter()
    model = derive_model(robot, derivatives=derivatives)
    folder, lowered = generate(robot, tmp / name, model=model, force=True,
                               backend="numpy,c,jax,casadi")
    generated = time.perf_counter()
    c = codegen.load(folder, backend="c")
    built = time.perf_counter()
    npy = codegen.load(folder, backend="numpy")
    jx = codegen.load(folder, backend="jax")
    cas, cas_load, cas_first = load_casadi(folder, repeat)
    ops = {f: lowered[f].ops.total for f in lowered}

    functions = ["inverse_dynamics", "M", "forward_dynamics"]
    functions += ["inverse_dynamics_derivatives"] if derivatives else []

    # One seeded state: every backend against numpy.
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-1, 1, (3, n))
    tau = npy.inverse_dynamics(q, qd, qdd)
    state = {"inverse_dynamics": (q, qd, qdd), "M": (q,), "forward_dynamics": (q, qd, tau),
             "inverse_dynamics_derivatives": (q, qd, qdd)}
    for f in functions:
        args = state[f]
        expected = getattr(npy, f)(*args)
        expected = expected if isinstance(expected, tuple) else (expected,)
        c_out, jax_out = getattr(c, f)(*args), getattr(jx, f)(*map(jnp.asarray, args))
        for backend, out in (("C", c_out), ("JAX", jax_out),
                             ("CasADi", casadi_values(cas, f, *args))):
            out = out if isinstance(out, tuple) else (out,)
            for k, (got, want) in enumerate(zip(out, expected, strict=True)):
                check(f"{name}: {backend} {f} (result {k})", got, want)
    jacfwd = jax.jacfwd(jx.inverse_dynamics, argnums=(0, 1))
    if derivatives:
        for k, (got, want) in enumerate(zip(jacfwd(*map(jnp.asarray, (q, qd, qdd))),
                                            npy.inverse_dynamics_derivatives(q, qd, qdd))):
            check(f"{name}: jax.jacfwd(inverse_dynamics) (argument {k})", got, want)

    # The batch, the same arrays for every backend.
    Q, QD, QDD = rng.uniform(-1, 1, (3, BATCH, n))
    TAU = c.inverse_dynamics(Q, QD, QDD)
    batch = {"inverse_dynamics": (Q, QD, QDD), "forward_dynamics": (Q, QD, TAU),
             "inverse_dynamics_derivatives": (Q, QD, QDD)}
    on_device = {f: tuple(jax.device_put(a) for a in args) for f, args in batch.items()}
    as_dm = {f: tuple(casadi.DM(a.T) for a in args) for f, args in batch.items()}
    single_device = {f: tuple(jax.device_put(a) for a in args) for f, args in state.items()}

    rows: list[tuple[str, str, str]] = []
    compiles: list[tuple[str, dict[str, float] | None, str]] = []
    notes: list[str] = []

    def row(what, times, reference=None):
        ratio = f"{times[0] / reference[0]:.2f}" if reference else ""
        rows.append((what, f"{times[0]:.3f} / {times[1]:.3f}", ratio))

    def jitted(label, fn, args):
        """fn jitted, its first call on args timed (compile), then checked against C."""
        j = jax.jit(fn)
        stages = events.first_call(lambda: jax.block_until_ready(j(*args)))
        compiles.append((label, stages, ""))
        return j, stages

    def same_as_c(what, got, expected):
        got = got if isinstance(got, tuple) else (got,)
        expected = expected if isinstance(expected, tuple) else (expected,)
        for g, e in zip(got, expected, strict=True):
            check(f"{name}: {what}, batch", g, e)

    for f in ("inverse_dynamics", "forward_dynamics"):
        args, dev, dm = batch[f], on_device[f], as_dm[f]
        expected = getattr(c, f)(*args)
        c_batch = per_state(lambda: getattr(c, f)(*args), repeat)
        row(f"{f}: C, batch of {BATCH}, per state", c_batch, c_batch)
        row(f"{f}: numpy, batch, per state", per_state(lambda: getattr(npy, f)(*args), repeat),
            c_batch)
        for label, fn in ((f"jax.jit({f})", getattr(jx, f)),
                          (f"jax.jit(jax.vmap({f}))", jax.vmap(getattr(jx, f)))):
            j, _ = jitted(f"{label}, batch of {BATCH}", fn, dev)
            same_as_c(label, j(*dev), expected)
            row(f"{f}: {label}, batch, per state",
                per_state(lambda: j(*dev).block_until_ready(), repeat), c_batch)
        for label, mapped in (("map(N)", getattr(cas, f).map(BATCH)),
                              ('map(N, "thread", 2)', getattr(cas, f).map(BATCH, "thread", 2))):
            same_as_c(f"CasADi {f}.{label}", np.array(mapped(*dm)).T, expected)
            row(f"{f}: CasADi {label}, DM arguments, per state",
                per_state(lambda: mapped(*dm), repeat), c_batch)

    if derivatives:
        f = "inverse_dynamics_derivatives"
        args, dev = batch[f], on_device[f]
        expected = c.inverse_dynamics_derivatives(*args)
        c_batch = per_state(lambda: c.inverse_dynamics_derivatives(*args), repeat)
        row(f"{f}: C, batch, per state", c_batch, c_batch)
        row(f"{f}: numpy, batch, per state",
            per_state(lambda: npy.inverse_dynamics_derivatives(*args), repeat), c_batch)
        j, _ = jitted(f"jax.jit({f}), batch of {BATCH}", jx.inverse_dynamics_derivatives, dev)
        same_as_c(f"jax.jit({f})", j(*dev), expected)
        row(f"{f}: jax.jit({f}), batch, per state",
            per_state(lambda: jax.block_until_ready(j(*dev)), repeat), c_batch)
    else:
        args, dev, c_batch = batch["inverse_dynamics"], on_device["inverse_dynamics"], None
    label = "jax.jit(jax.vmap(jax.jacfwd(inverse_dynamics, argnums=(0, 1))))"
    j, stages = jitted(f"{label}, batch of {BATCH}", jax.vmap(jacfwd), dev)
    if stages["total"] > JACFWD_LIMIT:
        notes.append(f"{label}: first call {stages['total']:.0f} s > {JACFWD_LIMIT:.0f} s, "
                     "not timed")
    else:
        if derivatives:
            same_as_c(label, j(*dev), expected)
        row(f"d tau/d (q, qd): {label}, batch, per state",
            per_state(lambda: jax.block_until_ready(j(*dev)), repeat), c_batch)

    for f in ("inverse_dynamics", "forward_dynamics"):
        args, dev = state[f], single_device[f]
        c_single = per_call(lambda: getattr(c, f)(*args), repeat=repeat)
        row(f"{f}: C, one state, per call", c_single, c_single)
        row(f"{f}: numpy, one state, per call",
            per_call(lambda: getattr(npy, f)(*args), repeat=repeat), c_single)
        j, _ = jitted(f"jax.jit({f}), one state", getattr(jx, f), dev)
        row(f"{f}: jax.jit({f}), one state, per call (latency)",
            per_call(lambda: j(*dev).block_until_ready(), repeat=repeat), c_single)
        row(f"{f}: CasADi Function, numpy arguments (DM out), per call",
            per_call(lambda: getattr(cas, f)(*args), repeat=repeat), c_single)
        dm = tuple(casadi.DM(a) for a in args)
        row(f"{f}: CasADi Function, DM arguments, per call",
            per_call(lambda: getattr(cas, f)(*dm), repeat=repeat), c_single)
    floor = jax.jit(lambda x: x + 1.0)
    x = single_device["M"][0]
    floor(x).block_until_ready()
    row("jax.jit(lambda x: x + 1.0), one state, per call (JAX's dispatch floor)",
        per_call(lambda: floor(x).block_until_ready(), repeat=repeat))

    counts = ", ".join(f"{f} {ops[f]}" for f in functions if f in ops)
    print(f"\n## {name} (n = {n})\n")
    print(f"generation (derive_model{'(derivatives=True)' if derivatives else ''} + generate, "
          f"4 backends): {generated - start:.1f} s; C build or cache: {built - generated:.1f} s; "
          f"ops after CSE: {counts}; forward_dynamics = M + nonlinear_effects "
          f"({ops['M']} + {ops['nonlinear_effects']}) + LDLᵀ + 1 solve\n")
    print(f"µs per state (batch) or per call (one state), min / median of {repeat} repeats; "
          "/ C: by minima, against C's batch or C's single call\n")
    print("| what | µs, min / median | / C |")
    print("|---|---:|---:|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print("\nfirst calls of the jitted JAX functions and the CasADi module's build, seconds\n")
    print("| what | trace | lower | XLA compile | first call, total |")
    print("|---|---:|---:|---:|---:|")
    for what, s, _ in compiles:
        print(f"| {what} | {s['trace']:.2f} | {s['lower']:.2f} | {s['compile']:.2f} | "
              f"{s['total']:.2f} |")
    print(f"| codegen.load(backend=\"casadi\"): every casadi.Function built from SX at import "
          f"({len(cas.__all__)} names), min / median of {repeat} imports | | | | "
          f"{cas_load[0]:.2f} / {cas_load[1]:.2f} (first {cas_first:.2f}) |")
    for note in notes:
        print(f"\nnote: {note}")


def machine_note() -> str:
    import casadi
    import jax
    import jaxlib
    model = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            model = next((ln.split(":", 1)[1].strip() for ln in f
                          if ln.startswith("model name")), "")
    except OSError:
        pass
    load = " ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    return (f"machine: {os.cpu_count()} CPUs ({model or platform.machine()}), load average "
            f"{load} at the start; Python {platform.python_version()}, numpy "
            f"{np.__version__}, jax {jax.__version__} (jaxlib {jaxlib.__version__}, "
            f"{jax.devices()[0].platform}, x64 {jax.config.jax_enable_x64}), casadi "
            f"{casadi.__version__}")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=["puma560", "panda"])
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK_REPEAT} repeats instead of {REPEAT}")
    parser.add_argument("--no-derivatives", action="store_true",
                        help="generate without derivatives (no derivative rows)")
    args = parser.parse_args(argv)
    try:
        import casadi  # noqa: F401
        import jax
    except ModuleNotFoundError as exc:
        raise SystemExit(f"{exc.name} is not installed: pip install 'eomgen[jax,casadi]'")
    jax.config.update("jax_enable_x64", True)
    events = Events(jax)
    print(machine_note())
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="eomgen-bench-jax-casadi-") as tmp:
        for name in args.robots:
            bench(name, Path(tmp), QUICK_REPEAT if args.quick else REPEAT,
                  not args.no_derivatives, events)
    print(f"\ntotal: {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
