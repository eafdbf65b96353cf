"""Identification on Dask (codegen.dask, derive.identify, `eomgen identify`):
generated functions over chunked arrays equal the direct call; the tall-skinny QR
solve equals numpy's in-memory least squares on the stacked base regressor; a dataset
of 10^7 samples, larger than each worker's memory limit, identified on a LocalCluster of
two worker processes lands within the standard deviations it reports of the parameters
the samples were made from."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from eomgen import codegen
from eomgen import load_robot
from eomgen.derive.export import generate
from eomgen.derive.model import derive_model
from tests.conftest import REPO

da = pytest.importorskip("dask.array")
pytest.importorskip("distributed")
from eomgen.codegen.dask import apply  # noqa: E402
from eomgen.derive.identify import identify  # noqa: E402

NOISE = 0.01


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    """The planar 2R with its regressor, numpy and C."""
    robot = load_robot("planar2r")
    folder, _ = generate(robot, tmp_path_factory.mktemp("identify"),
                         model=derive_model(robot, regressor=True))
    return folder, codegen.load(folder, backend="c")


def _samples(gen, count, seed):
    rng = np.random.default_rng(seed)
    q, qd, qdd = (rng.uniform(-2, 2, (count, gen.n)) for _ in range(3))
    tau = gen.inverse_dynamics(q, qd, qdd) + rng.normal(0, NOISE, (count, gen.n))
    return q, qd, qdd, tau


def test_apply_equals_the_direct_call(planar):
    folder, gen = planar
    q, qd, qdd, _ = _samples(gen, 10_001, seed=90)
    Q = da.from_array(q, chunks=1_000)
    tau = apply(folder, "inverse_dynamics", Q, qd, da.from_array(qdd, chunks=3_000))
    assert tau.chunks[0] == Q.chunks[0]
    assert np.array_equal(tau.compute(), gen.inverse_dynamics(q, qd, qdd))
    Y = apply(folder, "base_regressor", Q, qd, qdd)
    assert Y.shape == (10_001, 2, len(gen.base_parameters))
    assert np.array_equal(Y.compute(), gen.base_regressor(q, qd, qdd))
    T = apply(folder, "kinetic_energy", Q, qd[0])             # a scalar; one shared qd
    assert T.shape == (10_001,) and np.array_equal(T.compute(), gen.kinetic_energy(q, qd[0]))
    M, h = gen.dynamics(q, qd)
    assert np.array_equal(apply(folder, "dynamics", Q, qd, output="h").compute(), h)
    assert np.array_equal(apply(folder, "dynamics", Q, qd, output=0).compute(), M)
    with pytest.raises(ValueError, match="dynamics has 2 results .*choose one with output="):
        apply(folder, "dynamics", Q, qd)
    with pytest.raises(ValueError, match="no function 'nope'"):
        apply(folder, "nope", Q)
    with pytest.raises(ValueError, match=r"qd has shape \(3,\)"):
        apply(folder, "inverse_dynamics", Q, np.zeros(3), qdd)


def test_identify_equals_numpys_least_squares(planar):
    """10^5 samples in 7 uneven chunks: the QR of the chunks' triangles against numpy's
    lstsq of the whole stacked regressor in memory; the estimate within 5 of its own
    standard deviations of the parameters the samples were made from."""
    folder, gen = planar
    q, qd, qdd, tau = _samples(gen, 100_000, seed=91)
    result = identify(folder, q, qd, qdd, tau, chunk=15_000)
    Y = gen.base_regressor(q, qd, qdd).reshape(-1, len(gen.base_parameters))
    want, residual, _, s = np.linalg.lstsq(Y, tau.ravel(), rcond=None)
    values, std = np.array(result.values), np.array(result.std)
    assert np.abs(values - want).max() <= 1e-10 * np.abs(want).max()
    assert result.cond == pytest.approx(s[0] / s[-1], rel=1e-8)
    sigma2 = residual[0] / (Y.shape[0] - Y.shape[1])
    assert std == pytest.approx(np.sqrt(sigma2 * np.diag(np.linalg.inv(Y.T @ Y))), rel=1e-6)
    assert np.all(np.abs(values - gen.base_parameters) <= 5 * std)
    assert result.rms == pytest.approx([NOISE, NOISE], rel=0.05)
    assert result.names == tuple(gen.base_parameter_names) and result.samples == 100_000
    weighted = identify(folder, q, qd, qdd, tau, chunk=15_000, weights="auto")
    assert weighted.weights == pytest.approx(result.rms)
    assert np.all(np.abs(np.array(weighted.values) - gen.base_parameters) <= 5 * std)


def test_identify_refuses_what_it_cannot_solve(planar):
    folder, gen = planar
    q, qd, qdd, tau = _samples(gen, 1_000, seed=92)
    still = np.zeros_like(q)                                   # nothing moves
    with pytest.raises(ValueError, match="do not excite every base parameter"):
        identify(folder, still, still, still, tau)
    with pytest.raises(ValueError, match="different numbers of samples"):
        identify(folder, q, qd, qdd, tau[:-1])
    tau[5, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        identify(folder, q, qd, qdd, tau)


def _write_npy(folder, gen, count, chunk, seed):
    """q.npy, qd.npy, qdd.npy, tau.npy of `count` samples, written `chunk` at a time."""
    folder.mkdir()
    files = {x: np.lib.format.open_memmap(folder / f"{x}.npy", mode="w+", dtype=float,
                                          shape=(count, gen.n)) for x in ("q", "qd", "qdd", "tau")}
    for k, start in enumerate(range(0, count, chunk)):
        rows = _samples(gen, min(chunk, count - start), seed=seed + k)
        for x, values in zip(files.values(), rows):
            x[start:start + len(values)] = values
    for x in files.values():
        x.flush()
    del files


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "eomgen", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True)


def test_cli_reads_every_layout_and_writes_json(planar, tmp_path):
    folder, gen = planar
    _write_npy(tmp_path / "log", gen, 20_000, 7_000, seed=93)
    arrays = {x: np.load(tmp_path / "log" / f"{x}.npy") for x in ("q", "qd", "qdd", "tau")}
    np.savez(tmp_path / "log.npz", **arrays)
    zarr = pytest.importorskip("zarr")
    store = zarr.open_group(str(tmp_path / "log.zarr"), mode="w")
    for x, v in arrays.items():
        store.create_array(x, data=v, chunks=(5_000, 2))
    want = identify(folder, *arrays.values())
    for data in ("log", "log.npz", "log.zarr"):
        run = _cli("identify", tmp_path / data, "--robot", folder, "-q", "-o", tmp_path / "r.json")
        assert run.returncode == 0, run.stderr
        out = json.loads((tmp_path / "r.json").read_text())
        assert set(out) >= {"names", "values", "std", "rms", "cond", "samples"}
        assert out["samples"] == 20_000 and out["names"] == list(want.names)
        assert np.abs(np.array(out["values"]) - want.values).max() <= 1e-10
        assert out["names"][0] in run.stdout
    run = _cli("identify", tmp_path / "log", "--robot", "planar2r", "-q")  # a zoo name
    assert run.returncode == 0 and want.names[0] in run.stdout, run.stderr
    for data, robot, message in [(tmp_path / "none", folder, "no such file or folder"),
                                 (tmp_path / "log", "puma560", r"q has shape \(20000, 2\); "
                                  r"expected \(samples, 6\)")]:
        run = _cli("identify", data, "--robot", robot, "-q")
        assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1, run.stderr
        assert __import__("re").search(message, run.stderr), run.stderr
    (tmp_path / "log" / "qdd.npy").unlink()
    run = _cli("identify", tmp_path / "log", "--robot", folder, "-q")
    assert run.returncode == 2 and "qdd.npy: missing" in run.stderr


@pytest.mark.slow
def test_ten_million_samples_on_a_local_cluster(planar, tmp_path):
    """10^7 samples (640 MB on disk, written a chunk at a time) on two worker processes
    limited to 500 MB each (about 200 MB of it Python, numpy, SymPy and Dask): the estimate is within 5 of its standard deviations of the
    truth, each joint's residual RMS is the noise's."""
    from distributed import Client, LocalCluster
    folder, gen = planar
    count = 10_000_000
    _write_npy(tmp_path / "log", gen, count, 500_000, seed=94)
    from eomgen.derive.tables.samples import read_samples
    with LocalCluster(n_workers=2, threads_per_worker=1, memory_limit="500MB",
                      dashboard_address=None) as cluster, Client(cluster):
        result = identify(folder, *read_samples(str(tmp_path / "log"), gen.n, 100_000))
    values, std = np.array(result.values), np.array(result.std)
    assert result.samples == count
    assert np.all(np.abs(values - gen.base_parameters) <= 5 * std), (values - gen.base_parameters) / std
    assert result.rms == pytest.approx([NOISE, NOISE], rel=0.01)


def test_differentiate_is_the_whole_series_filter_and_the_derivative(tmp_path):
    """Chunked with overlap: the same numbers as scipy's filter on the whole series; on
    q = sin(w t) the derivatives w cos(w t), -w^2 sin(w t) to the filter's accuracy."""
    from scipy.signal import savgol_filter

    from eomgen.derive.tables.samples import differentiate
    rate, w = 1000.0, 3.0
    t = np.arange(20_000) / rate
    q = np.stack([np.sin(w * t), np.cos(2 * w * t)], axis=1)
    qd, qdd = (x.compute() for x in differentiate(da.from_array(q, chunks=(3_001, -1)), rate))
    for k, x in ((1, qd), (2, qdd)):
        whole = savgol_filter(q, 21, 3, deriv=k, delta=1 / rate, axis=0, mode="interp")
        assert np.abs(x - whole).max() <= 1e-9 * np.abs(whole).max()
    assert np.abs(qd[:, 0] - w * np.cos(w * t)).max() < 1e-5          # the ends: 2e-6
    assert np.abs(qdd[100:-100, 0] + w * w * np.sin(w * t[100:-100])).max() < 1e-3


