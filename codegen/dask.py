"""Generated functions over Dask arrays: one call maps a function of a generated folder
over the chunks of its arguments, on whatever scheduler is active (the local threads,
a `distributed.Client` of a LocalCluster or of a real cluster).

    import dask.array as da
    import eomgen.codegen.dask
    q = da.from_zarr("log.zarr/q")                       # (N, n), chunked along samples
    tau = eomgen.codegen.dask.apply("generated/puma560", "inverse_dynamics", q, qd, qdd)
    tau.compute()                                        # (N, n) numpy

Arguments are arrays whose first axis is the samples: Dask arrays (rechunked to one
chunk along every other axis and to the first argument's chunks along the samples),
numpy arrays of the same length (wrapped, one chunk per the first argument's), or
arrays without the sample axis (`params`, or one state shared by every sample), passed
to every chunk as they are. Each chunk runs through the module loaded once per process:
every worker loads (and for C, builds or finds in its build cache) the folder once.
The folder must be readable at the same path on the workers (a shared filesystem, or
generate it on each machine). Needs Dask (`pip install 'dask[array]' distributed`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .load import load
from .manifest import MANIFEST, outputs, read_manifest

# Per process (on a worker: per worker): (folder, backend, the manifest's SHA-256) ->
# module. The hash is the driver's reading of the manifest, so a folder regenerated in
# place is loaded afresh, never answered by the module of its previous contents.
_MODULES: dict[tuple[str, str, str], object] = {}


def _module(folder: str, backend: str, version: str):
    key = (folder, backend, version)
    if key not in _MODULES:
        for old in [k for k in _MODULES if k[:2] == key[:2]]:
            del _MODULES[old]
        _MODULES[key] = load(folder, backend=backend)
    return _MODULES[key]


def _chunk(*blocks, folder: str, backend: str, version: str, function: str, index: int,
           threads: int):
    """One chunk: the function at the chunk's samples, output `index` of its results."""
    result = getattr(_module(folder, backend, version), function)(*blocks, threads=threads)
    return result[index] if isinstance(result, tuple) else result


def _interface(folder: str, function: str) -> tuple[dict, str]:
    """The manifest's description of `function` (arguments and outputs), and the
    manifest's SHA-256."""
    import hashlib
    data = (Path(folder) / MANIFEST).read_bytes()
    for f in read_manifest(data.decode("utf-8"))["interface"]["functions"]:
        if f["name"] == function:
            return f, hashlib.sha256(data).hexdigest()
    raise ValueError(f"{folder}: no function {function!r} (generated without it?)")


def apply(path: str | os.PathLike, function: str, *arrays, output: str | int | None = None,
          backend: str = "auto", threads: int = 1):
    """`function` of the folder `path` over Dask arrays: a Dask array of shape
    (samples,) + the output's shape, chunked like the first argument along the samples.

    output: which result of a function with several (a name such as "dtau_dq", or an
    index); each selected output is computed by its own pass. backend: as eomgen.codegen.load
    ("auto": C where it builds, else numpy). threads: threads= of each chunk's call (1: a
    worker's cores are Dask's to use).
    """
    import dask.array as da

    folder = str(Path(path).resolve())
    spec, version = _interface(folder, function)
    outs = outputs(spec)
    if output is None:
        if len(outs) != 1:
            raise ValueError(f"{function} has {len(outs)} results ("
                             + ", ".join(o["name"] for o in outs) + "): choose one with output=")
        index = 0
    elif isinstance(output, (int, np.integer)) and not isinstance(output, bool):
        output = int(output)
        if not 0 <= output < len(outs):
            raise ValueError(f"{function}: output {output} out of range (it has {len(outs)})")
        index = output
    else:
        names = [o["name"] for o in outs]
        if output not in names:
            raise ValueError(f"{function}: no output {output!r} (it has {', '.join(names)})")
        index = names.index(output)
    sizes = [a["size"] for a in spec["arguments"]]
    if len(arrays) != len(sizes):
        raise TypeError(f"{function} takes {len(sizes)} arguments "
                        f"({', '.join(a['name'] for a in spec['arguments'])}), got {len(arrays)}")
    first = next((a for a in arrays if getattr(a, "ndim", 1) == 2), None)
    if first is None:
        raise ValueError(f"{function}: no argument has a sample axis (shape (samples, size))")
    first = da.asarray(first)
    chunks = first.chunks[0]
    args = []
    for a, size, spec_arg in zip(arrays, sizes, spec["arguments"]):
        name = spec_arg["name"]
        if getattr(a, "ndim", 1) == 2:
            if a.shape[0] != first.shape[0] or a.shape[1] != size:
                raise ValueError(f"{function}: {name} has shape {a.shape}; expected "
                                 f"({first.shape[0]}, {size})")
            a = a if isinstance(a, da.Array) else da.from_array(
                np.asarray(a, dtype=float), chunks=(chunks, -1))
            args.append(a.rechunk((chunks, -1)))
        else:
            a = np.asarray(a, dtype=float)
            if a.shape != (size,):
                raise ValueError(f"{function}: {name} has shape {a.shape}; expected ({size},) "
                                 f"or (samples, {size})")
            args.append(a)
    shape = tuple(outs[index]["shape"])
    kwargs = dict(folder=folder, backend=backend, version=version, function=function,
                  index=index, threads=threads)
    out_chunks = (chunks,) + tuple((s,) for s in shape)
    if len(shape) == 0:
        return da.map_blocks(_chunk, *args, dtype=float, chunks=out_chunks, drop_axis=1,
                             **kwargs)
    if len(shape) == 1:
        return da.map_blocks(_chunk, *args, dtype=float, chunks=out_chunks, **kwargs)
    return da.map_blocks(_chunk, *args, dtype=float, chunks=out_chunks,
                         new_axis=list(range(2, 1 + len(shape))), **kwargs)
