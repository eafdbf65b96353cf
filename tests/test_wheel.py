"""The built wheel, installed into a fresh virtual environment outside the checkout, as a
user gets it: one top-level package (eomgen), `import eomgen`, `eomgen --help`, and the
README's example printing what the README shows."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO
from tests.test_docs import NUMBER, README, _blocks

# what a source distribution of eomgen holds: enough to build the wheel
SOURCES = ("pyproject.toml", "README.md", "LICENSE", "eomgen", "derive", "codegen")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built from a copy of the sources (setuptools builds in the tree it is
    given, and the tests never write into the checkout)."""
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    src.mkdir()
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(REPO / name, src / name)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                        str(root / "dist"), str(src)], capture_output=True, text=True)
    if r.returncode and "Could not find a version" in r.stderr + r.stdout:
        pytest.skip("no setuptools to build with (no package index)")
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    (built,) = (root / "dist").glob("eomgen-*.whl")
    return built


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    """A fresh venv holding the wheel; its dependencies (and the README example's
    example-robot-data) come from this interpreter's site-packages through a .pth line,
    which adds the folder without running its .pth files, so eomgen's editable install
    there stays out."""
    root = tmp_path_factory.mktemp("venv")
    subprocess.run([sys.executable, "-m", "venv", str(root)], check=True)
    python = root / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               check=True, capture_output=True, text=True).stdout.strip())
    (site / "test-dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                   check=True)
    return root


def _run(venv: Path, *args: str, cwd: Path, **kw) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", EOMGEN_CACHE=str(cwd / "cache"))
    env.pop("PYTHONPATH", None)
    return subprocess.run(list(args), cwd=cwd, env=env, capture_output=True, text=True, **kw)


def test_the_wheel_installs_one_top_level_package(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"eomgen", f"{wheel.name.split('-')[0]}-{wheel.name.split('-')[1]}.dist-info"}
    for needed in ("eomgen/__init__.py", "eomgen/py.typed", "eomgen/derive/tables/robots/puma560.toml",
                   "eomgen/codegen/templates/c/binding.c.jinja", "eomgen/derive/cli.py"):
        assert needed in names, needed
    assert not any("__pycache__" in n or n.startswith("tests/") for n in names)


def test_import_and_help_from_the_installed_wheel(venv, tmp_path):
    code = ("import eomgen, sys; print(eomgen.__file__); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('derive', 'codegen')))")
    r = _run(venv, str(venv / "bin" / "python"), "-c", code, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    where, stray = r.stdout.splitlines()
    assert str(venv) in where and str(REPO) not in where and stray == "[]"
    r = _run(venv, str(venv / "bin" / "eomgen"), "--help", cwd=tmp_path)
    assert r.returncode == 0 and "URDF" in r.stdout, r.stdout + r.stderr
    r = _run(venv, str(venv / "bin" / "eomgen"), "generate", "planar2r", "-q", "--backend", "numpy",
             cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "generated" / "planar2r" / "planar2r.py").is_file(), r.stderr


@pytest.mark.slow
def test_the_readme_example_runs_from_the_wheel(venv, tmp_path):
    """The README's one Python example, run as a user would (the installed wheel, a fresh
    interpreter in an empty folder), prints the numbers the README shows after it."""
    from importlib import metadata
    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    text = README.read_text()
    code = _blocks(text, "python")
    assert len(code) == 1, "README should hold one Python example"
    shown = _blocks(text[text.index(code[0]):], "text")
    assert shown, "README should show what its example prints, in a ```text block after it"
    (tmp_path / "example.py").write_text(code[0])
    r = _run(venv, str(venv / "bin" / "python"), "example.py", cwd=tmp_path, timeout=600)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    printed = [float(x) for x in NUMBER.findall(r.stdout)]
    expected = [float(x) for x in NUMBER.findall(shown[0])]
    assert len(printed) == len(expected), (r.stdout, shown[0])
    # printed to 4 decimals; C and numpy may round the last one differently
    np.testing.assert_allclose(printed, expected, rtol=0, atol=1.5e-4)
    assert not re.search(r"Warning|warning", r.stderr), r.stderr
