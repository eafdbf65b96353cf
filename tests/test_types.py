"""The public API type-checks: mypy on derive and codegen (pyproject.toml's [tool.mypy]),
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


def mypy(*args: str) -> subprocess.CompletedProcess:
    """mypy as a user runs it, from the repository root (its configuration)."""
    return subprocess.run([sys.executable, "-m", "mypy", *args], cwd=REPO,
                          capture_output=True, text=True)


def test_derive_and_codegen_type_check():
    out = mypy()
    assert out.returncode == 0 and "Success" in out.stdout, out.stdout + out.stderr


def test_generated_modules_and_their_callers_type_check(tmp_path):
    for name in ("planar2r", "puma560"):
        run = [sys.executable, "-m", "derive", "generate", name, "-o", str(tmp_path), "-q",
               "--backend", "numpy"]
        made = subprocess.run(run, cwd=REPO, capture_output=True, text=True)
        assert made.returncode == 0, made.stdout + made.stderr
    (tmp_path / "user.py").write_text(textwrap.dedent(USER))
    modules = [str(p) for name in ("planar2r", "puma560")
               for p in sorted((tmp_path / name).glob("*.py"))]
    out = mypy(*modules, str(tmp_path / "user.py"))
    assert out.returncode == 0 and "Success" in out.stdout, out.stdout + out.stderr

    (tmp_path / "wrong.py").write_text(textwrap.dedent(WRONG))
    out = mypy(str(tmp_path / "wrong.py"))
    assert out.returncode == 1, out.stdout + out.stderr
    lines = sorted(int(line.split(":")[1]) for line in out.stdout.splitlines()
                   if ": error:" in line)
    assert tuple(lines) == WRONG_LINES, out.stdout


def test_the_names_of_the_annotations_are_reserved():
    from derive import TableError, robot_from_dict
    with pytest.raises(TableError, match="reserved"):
        robot_from_dict(name="x", links=[{"joint": "R", "a": "ArrayLike", "alpha": 0, "d": 0}])
