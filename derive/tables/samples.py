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

A data file may come from anyone: what it declares (shapes, chunks, dtypes, the sizes of
a .npz's members) is checked against the limits below before anything is read, so that
no chunk takes more than `max_chunk_bytes` of memory (the CLI's --max-chunk-mb); a Zarr
store may hold no device, FIFO, socket or link that leads out of it.
"""

from __future__ import annotations

import os
import stat
import zipfile
from pathlib import Path

import numpy as np

NAMES = ("q", "qd", "qdd", "tau")
MAX_SAMPLES = 10**10             # per array: 80 GB a joint at float64, on a cluster
MAX_CHUNKS = 100_000             # per array: the task graph grows with the chunks
MAX_CHUNK_BYTES = 256 << 20      # one chunk of one array in memory (as float64), by default
NPZ_CHUNKS = 4                   # a .npz is read whole: at most this many chunks' bytes
RATES = (1e-6, 1e9)              # Hz: sampling rates that --differentiate accepts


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
    if not (isinstance(order, int) and 2 <= order):
        raise SamplesError(f"order: expected an integer >= 2, got {order}")
    if not (isinstance(window, int) and order < window):
        raise SamplesError(f"--window: expected more samples than the filter's polynomial "
                           f"order ({order}), got {window}")
    if not (RATES[0] <= rate <= RATES[1]):
        raise SamplesError(f"--differentiate: expected a sampling rate from {RATES[0]:g} to "
                           f"{RATES[1]:g} Hz, got {rate:g}")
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
                 window: int = 21, order: int = 3, max_chunk_bytes: int = MAX_CHUNK_BYTES):
    """(q, qd, qdd, tau) as Dask arrays (N, n) from `path` (see the module's layouts),
    chunked along the samples by `chunk` (default: the store's chunks, or 100 000).

    rate: the sampling rate (Hz) of a log without velocities and accelerations: qd and
    qdd are then `differentiate(q, rate, window, order)` (and the file's own qd, qdd, if
    it has them, are not read). max_chunk_bytes: the memory one chunk of one array may
    take (as float64; a .npz, read whole, NPZ_CHUNKS times this); a file that declares
    more, or more than MAX_SAMPLES samples or MAX_CHUNKS chunks, is a SamplesError."""
    if rate is None:
        return _read(path, n, chunk, NAMES, max_chunk_bytes)
    q, tau = _read(path, n, chunk, ("q", "tau"), max_chunk_bytes)
    qd, qdd = differentiate(q, rate, window, order)
    return q, qd, qdd, tau


def _limits(path, name: str, shape, chunk_rows: int, n: int, max_chunk_bytes: int) -> None:
    """What an array declares, checked before it is read: at most MAX_SAMPLES samples in
    at most MAX_CHUNKS chunks of at most max_chunk_bytes (as float64) each."""
    samples = int(shape[0]) if len(shape) else 0
    if samples > MAX_SAMPLES:
        raise SamplesError(f"{path}: {name} declares {samples} samples; at most {MAX_SAMPLES}")
    if chunk_rows < 1 or -(-samples // chunk_rows) > MAX_CHUNKS:
        raise SamplesError(f"{path}: {name} declares chunks of {chunk_rows} samples, "
                           f"{-(-samples // max(chunk_rows, 1))} of them; at most {MAX_CHUNKS} "
                           "chunks (rechunk the store, or give --chunk)")
    if chunk_rows * max(n, 1) * 8 > max_chunk_bytes:
        raise SamplesError(f"{path}: {name} has chunks of {chunk_rows} samples, "
                           f"{chunk_rows * n * 8 / 2**20:.0f} MiB each as float64; at most "
                           f"{max_chunk_bytes / 2**20:.0f} MiB (--max-chunk-mb)")


def _check_store(root: Path, files: int, largest: int) -> None:
    """A Zarr store holds folders and regular files only, at most `files` files of at
    most `largest` bytes, and no link out of it: a device or a FIFO would be read without
    end, a sparse file of gigabytes read whole, and a link could lead anywhere."""
    inside = root.resolve()
    count = folders = 0
    for folder, dirs, names in os.walk(root):
        folders += len(dirs)
        count += len(names)
        if count > files or folders > files:
            raise SamplesError(f"{root}: more than {files} files or folders; expected at "
                               f"most {MAX_CHUNKS} chunks an array")
        for name in dirs + names:
            path = Path(folder) / name
            if path.is_symlink() and not path.resolve().is_relative_to(inside):
                raise SamplesError(f"{path}: a link out of the store")
            try:
                mode = path.stat().st_mode
            except OSError as exc:
                raise SamplesError(f"{path}: cannot be read ({exc.strerror})") from None
            if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
                raise SamplesError(f"{path}: a device, FIFO or socket, not a file of the store")
            if stat.S_ISREG(mode) and path.stat().st_size > largest:
                raise SamplesError(f"{path}: {path.stat().st_size} bytes, more than a chunk "
                                   f"may hold ({largest})")


def _npz_arrays(path, names: tuple[str, ...], n: int, limit: int) -> list[np.ndarray]:
    """The members <name>.npy of a .npz, each read only once its .npy header (shape and
    dtype) has been checked and the archive's sizes of them are at most `limit` in all;
    read from exactly the members checked (not numpy's NpzFile, which would take a member
    named plain "q" before "q.npy")."""
    checked = _npz_headers(path, names, limit)
    for name, (shape, dtype) in checked.items():
        _check(path, name, dtype, shape, n)
    out = []
    with zipfile.ZipFile(path) as archive:
        for name in names:
            with archive.open(f"{name}.npy") as f:
                out.append(np.lib.format.read_array(f, allow_pickle=False))
    return out


def _npz_headers(path, names: tuple[str, ...], limit: int) -> dict[str, tuple]:
    """{name: (shape, dtype)} of a .npz's members, from their .npy headers (nothing else
    is decompressed), with their sizes as stored in the archive at most `limit` in all."""
    out, total = {}, 0
    with zipfile.ZipFile(path) as archive:
        for name in names:
            try:
                info = archive.getinfo(f"{name}.npy")
            except KeyError:
                raise SamplesError(f"{path}: no array {name!r}; expected {', '.join(names)}") from None
            total += info.file_size
            if total > limit:
                raise SamplesError(f"{path}: its arrays take more than {limit / 2**20:.0f} MiB "
                                   "once decompressed; a .npz is read whole (--max-chunk-mb, "
                                   "or a Zarr store or .npy files for more)")
            with archive.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise SamplesError(f"{path}: {name} is a .npy of version {version}; "
                                       "expected 1.0 or 2.0")
            if dtype.hasobject or int(np.prod(shape, dtype=object)) * dtype.itemsize > info.file_size:
                raise SamplesError(f"{path}: {name} declares {shape} of {dtype}, more than "
                                   "its member holds")
            out[name] = (shape, dtype)
    return out


def _read(path: str, n: int, chunk: int | None, names: tuple[str, ...],
          max_chunk_bytes: int = MAX_CHUNK_BYTES):
    import dask.array as da
    p = Path(path)
    if not p.exists():
        raise SamplesError(f"{path}: no such file or folder")
    rows = chunk or 100_000
    if p.is_dir() and p.suffix == ".zarr":
        # every array's chunks, its metadata and the group's (zarr 3: c/0/0, zarr.json)
        _check_store(p, len(NAMES) * (MAX_CHUNKS + 16) + 64, max_chunk_bytes + (1 << 20))
        try:
            import zarr
            if int(zarr.__version__.split(".")[0]) < 3:     # zarr 2 runs codecs it names
                raise SamplesError(f"{path}: reading Zarr needs zarr 3 or newer (zarr 2 "
                                   "may unpickle what a store names): pip install 'zarr>=3'")
            group = zarr.open_group(str(p), mode="r")
            stored = [group[name] for name in names]
        except ImportError:
            raise SamplesError(f"{path}: reading Zarr needs zarr: pip install zarr") from None
        except SamplesError:
            raise
        except Exception as exc:  # noqa: BLE001 -- zarr's errors vary by version
            raise SamplesError(f"{path}: expected a Zarr store with arrays q, qd, qdd, tau "
                               f"({type(exc).__name__}: {exc})") from None
        for name, z in zip(names, stored):      # declared, before a chunk is read
            if not isinstance(z, zarr.Array):
                raise SamplesError(f"{path}: {name} is a group; expected an array")
            _check(path, name, z.dtype, z.shape, n)
            _limits(path, name, z.shape, int(z.chunks[0]) if z.chunks else 0, n, max_chunk_bytes)
            if int(np.prod(z.chunks, dtype=object)) * 8 > max_chunk_bytes:   # a wide chunk
                raise SamplesError(f"{path}: {name} has chunks of shape {tuple(z.chunks)}, more "
                                   f"than {max_chunk_bytes / 2**20:.0f} MiB each as float64 "
                                   "(--max-chunk-mb)")
        arrays = [da.from_zarr(z) for z in stored]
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
            _limits(f, name, x.shape, max(min(rows, x.shape[0]), 1), n, max_chunk_bytes)
            arrays.append(_npy(f, x.shape, rows))
    elif p.suffix == ".npz":
        try:
            if not p.is_file():
                raise SamplesError(f"{path}: not a regular file")
            loaded = _npz_arrays(p, names, n, NPZ_CHUNKS * max_chunk_bytes)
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
        _limits(path, name, a.shape, max(a.chunks[0], default=1), n, max_chunk_bytes)
    arrays = [a.astype(float) for a in arrays]
    if len({a.shape[0] for a in arrays}) != 1:
        raise SamplesError(f"{path}: {', '.join(names)} have different numbers of samples: "
                           + ", ".join(str(a.shape[0]) for a in arrays))
    return tuple(arrays)
