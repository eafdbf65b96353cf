"""The SymPy releases pyproject.toml allows besides the golden one generate the same
functions: the zoo generated under the oldest allowed release, in a fresh virtual
environment, agrees numerically with generated/ (whose bytes are the golden release's,
tests/test_golden.py). Needs the package index; skipped when it cannot be reached."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from eomgen import codegen
from tests.conftest import GENERATED, REPO, ZOO, rel, states
from eomgen import load_robot

OLDEST = "1.13.3"          # the oldest release of pyproject's range sympy>=1.13.3
ROBOTS = ZOO


@pytest.mark.slow
def test_oldest_sympy_generates_the_same_functions(tmp_path):
    env_dir = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True)
    python = env_dir / "bin" / "python"
    pip = subprocess.run([str(python), "-m", "pip", "install", "-q", f"sympy=={OLDEST}",
                          "numpy>=1.26", "jinja2>=3.1"], capture_output=True, text=True)
    if pip.returncode != 0:
        pytest.skip(f"cannot install sympy {OLDEST}: {pip.stderr.strip()[-200:]}")
    # eomgen from the source tree, not installed: an install would write its metadata
    # (eomgen.egg-info) into the checkout
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                          check=True, capture_output=True, text=True).stdout.strip()
    (Path(site) / "eomgen-source.pth").write_text(f"{REPO}\n")
    version = subprocess.run([str(python), "-c", "import sympy; print(sympy.__version__)"],
                             check=True, capture_output=True, text=True).stdout.strip()
    assert version == OLDEST
    out = tmp_path / "out"
    for name in ROBOTS:
        subprocess.run([str(python), "-m", "eomgen", "generate", name, "-o", str(out), "-q",
                        "--backend", "numpy"], check=True, capture_output=True, cwd=tmp_path)
        head = (out / name / f"{name}.py").read_text()[:300]
        assert f"SymPy {OLDEST}" in head
        old = codegen.load(out / name, backend="numpy")
        new = codegen.load(GENERATED / name, backend="numpy")
        robot = load_robot(name)
        q, qd, qdd = (s for s in states(robot, count=20, seed=91))
        for f, args in (("M", (q,)), ("inverse_dynamics", (q, qd, qdd)),
                        ("forward_dynamics", (q, qd, qdd)), ("jacobian_dot", (q, qd)),
                        ("fk", (q,)), ("coriolis", (q, qd))):
            assert rel(getattr(old, f)(*args), getattr(new, f)(*args)) < 1e-12, (name, f)


def test_the_range_starts_at_the_release_tested():
    import tomllib
    dependencies = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    assert any(d.startswith(f"sympy>={OLDEST},") for d in dependencies), dependencies
