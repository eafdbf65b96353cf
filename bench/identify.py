"""Benchmark: identification on Dask (derive.identify) against numpy's in-memory solve.

    python bench/identify.py [robot ...]     (default: planar2r puma560; needs .[dask])

For each robot, samples made from the table's parameters plus noise are written to
q.npy, qd.npy, qdd.npy, tau.npy in a temporary folder, a chunk at a time, and the base
parameters identified
  - in memory: the C base regressor of every sample and numpy.linalg.lstsq on the stack;
  - on Dask's threaded scheduler in this process;
  - on a LocalCluster of 1 and of 2 worker processes (one thread each),
printing samples per second (best of 3) and each worker's peak resident memory. The
in-memory solve holds the whole regressor (samples x n x b doubles); Dask holds a chunk
per worker (chunks of 100 000 samples).
"""

from __future__ import annotations

import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from eomgen import codegen  # noqa: E402
from eomgen import identify, load_robot, read_samples  # noqa: E402
from eomgen.derive.export import generate  # noqa: E402
from eomgen.derive.model import derive_model  # noqa: E402

SAMPLES = {"planar2r": 4_000_000, "puma560": 400_000}
CHUNK = 100_000


def _write(folder: Path, gen, count: int) -> None:
    folder.mkdir()
    files = [np.lib.format.open_memmap(folder / f"{x}.npy", mode="w+", dtype=float,
                                       shape=(count, gen.n)) for x in ("q", "qd", "qdd", "tau")]
    rng = np.random.default_rng(0)
    for start in range(0, count, CHUNK):
        rows = min(CHUNK, count - start)
        q, qd, qdd = (rng.uniform(-2, 2, (rows, gen.n)) for _ in range(3))
        tau = gen.inverse_dynamics(q, qd, qdd) + rng.normal(0, 0.01, (rows, gen.n))
        for f, v in zip(files, (q, qd, qdd, tau)):
            f[start:start + rows] = v
    for f in files:
        f.flush()


def _best(f, repeat=3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def bench(name: str, tmp: Path) -> list[tuple[str, str, str]]:
    from distributed import Client, LocalCluster
    robot = load_robot(name)
    folder, _ = generate(robot, tmp / "gen", model=derive_model(robot, regressor=True))
    gen = codegen.load(folder, backend="c")
    count = SAMPLES[name]
    _write(tmp / name, gen, count)
    rows = []

    samples = read_samples(str(tmp / name), gen.n, CHUNK)
    for workers in (1, 2):           # first: workers forked later would inherit our peak
        with LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None) as c, \
                Client(c) as client:
            identify(folder, *samples)                      # builds and loads once per worker
            t = _best(lambda: identify(folder, *samples))
            peaks = client.run(_peak_mb)
        rows.append((f"Dask LocalCluster, {workers} worker{'s' if workers > 1 else ''}",
                     f"{count / t:,.0f}",
                     "peak " + ", ".join(f"{v:,.0f} MB" for v in peaks.values())))
    t = _best(lambda: identify(folder, *samples))
    rows.insert(0, ("Dask threads, this process", f"{count / t:,.0f}", ""))

    def in_memory():
        arrays = [np.load(tmp / name / f"{x}.npy") for x in ("q", "qd", "qdd", "tau")]
        Y = gen.base_regressor(*arrays[:3]).reshape(-1, len(gen.base_parameters))
        np.linalg.lstsq(Y, arrays[3].ravel(), rcond=None)

    t = _best(in_memory)
    b = len(gen.base_parameters)
    rows.insert(0, ("numpy, in memory", f"{count / t:,.0f}",
                    f"{count * gen.n * b * 8 / 2**20:,.0f} MB regressor"))
    return rows


def main(argv: list[str]) -> None:
    for name in argv or list(SAMPLES):
        with tempfile.TemporaryDirectory(prefix="eomgen-bench-") as tmp:
            rows = bench(name, Path(tmp))
        print(f"\n{name}: {SAMPLES[name]:,} samples, chunks of {CHUNK:,}\n")
        print("| solve | samples / s | memory |")
        print("|---|---:|---|")
        for r in rows:
            print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
