"""The public API type-checks: mypy on the package eomgen (pyproject.toml's [tool.mypy]),
and on freshly generated numpy modules with a user's code that calls them."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from tests.conftest import REPO

pytest.importorskip("mypy")

# A user's code: arrays (and lists) in, numpy arrays out; a tuple from `dynamics`.
USER = """
import numpy as np

import planar2r
import puma560
from planar2r import M, dynamics, inverse_dynamics

q = np.zeros(2)
mass: np.ndarray = M(q)
batch: np.ndarray = M(np.zeros((5, 2)), threads=2)
tau: np.ndarray = inverse_dynamics(q, [0.0, 0.5], (1.0, 2.0))
both: tuple[np.ndarray, np.ndarray] = dynamics(q, q)
mass6, h6 = puma560.dynamics(np.zeros(6), np.zeros(6))
tau6: np.ndarray = puma560.inverse_dynamics(np.zeros(6), np.zeros(6), np.zeros(6)) + h6
qdd6: np.ndarray = puma560.forward_dynamics(np.zeros(6), np.zeros(6), tau6)
limits: tuple[tuple[float, float] | None, ...] = puma560.joint_limits
ready: tuple[float, ...] = puma560.configurations["qr"]
"""

# ... and the mistakes the annotations catch, one a line (the line numbers below).
WRONG = """
import numpy as np

from planar2r import M, dynamics

text: str = M(np.zeros(2))
one: np.ndarray = dynamics(np.zeros(2), np.zeros(2))
M(np.zeros(2), threads="2")
"""
WRONG_LINES = (6, 7, 8)


@pytest.fixture(scope="module")
def farm(tmp_path_factory):
    """The package as it is installed (eomgen/ with derive/ and codegen/ inside it), made
    of links to the checkout's folders: mypy does not follow setuptools' editable-install
    finder, and the folders here are not nested as the installed package is."""
    root = tmp_path_factory.mktemp("farm")
    (root / "eomgen").mkdir()
    for item in (REPO / "eomgen").iterdir():
        if item.suffix in (".py", ".typed"):
            (root / "eomgen" / item.name).symlink_to(item)
    for folder in ("derive", "codegen"):
        (root / "eomgen" / folder).symlink_to(REPO / folder, target_is_directory=True)
    return root


def mypy(cwd, *args: str) -> subprocess.CompletedProcess:
    """mypy with the project's configuration, its cache outside the checkout."""
    return subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(REPO / "pyproject.toml"),
                           "--cache-dir", str(cwd / ".mypy_cache"), *args], cwd=cwd,
                          capture_output=True, text=True)


def test_the_test_extra_pins_mypy():
    """A newer mypy may find what this one does not: the pin says which one the suite
    passes with (raise it together with the fixes it asks for)."""
    import importlib.metadata
    import tomllib
    extra = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    pins = [d for d in extra["test"] if d.startswith("mypy")]
    assert pins == [f"mypy=={importlib.metadata.version('mypy')}"]


def test_eomgen_type_checks(farm):
    out = mypy(farm, "-p", "eomgen")
    assert out.returncode == 0 and "Success" in out.stdout, out.stdout + out.stderr


def test_generated_modules_and_their_callers_type_check(tmp_path):
    for name in ("planar2r", "puma560"):
        run = [sys.executable, "-m", "eomgen", "generate", name, "-o", str(tmp_path), "-q",
               "--backend", "numpy"]
        made = subprocess.run(run, cwd=REPO, capture_output=True, text=True)
        assert made.returncode == 0, made.stdout + made.stderr
    (tmp_path / "user.py").write_text(textwrap.dedent(USER))
    modules = [str(p) for name in ("planar2r", "puma560")
               for p in sorted((tmp_path / name).glob("*.py"))]
    out = mypy(tmp_path, *modules, str(tmp_path / "user.py"))
    assert out.returncode == 0 and "Success" in out.stdout, out.stdout + out.stderr

    (tmp_path / "wrong.py").write_text(textwrap.dedent(WRONG))
    out = mypy(tmp_path, str(tmp_path / "wrong.py"))
    assert out.returncode == 1, out.stdout + out.stderr
    lines = sorted(int(line.split(":")[1]) for line in out.stdout.splitlines()
                   if ": error:" in line)
    assert tuple(lines) == WRONG_LINES, out.stdout


def test_the_names_of_the_annotations_are_reserved():
    from eomgen import TableError, robot_from_dict
    with pytest.raises(TableError, match="reserved"):
        robot_from_dict(name="x", links=[{"joint": "R", "a": "ArrayLike", "alpha": 0, "d": 0}])