def test_cli_differentiates_a_log_of_positions_and_torques(planar, tmp_path):
    """A smooth trajectory logged at 1 kHz as q and tau only: --differentiate recovers
    qd and qdd well enough for the base parameters to 1e-3."""
    folder, gen = planar
    rate = 1000.0
    t = np.arange(60_000) / rate
    q = np.stack([np.sin(1.3 * t) + 0.5 * np.sin(3.1 * t), np.cos(0.7 * t) - 0.8 * np.sin(2.3 * t)],
                 axis=1)
    qd = np.stack([1.3 * np.cos(1.3 * t) + 1.55 * np.cos(3.1 * t),
                   -0.7 * np.sin(0.7 * t) - 1.84 * np.cos(2.3 * t)], axis=1)
    qdd = np.stack([-1.69 * np.sin(1.3 * t) - 4.805 * np.sin(3.1 * t),
                    -0.49 * np.cos(0.7 * t) + 4.232 * np.sin(2.3 * t)], axis=1)
    np.savez(tmp_path / "log.npz", q=q, tau=gen.inverse_dynamics(q, qd, qdd))
    run = _cli("identify", tmp_path / "log.npz", "--robot", folder, "--differentiate", rate,
               "-q", "-o", tmp_path / "r.json")
    assert run.returncode == 0, run.stderr
    values = np.array(json.loads((tmp_path / "r.json").read_text())["values"])
    assert np.abs(values - gen.base_parameters).max() < 1e-3 * np.abs(gen.base_parameters).max()
    run = _cli("identify", tmp_path / "log.npz", "--robot", folder, "--differentiate", rate,
               "--window", 20, "-q")
    assert run.returncode == 2 and "--window: expected an odd number" in run.stderr


