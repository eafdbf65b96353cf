"""Robustness: concurrent and killed writers, concurrent C builds, no tracebacks."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import GENERATED, REPO


def _eomgen(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "eomgen", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _complete(folder: Path) -> bool:
    """Every file the manifest lists is there with its hash, and nothing else."""
    manifest = json.loads((folder / "manifest.json").read_text())
    files = {p.name for p in folder.iterdir()} - {"manifest.json"}
    if files != set(manifest["files"]):
        return False
    return all(hashlib.sha256((folder / f).read_bytes()).hexdigest() == h
               for f, h in manifest["files"].items())


def _leftovers(root: Path):
    return [p.name for p in root.iterdir() if p.name.startswith(".")]


def test_concurrent_generates_of_the_same_robot(tmp_path):
    procs = [_eomgen("generate", "planar2r", "-o", str(tmp_path), "-q") for _ in range(4)]
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    assert all(rc == 0 for _, _, rc in results), results
    folder = tmp_path / "planar2r"
    assert _complete(folder)
    for f in (GENERATED / "planar2r").iterdir():                 # the golden bytes
        assert (folder / f.name).read_bytes() == f.read_bytes()
    assert _leftovers(tmp_path) == []


def test_killed_writer_leaves_the_previous_output(tmp_path):
    """SIGKILL at seeded random moments of `eomgen generate`: the folder is always the
    previous complete one or the new complete one; the next run cleans up."""
    rng = np.random.default_rng(71)
    folder = tmp_path / "planar3r"
    for delay in rng.uniform(0.2, 2.0, 6):
        p = _eomgen("generate", "planar3r", "-o", str(tmp_path), "-q")
        time.sleep(delay)
        p.send_signal(signal.SIGKILL)
        p.communicate()
        if folder.exists():
            assert _complete(folder)
    p = _eomgen("generate", "planar3r", "-o", str(tmp_path), "-q")
    p.communicate(timeout=300)
    assert p.returncode == 0 and _complete(folder) and _leftovers(tmp_path) == []


def test_stale_temporaries_of_dead_writers_are_removed(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".planar2r.tmp-{dead.pid}-abc"
    stale.mkdir()
    (stale / "half.py").write_text("x = ")
    other = tmp_path / ".other.tmp-1-abc"                        # another robot's: untouched
    other.mkdir()
    p = _eomgen("generate", "planar2r", "-o", str(tmp_path), "-q")
    p.communicate(timeout=300)
    assert p.returncode == 0 and not stale.exists() and other.exists()


@pytest.mark.cc
@pytest.mark.skipif(not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler")
def test_concurrent_loads_share_the_build_cache(tmp_path):
    code = ("import eomgen, numpy as np, sys; m = eomgen.load(sys.argv[1], backend='c', "
            "cache=sys.argv[2]); print(repr(float(m.M(np.linspace(-1, 1, 6)).sum())))")
    cache = tmp_path / "cache"
    procs = [subprocess.Popen([sys.executable, "-c", code, str(GENERATED / "puma560"), str(cache)],
                              cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(3)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    from eomgen import codegen
    want = codegen.load(GENERATED / "puma560", backend="numpy").M(np.linspace(-1, 1, 6)).sum()
    assert all(abs(float(o) - want) <= 1e-12 * abs(want) for o, _ in outs)
    built = [p for p in cache.rglob("*.so")]
    assert len(built) == 1 and not [p for p in cache.rglob(".build-*")]


@pytest.mark.parametrize("args, message", [
    (["generate", "nonexistent"], "eomgen: error: no such table file or zoo robot 'nonexistent'"),
    (["check", "planar2r", "--param", "x=1"], "eomgen: error: --param 'x': the table has no symbol"),
    (["show", "puma560", "--term", "M"], "eomgen: error: "),
    (["analyze", "planar2r", "--q", "1"], "eomgen: error: --q: expected 2 joint values"),
])
def test_user_errors_are_one_line_without_traceback(args, message, tmp_path):
    p = _eomgen(*args, env={**os.environ, "EOMGEN_CACHE": str(tmp_path)})
    out, err = p.communicate(timeout=300)
    assert p.returncode == 2 and err.startswith(message) and err.count("\n") == 1, err
    assert "Traceback" not in err
    p = _eomgen("--debug", *args)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 2 and "Traceback" in err
