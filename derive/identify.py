"""Dynamic identification at scale: base parameters by least squares on the base
regressor, over Dask arrays of samples, never holding the regressor on one machine.

The stacked system is Y_b pi_b = tau, one row per sample and joint (N n rows, b
columns). It is solved by a tall-skinny QR of [Y_b | tau] (dask.array.linalg.tsqr): each
chunk is reduced to a (b + 1) x (b + 1) triangle on its worker and only those travel,
so memory per worker is one chunk and communication one small R per chunk. From the
combined R = [[R_b, z], [0, rho]]: pi_b = R_b^-1 z, the residual sum of squares rho^2,
sigma^2 = rho^2 / (N n - b), cov(pi_b) = sigma^2 (R_b^T R_b)^-1 and cond = cond(R_b) =
cond(Y_b). A second pass over the samples gives each joint's residual RMS. Weighted
least squares (`weights`: each joint's noise standard deviation, or "auto" for the RMS
of an unweighted first solve) divides each joint's rows by its weight.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Identification:
    """Base parameters identified from `samples` samples: `names` and `values` (b,),
    their standard deviations `std` (b,), each joint's residual RMS `rms` (n, N m or N
    m/s^2 units of tau), the condition number `cond` of the base regressor (with weights:
    of the weighted one, which the solve used), and the per-joint `weights` used (None:
    ordinary least squares). With weights the standard deviations are scaled by the
    residual's reduced chi-square, as for unknown noise of known relative size."""

    names: tuple[str, ...]
    values: tuple[float, ...]
    std: tuple[float, ...]
    rms: tuple[float, ...]
    cond: float
    samples: int
    weights: tuple[float, ...] | None = None

    def to_json(self) -> str:
        return json.dumps({k: list(v) if isinstance(v, tuple) else v
                           for k, v in asdict(self).items()}, indent=1)


# The fewest samples of a chunk: dask's tsqr reduces blocks in a tree only when each has
# at least 2 (b + 1) rows; with tiny chunks every block's R is stacked on one core, as
# large as the data (chunks of 1 sample: 20 000 samples took 350 s).
MIN_CHUNK = 1000


def _as_dask(name: str, x, chunk: int | None, n: int):
    import dask.array as da
    if not hasattr(x, "shape"):
        x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != n:
        raise ValueError(f"{name}: expected shape (samples, {n}), got {x.shape}")
    if not isinstance(x, da.Array):
        return da.from_array(x, chunks=(max(1, min(len(x), chunk or 100_000)), -1))
    return x if chunk is None else x.rechunk((chunk, -1))


def _solve(Yb, tau, w):
    """(pi_b, std, cond) of the weighted stacked system; Yb (N, n, b), tau (N, n)."""
    import dask.array as da
    N, n, b = Yb.shape
    if w is not None:
        Yb = Yb / w[None, :, None]
        tau = tau / w[None, :]
    A = da.concatenate([Yb.reshape(N * n, b), tau.reshape(N * n, 1)], axis=1)
    A = A.rechunk({1: -1})
    _, R = da.linalg.tsqr(A)
    R = np.asarray(R.compute())
    Rb, z, rho = R[:b, :b], R[:b, b], R[b, b]
    if not np.all(np.isfinite(R)):
        raise ValueError("the samples hold a NaN or an infinity")
    s = np.linalg.svd(Rb, compute_uv=False)
    if s[-1] <= s[0] * 1e-13:
        raise ValueError(f"the samples do not excite every base parameter (condition number "
                         f"{s[0] / max(s[-1], 1e-300):.3g}): use richer trajectories")
    values = np.linalg.solve(Rb, z)
    dof = max(N * n - b, 1)
    Rinv = np.linalg.inv(Rb)
    std = np.sqrt(rho ** 2 / dof * np.sum(Rinv ** 2, axis=1))
    return values, std, float(s[0] / s[-1])


def identify(folder, q, qd, qdd, tau, *, weights=None, chunk: int | None = None,
             backend: str = "auto", progress=None) -> Identification:
    """Base parameters of the robot generated in `folder` (with --regressor) from samples
    q, qd, qdd, tau, each (N, n): Dask arrays (of any scheduler: call within a
    distributed.Client for a cluster) or arrays (memory-mapped .npy included), chunked
    along the samples by `chunk` (default: theirs, or 100 000 samples).

    weights: None (ordinary least squares), "auto" (two solves: each joint's rows divided
    by its residual RMS of the first), or each joint's noise standard deviation (n,).
    progress: a callable given one line per stage.
    """
    from .export import load, map_over_dask
    say = progress or (lambda line: None)
    module = load(folder, backend="numpy")
    if not hasattr(module, "base_regressor"):
        raise ValueError(f"{folder}: generated without --regressor (no base_regressor)")
    n, b = module.n, len(module.base_parameter_names)
    if chunk is not None and chunk < MIN_CHUNK:
        raise ValueError(f"chunk: expected at least {MIN_CHUNK} samples, got {chunk}")
    arrays = [_as_dask(name, x, chunk, n)
              for name, x in zip(("q", "qd", "qdd", "tau"), (q, qd, qdd, tau))]
    count = arrays[0].shape[0]
    if any(x.shape[0] != count for x in arrays):
        raise ValueError("q, qd, qdd and tau have different numbers of samples: "
                         + ", ".join(str(x.shape[0]) for x in arrays))
    if count * n <= b:
        raise ValueError(f"{count} samples give {count * n} equations for {b} base parameters")
    chunks = arrays[0].chunks[0]
    if len(chunks) > 1 and min(chunks[:-1]) < MIN_CHUNK:      # a store's own small chunks
        chunks = max(MIN_CHUNK, max(chunks))
    q, qd, qdd, tau = (x.rechunk((chunks, -1)) for x in arrays)
    chunks = q.chunks[0]
    Yb = map_over_dask(folder, "base_regressor", q, qd, qdd, backend=backend)
    w = None
    if isinstance(weights, str):
        if weights != "auto":
            raise ValueError(f"weights: expected None, 'auto' or {n} numbers, got {weights!r}")
        say(f"unweighted solve over {count} samples ({len(chunks)} chunks)")
        values, _, _ = _solve(Yb, tau, None)
        w = _rms(Yb, tau, values)
        if not np.all(w > 0):
            raise ValueError("weights='auto': a joint's residual is exactly zero")
    elif weights is not None:
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,) or not np.all(np.isfinite(w)) or not np.all(w > 0):
            raise ValueError(f"weights: expected {n} positive numbers, got {weights!r}")
    say(f"{'weighted' if w is not None else 'least-squares'} solve over {count} samples "
        f"({len(chunks)} chunks of up to {max(chunks)})")
    values, std, cond = _solve(Yb, tau, w)
    say("residuals")
    rms = _rms(Yb, tau, values)
    return Identification(tuple(module.base_parameter_names), tuple(map(float, values)),
                          tuple(map(float, std)), tuple(map(float, rms)), cond, int(count),
                          None if w is None else tuple(map(float, w)))


def _rms(Yb, tau, values) -> np.ndarray:
    """Each joint's residual RMS of tau - Y_b values, (n,): one pass over the samples."""
    import dask.array as da
    e = da.einsum("snb,b->sn", Yb, values) - tau
    return np.sqrt(np.asarray((e * e).mean(axis=0).compute()))