def test_cli_refuses_bad_samples_and_schedulers_in_one_line(planar, tmp_path):
    """Malformed files, wrong types, tiny chunks and schedulers that are not one: exit 2,
    one line, within seconds (a listener that never answers included)."""
    import socket
    folder, gen = planar
    _write_npy(tmp_path / "log", gen, 3_000, 3_000, seed=95)
    (tmp_path / "empty").mkdir()
    for x in ("q", "qd", "qdd", "tau"):
        (tmp_path / "empty" / f"{x}.npy").write_bytes(b"")
    arrays = {x: np.load(tmp_path / "log" / f"{x}.npy") for x in ("q", "qd", "qdd", "tau")}
    np.savez(tmp_path / "complex.npz", **{**arrays, "qd": arrays["qd"] + 1j})
    (tmp_path / "broken.npz").write_bytes(b"PK\x03\x04 not a zip")
    silent = socket.socket()
    silent.bind(("127.0.0.1", 0))
    silent.listen()                                  # accepts, never answers
    try:
        cases = [
            ((tmp_path / "empty",), "empty/q.npy: not a .npy array"),
            ((tmp_path / "complex.npz",), "qd holds complex128; expected real numbers"),
            ((tmp_path / "broken.npz",), "broken.npz: not a .npz archive"),
            ((tmp_path / "log", "--chunk", 10), "--chunk: expected a number from 1000"),
            ((tmp_path / "log", "--scheduler", "nonsense"), "--scheduler nonsense: not a Dask"),
            ((tmp_path / "log", "--scheduler", f"tcp://127.0.0.1:{silent.getsockname()[1]}"),
             "not a Dask scheduler"),
            ((tmp_path / "log", "--workers", 2), "--workers applies to --scheduler local only"),
        ]
        for args, message in cases:
            run = _cli("identify", *args, "--robot", folder, "-q")
            assert run.returncode == 2 and message in run.stderr, (args, run.stderr)
            assert len(run.stderr.strip().splitlines()) == 1, run.stderr
    finally:
        silent.close()


def test_a_folder_regenerated_in_place_is_loaded_afresh(tmp_path):
    """The per-process module cache is keyed by the manifest's hash, not the path."""
    import eomgen
    data = eomgen.load_robot("planar2r")
    q = np.full((10, 2), 0.3)
    out = {}
    for length in (1.0, 2.0):
        table = tmp_path / "arm.json"
        table.write_text(json.dumps({"name": "arm", "convention": "standard",
                                     "gravity": [0, -9.81, 0], "links": [
                                         {"joint": "R", "a": length, "alpha": 0, "d": 0,
                                          "mass": 1, "com": [-0.5, 0, 0]}]}))
        folder, _ = generate(eomgen.load_robot(str(table)), tmp_path / "gen", force=True,
                             backend="numpy")
        out[length] = apply(folder, "fk", da.from_array(q[:, :1], chunks=5),
                            backend="numpy").compute()[0, 0, 3]
    assert out[2.0] == pytest.approx(2 * out[1.0]) and data.n == 2
