"""The examples run (on short settings) and show what they claim: energy conserved in the
free swing, the computed-torque error decaying, identified torques better than the noise."""

from __future__ import annotations

import importlib.util
import shutil

import numpy as np
import pytest

from tests.conftest import REPO

pytest.importorskip("scipy")
pytest.importorskip("matplotlib")


def _example(name):
    spec = importlib.util.spec_from_file_location(f"example_{name}", REPO / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _png(path):
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000


def test_free_swing_conserves_energy(tmp_path):
    out = tmp_path / "swing.png"
    drift = _example("free_swing").main(["--duration", "3", "--output", str(out)])
    assert drift < 1e-8 and _png(out)


@pytest.mark.cc
@pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler")
def test_computed_torque_tracks(tmp_path):
    out = tmp_path / "ct.png"
    errors, per_step = _example("computed_torque").main(["--duration", "1", "--output", str(out)])
    start, end = np.abs(errors[0]).max(), np.abs(errors[-1]).max()
    # e'' + 20 e' + 100 e = 0 from e(0) = 0.1 would give 5e-5 at t = 1 s; the friction fed
    # forward at the desired velocity and the 1 kHz zero-order hold leave a little more
    assert start == pytest.approx(0.1) and end < 1e-3 and _png(out)
    assert per_step > 0


def test_identification_beats_the_noise(tmp_path):
    out = tmp_path / "id.png"
    rms, sigma = _example("identification").main(["--output", str(out)])
    assert rms < 0.5 * sigma and _png(out)


@pytest.mark.cc
@pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler")
def test_lqr_regulates_the_puma(tmp_path):
    out = tmp_path / "lqr.png"
    errors, torques, eigenvalues = _example("lqr_balance").main(
        ["--duration", "2", "--output", str(out)])
    slowest = eigenvalues.real.max()
    start, end = np.abs(errors[0]).max(), np.abs(errors[-1]).max()
    assert slowest < 0 and start == pytest.approx(0.1) and _png(out)
    # the slowest mode (-3.7 1/s) predicts a decay of exp(-3.7 * 2) = 6e-4 over the run;
    # the nonlinear plant and the mix of modes give 8.6e-4: allow 10x the prediction
    assert end < min(start / 100, 10 * start * np.exp(slowest * 2.0))
    assert np.isfinite(torques).all()
