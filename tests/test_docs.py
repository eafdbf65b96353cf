"""The documentation site builds from the docstrings, the README's sections and the
argparse parser without a single Sphinx warning (-W), and carries what it promises."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import REPO

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")
pytest.importorskip("sphinxarg")


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                        str(REPO / "docs"), str(out)], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    cli = (out / "cli.html").read_text()
    for option in ("--twist-rate", "--symbolic-inertia", "--scheduler", "--lock"):  # from argparse
        assert option in cli, option
    api = (out / "api.html").read_text()
    for name in ("load_robot", "derive_model", "Rayleigh", "DecoupledArm", "inverse_dynamics"):
        assert name in api, name
    tutorial = (out / "tutorial.html").read_text()
    assert "pendulum" in tutorial and "<img" in tutorial
    assert (out / "_images").is_dir() and any((out / "_images").iterdir())
