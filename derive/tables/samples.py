"""Reading identification samples (q, qd, qdd, tau) as Dask arrays, lazily: nothing is
read before a computation asks for a chunk.

Layouts (n the robot's joints, N the samples):
- a folder of .npy files q.npy, qd.npy, qdd.npy, tau.npy, each (N, n) float64, memory-
  mapped (write them chunk by chunk with numpy.lib.format.open_memmap);
- a Zarr store (a folder ending in .zarr) with arrays q, qd, qdd, tau of shape (N, n),
  chunked along the samples (`pip install zarr`);
- a .npz file with the same four arrays (read into memory: for small data);
- Parquet (a .parquet file or a folder of them) with columns q1..qn, qd1..qdn,
  qdd1..qddn, tau1..taun (`pip install pyarrow`).

A log of q and tau only (no qd, qdd) is read with `rate=`: the velocities and
accelerations are then Savitzky-Golay derivatives of q (`differentiate`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

NAMES = ("q", "qd", "qdd", "tau")


def _npy_rows(path: str, start: int, stop: int) -> np.ndarray:
    """Rows start:stop of the .npy file `path`, as float64 (run where the chunk is)."""
    return np.asarray(np.load(path, mmap_mode="r", allow_pickle=False)[start:stop], dtype=float)


def _npy(path: Path, shape: tuple, rows: int):
    """A .npy file as a Dask array whose chunks each read their rows where they run: the
    graph holds the path, not the data (which a memory map in the graph would ship)."""
    import dask
    import dask.array as da
    parts = [da.from_delayed(dask.delayed(_npy_rows)(str(path), a, min(a + rows, shape[0])),
                             shape=(min(a + rows, shape[0]) - a,) + shape[1:], dtype=float)
             for a in range(0, shape[0], rows)]
    return da.concatenate(parts) if parts else da.zeros((0,) + shape[1:])


class SamplesError(ValueError):
    """Samples that cannot be read: one line naming the file and what was expected."""


def _check(path, name: str, dtype, shape, n: int) -> None:
    """An array of samples must be (samples, n) real numbers (not bool, complex, text)."""
    if np.dtype(dtype).kind not in "fiu":
        raise SamplesError(f"{path}: {name} holds {np.dtype(dtype)}; expected real numbers")
    if len(shape) != 2 or shape[1] != n:
        raise SamplesError(f"{path}: {name} has shape {tuple(shape)}; expected (samples, {n})")


def differentiate(q, rate: float, window: int = 21, order: int = 3):
    """(qd, qdd) from joint positions q (N, n), a Dask array sampled at `rate` samples per
    second, by Savitzky-Golay filters: a polynomial of degree `order` fitted by least
    squares to `window` consecutive samples (odd), differentiated once and twice. Zero
    phase (a centred window), so q, qd and qdd stay aligned with tau; at the ends the
    polynomial of the first and last window (scipy's mode="interp"). Chunks overlap by
    window // 2 samples, so the result equals the filter applied to the whole series."""
    from scipy.signal import savgol_filter
    if not (isinstance(window, int) and window >= 3 and window % 2 == 1):
        raise SamplesError(f"--window: expected an odd number of samples >= 3, got {window}")
    if not (isinstance(order, int) and 2 <= order < window):
        raise SamplesError(f"--order: expected 2 <= order < window ({window}), got {order}")
    if not (rate > 0 and np.isfinite(rate)):
        raise SamplesError(f"--differentiate: expected a sampling rate > 0 (Hz), got {rate}")
    if q.shape[0] < window:
        raise SamplesError(f"{q.shape[0]} samples: fewer than the window ({window})")
    half = window // 2
    if min(q.chunks[0]) < half:
        q = q.rechunk({0: max(q.chunks[0][0], window)})

    def derivative(block, deriv):
        return savgol_filter(block, window, order, deriv=deriv, delta=1.0 / rate, axis=0,
                             mode="interp")

    return tuple(q.map_overlap(derivative, depth={0: half, 1: 0}, boundary="none", dtype=float,
                               deriv=k) for k in (1, 2))


def read_samples(path: str, n: int, chunk: int | None = None, *, rate: float | None = None,
                 window: int = 21, order: int = 3):
    """(q, qd, qdd, tau) as Dask arrays (N, n) from `path` (see the module's layouts),
    chunked along the samples by `chunk` (default: the store's chunks, or 100 000).

    rate: the sampling rate (Hz) of a log without velocities and accelerations: qd and
    qdd are then `differentiate(q, rate, window, order)` (and the file's own qd, qdd, if
    it has them, are not read)."""
    if rate is None:
        return _read(path, n, chunk, NAMES)
    q, tau = _read(path, n, chunk, ("q", "tau"))
    qd, qdd = differentiate(q, rate, window, order)
    return q, qd, qdd, tau


def _read(path: str, n: int, chunk: int | None, names: tuple[str, ...]):
    import dask.array as da
    p = Path(path)
    if not p.exists():
        raise SamplesError(f"{path}: no such file or folder")
    rows = chunk or 100_000
    if p.is_dir() and p.suffix == ".zarr":
        try:
            arrays = [da.from_zarr(str(p), component=name) for name in names]
        except ImportError:
            raise SamplesError(f"{path}: reading Zarr needs zarr: pip install zarr") from None
        except Exception as exc:  # noqa: BLE001 -- zarr's errors vary by version
            raise SamplesError(f"{path}: expected a Zarr store with arrays q, qd, qdd, tau "
                               f"({type(exc).__name__}: {exc})") from None
        if chunk:
            arrays = [a.rechunk((chunk, -1)) for a in arrays]
    elif p.is_dir() and not any(p.glob("*.parquet")):
        arrays = []
        for name in names:
            f = p / f"{name}.npy"
            if not f.is_file():
                raise SamplesError(f"{f}: missing; expected {', '.join(x + '.npy' for x in names)}")
            try:
                x = np.load(f, mmap_mode="r", allow_pickle=False)
            except (ValueError, EOFError, OSError) as exc:
                raise SamplesError(f"{f}: not a .npy array ({exc or type(exc).__name__})") from None
            if not isinstance(x, np.ndarray):        # a zip (.npz) under a .npy name
                x.close()
                raise SamplesError(f"{f}: not a .npy array (a .npz archive)")
            _check(f, name, x.dtype, x.shape, n)
            arrays.append(_npy(f, x.shape, rows))
    elif p.suffix == ".npz":
        import zipfile
        try:
            with np.load(p, allow_pickle=False) as data:
                if not hasattr(data, "files"):
                    raise SamplesError(f"{path}: not a .npz archive (a single .npy array)")
                missing = [x for x in names if x not in data.files]
                if missing:
                    raise SamplesError(f"{path}: no array {missing[0]!r}; expected "
                                       f"{', '.join(names)}")
                loaded = [np.asarray(data[x]) for x in names]
        except SamplesError:
            raise
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise SamplesError(f"{path}: not a .npz archive ({exc or type(exc).__name__})") from None
        for name, x in zip(names, loaded):
            _check(path, name, x.dtype, x.shape, n)
        arrays = [da.from_array(x, chunks=(rows, -1)) for x in loaded]
    elif p.suffix == ".parquet" or p.is_dir():
        try:
            import dask.dataframe as dd
            frame = dd.read_parquet(str(p))
        except ImportError as exc:
            raise SamplesError(f"{path}: reading Parquet needs pyarrow and pandas: "
                               f"pip install pyarrow pandas ({exc})") from None
        except Exception as exc:  # noqa: BLE001 -- pyarrow's errors for a damaged file
            raise SamplesError(f"{path}: not Parquet ({type(exc).__name__}: {exc})") from None
        columns = [f"{x}{j + 1}" for x in names for j in range(n)]
        missing = [c for c in columns if c not in frame.columns]
        if missing:
            raise SamplesError(f"{path}: no column {missing[0]!r}; expected "
                               f"q1..q{n}, qd1..qd{n}, qdd1..qdd{n}, tau1..tau{n}")
        arrays = [frame[[f"{x}{j + 1}" for j in range(n)]].to_dask_array(lengths=True)
                  .astype(float) for x in names]
        if chunk:
            arrays = [a.rechunk((chunk, -1)) for a in arrays]
    else:
        raise SamplesError(f"{path}: expected a folder of q.npy, qd.npy, qdd.npy, tau.npy, "
                           "a .zarr store, a .npz file or Parquet")
    for name, a in zip(names, arrays):
        _check(path, name, a.dtype, a.shape, n)
    arrays = [a.astype(float) for a in arrays]
    if len({a.shape[0] for a in arrays}) != 1:
        raise SamplesError(f"{path}: {', '.join(names)} have different numbers of samples: "
                           + ", ".join(str(a.shape[0]) for a in arrays))
    return tuple(arrays)
