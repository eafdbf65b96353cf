"""Benchmark: batches of the C backend split across threads (the `threads=` keyword),
against Pinocchio's rneaInParallel / abaInParallel.

    python bench/threads.py [robot ...]          (default: puma560 panda)

Prints, per robot, a Markdown table: microseconds per state (min and median of 21
repeats) of inverse_dynamics and forward_dynamics on a batch of 20 000 states with
threads=1 and threads=2, and the throughput ratio (1 thread's time over 2 threads', by
min); Pinocchio's parallel RNEA and ABA on the same states with 1 and 2 threads when the
installed `pin` has them (else a note). Then, at the smallest batch the binding splits in
two (2 * MIN_CHUNK states), the same for the cheapest and the dearest functions: where
the threshold starts threads, they should pay.

The repeats of threads=1 and threads=2 alternate, so that a burst of other work slows
both; on Linux the CPU time other processes took meanwhile is printed under each table
(the ratio needs two idle cores: on a loaded machine both threads share one). Each robot
is generated afresh into a temporary folder (the same derivation as the committed
generated/). Our M and tau include motor inertia and friction (Puma 560); Pinocchio's do
not, so the comparison favours it.
"""

from __future__ import annotations

import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from eomgen import codegen  # noqa: E402
from eomgen import load_robot  # noqa: E402
from eomgen.derive.export import generate  # noqa: E402

BATCH = 20000
REPEAT = 21     # a shared VM: the min of more repeats is steadier
THREADS = (1, 2)


def min_chunk() -> int:
    """MIN_CHUNK of the binding template: a batch gets one thread per MIN_CHUNK states."""
    text = (REPO / "codegen" / "templates" / "c" / "binding.c.jinja").read_text()
    return int(re.search(r"#define MIN_CHUNK (\d+)", text).group(1))


def per_state(calls: dict, count: int, repeat: int = REPEAT) -> dict:
    """{key: (min, median)} microseconds per state of each of `calls` ({key: f}), f doing
    `count` states; the repeats of the calls alternate."""
    number = max(1, BATCH // count)
    times = {key: [] for key in calls}
    for _ in range(repeat):
        for key, f in calls.items():
            start = time.perf_counter()
            for _ in range(number):
                f()
            times[key].append((time.perf_counter() - start) / number / count * 1e6)
    return {key: (min(t), statistics.median(t)) for key, t in times.items()}


class Others:
    """CPU time other processes took while in the block, in cores (Linux: /proc/stat less
    this process's own time); None elsewhere."""

    def __enter__(self):
        self.start = self._sample()
        return self

    def __exit__(self, *exc):
        end = self._sample()
        self.cores = None if None in (self.start, end) else max(0.0, (
            (end[0] - self.start[0]) - (end[1] - self.start[1])) / (end[2] - self.start[2]))

    @staticmethod
    def _sample():
        try:
            with open("/proc/stat", encoding="ascii") as f:
                ticks = [int(x) for x in f.readline().split()[1:]]
        except OSError:
            return None
        t = os.times()
        busy = (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")
        return busy, t.user + t.system, time.perf_counter()


def pinocchio_rows(robot, q, qd, qdd, tau) -> tuple[list[tuple[str, dict]], str | None]:
    """Rows of pin.rneaInParallel / abaInParallel per thread count, or a note why none."""
    try:
        import pinocchio as pin
    except ImportError:
        return [], "Pinocchio (pip package pin) is not installed: no comparison."
    if not all(hasattr(pin, f) for f in ("rneaInParallel", "abaInParallel", "ModelPool")):
        return [], (f"pin {pin.__version__} has no rneaInParallel / abaInParallel "
                    "(built without OpenMP): no comparison.")
    from eomgen.derive.verify.pinocchio_model import build
    model, _, _ = build(robot, {})
    pool = pin.ModelPool(model, max(THREADS))       # one model/data per thread
    # (nq, batch) column-major: one state per contiguous column
    Q, QD, QDD, TAU = (np.asfortranarray(x.T) for x in (q, qd, qdd, tau))
    out = np.zeros((model.nv, len(q)), order="F")
    rows = []
    for label, f, args in (("Pinocchio rneaInParallel", pin.rneaInParallel, (Q, QD, QDD, out)),
                           ("Pinocchio abaInParallel", pin.abaInParallel, (Q, QD, TAU, out))):
        rows.append((label, per_state({t: lambda f=f, args=args, t=t: f(t, pool, *args)
                                       for t in THREADS}, len(q))))
    return rows, None


def batch_rows(gen, robot, q, qd, qdd) -> list[tuple[str, dict]]:
    tau = gen.inverse_dynamics(q, qd, qdd)
    rows = []
    for fn, args in (("inverse_dynamics", (q, qd, qdd)), ("forward_dynamics", (q, qd, tau))):
        f = getattr(gen, fn)
        want = f(*args, threads=1)
        assert all(np.array_equal(f(*args, threads=t), want) for t in THREADS), fn
        rows.append((f"eomgen C {fn}", per_state({t: lambda f=f, args=args, t=t:
                                                  f(*args, threads=t) for t in THREADS},
                                                 len(q))))
    theirs, note = pinocchio_rows(robot, q, qd, qdd, tau)
    return rows + theirs, note


def threshold_rows(gen, n: int, rng) -> list[tuple[str, dict]]:
    """At 2 * MIN_CHUNK states (the smallest batch split in two): the cheapest functions
    and the dearest, with 1 and 2 threads (min of 15)."""
    q, qd, qdd = rng.uniform(-1, 1, (3, 2 * min_chunk(), n))
    rows = []
    for fn, args in (("friction", (qd,)), ("gravity", (q,)), ("M", (q,)),
                     ("inverse_dynamics", (q, qd, qdd))):
        f = getattr(gen, fn)
        rows.append((fn, per_state({t: lambda f=f, args=args, t=t: f(*args, threads=t)
                                    for t in THREADS}, len(q), 15)))
    return rows


def table(title: str, rows: list[tuple[str, dict]], others: Others) -> None:
    print(f"\n{title}\n")
    print("| function | threads=1 | threads=2 | ratio |")
    print("|---|---:|---:|---:|")
    for label, times in rows:
        one, two = times[1], times[2]
        print(f"| {label} | {one[0]:.4f} / {one[1]:.4f} | {two[0]:.4f} / {two[1]:.4f} "
              f"| {one[0] / two[0]:.2f} |")
    if others.cores is not None:
        print(f"\nOther processes meanwhile: {others.cores:.2f} cores on average.")


def main(argv: list[str]) -> None:
    names = argv or ["puma560", "panda"]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"{cores} cores available; µs per state, min / median of {REPEAT} (15 for the "
          "threshold); ratio = threads=1 / threads=2, by min")
    with tempfile.TemporaryDirectory(prefix="eomgen-bench-threads-") as tmp:
        for name in names:
            robot = load_robot(name)
            folder, _ = generate(robot, Path(tmp) / name, backend="c")
            gen = codegen.load(folder, backend="c")
            rng = np.random.default_rng(0)
            q, qd, qdd = rng.uniform(-1, 1, (3, BATCH, robot.n))
            with Others() as others:
                rows, note = batch_rows(gen, robot, q, qd, qdd)
            table(f"{name}, batch of {BATCH} states", rows, others)
            if note:
                print(f"\n{note}")
            with Others() as others:
                rows = threshold_rows(gen, robot.n, rng)
            table(f"{name}, batch of {2 * min_chunk()} states (2 * MIN_CHUNK, the smallest "
                  "split in two)", rows, others)


if __name__ == "__main__":
    main(sys.argv[1:])
