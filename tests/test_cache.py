"""The C build cache cannot be poisoned (codegen.build): private 0700 directories, entries
of other users or writable by them refused, damaged entries rebuilt, the SHA-256 record
checked before loading; and load(..., backend="auto") falls back to numpy on any build or
load failure.

Loads of a planted object run in a subprocess: a truncated or foreign object must never
be mapped into the test process (SIGBUS, or its code running here), and the in-process
module cache (sys.modules) would hide what a fresh process loads.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import sysconfig
import warnings
from pathlib import Path

import numpy as np
import pytest

import codegen
from codegen import BuildError
from codegen import build as build_module
from codegen.build import compiler
from tests.conftest import GENERATED, REPO

PLANAR = GENERATED / "planar2r"
FOREIGN_UID = 12345


def needs_cc(test):
    return pytest.mark.cc(pytest.mark.skipif(compiler() is None, reason="no C compiler")(test))


@pytest.fixture(scope="session")
def pristine(tmp_path_factory) -> Path:
    """A first build of planar2r (into a cache of its own, never loaded in this process)."""
    return codegen.build_extension(PLANAR, cache=tmp_path_factory.mktemp("pristine"))


@pytest.fixture
def cached(pristine, tmp_path) -> Path:
    """The shared object of a copy of `pristine`'s cache at tmp_path/cache (owners, modes
    and bytes as built), for a test to tamper with."""
    shutil.copytree(pristine.parent.parent, tmp_path / "cache")
    return tmp_path / "cache" / pristine.parent.name / pristine.name


def sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def record(so: Path) -> Path:
    return so.with_name(so.name.split(".")[0] + ".sha256")


def mode(path: Path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


# An extension with the cached module's name: what an attacker who can write the entry
# would plant. Loaded, it has POISONED; FAIL makes its init raise instead.
PLANT = r"""
#include <Python.h>
static struct PyModuleDef def = {PyModuleDef_HEAD_INIT, "%(name)s", NULL, -1, NULL};
PyMODINIT_FUNC PyInit_%(name)s(void)
{
    PyObject *m;
#ifdef FAIL
    PyErr_SetString(PyExc_RuntimeError, "planted init fails");
    return NULL;
#endif
    m = PyModule_Create(&def);
    if (m != NULL && PyModule_AddIntConstant(m, "POISONED", 1) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
"""


def plant(so: Path, tmp_path: Path, *, fail: bool = False, sign: bool = True) -> str:
    """Overwrite the cached `so` with another valid extension of the same module name (and,
    if `sign`, a matching record, as a writer of the entry could); returns its SHA-256."""
    name = so.name.split(".")[0]
    src = tmp_path / "plant.c"
    src.write_text(PLANT % {"name": name})
    out = tmp_path / "plant.so"
    subprocess.run([*compiler(), "-shared", "-fPIC", *(["-DFAIL"] if fail else []),
                    f"-I{sysconfig.get_paths()['include']}", str(src), "-o", str(out)],
                   check=True)
    so.write_bytes(out.read_bytes())                   # same inode, owner and mode
    digest = sha(so)
    if sign:
        record(so).write_text(f"{digest}  {so.name}\n")
    return digest


LOAD = """
import json, sys, warnings
import codegen
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    try:
        m = codegen.load(sys.argv[1], backend=sys.argv[2], cache=sys.argv[3])
        out = {"backend": m.backend, "file": getattr(m, "__file__", None),
               "poisoned": hasattr(m, "POISONED"),
               "M": m.M([0.1, 0.2]).tolist() if hasattr(m, "M") else None}
    except codegen.BuildError as exc:
        out = {"error": str(exc)}
out["warnings"] = [str(w.message) for w in caught if w.category is RuntimeWarning]
print(json.dumps(out))
"""


def load_elsewhere(cache: Path, tmp_path: Path, backend: str = "c") -> dict:
    """codegen.load(planar2r) in a fresh process with its temporary files in tmp_path/tmp:
    what it loaded, or its BuildError, and its RuntimeWarnings."""
    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)
    run = subprocess.run([sys.executable, "-c", LOAD, str(PLANAR), backend, str(cache)],
                         cwd=REPO, env={**os.environ, "TMPDIR": str(tmp)},
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr            # no crash (SIGBUS), no traceback
    return json.loads(run.stdout)


def same_M(got) -> bool:
    """Whether `got` is planar2r's M at q = (0.1, 0.2), as the numpy backend has it."""
    want = codegen.load(PLANAR, backend="numpy").M([0.1, 0.2])
    return got is not None and np.allclose(got, want, rtol=1e-12, atol=0)


def assert_refused(got: dict, so: Path, planted: str, tmp_path: Path, why: str) -> None:
    """The entry of `so` was refused with one warning saying why, never loaded or changed,
    and a build elsewhere (the private temporary directory) was loaded instead."""
    assert "error" not in got, got
    assert got["backend"] == "c" and not got["poisoned"]
    assert same_M(got["M"])
    assert got["file"].startswith(str(tmp_path / "tmp")) and got["file"] != str(so)
    assert len(got["warnings"]) == 1, got["warnings"]
    assert "refused" in got["warnings"][0] and why in got["warnings"][0]
    assert str(so.parent) in got["warnings"][0]
    assert sha(so) == planted                          # untouched


@needs_cc
@pytest.mark.parametrize("where", ["so", "dir"])
def test_group_writable_entry_not_loaded(tmp_path, cached, where):
    cache, so = tmp_path / "cache", cached
    planted = plant(so, tmp_path)
    target = so if where == "so" else so.parent
    os.chmod(target, mode(target) | stat.S_IWGRP)
    got = load_elsewhere(cache, tmp_path)
    assert_refused(got, so, planted, tmp_path, "writable by group or others")


@needs_cc
@pytest.mark.parametrize("where", ["so", "record", "dir"])
def test_foreign_entry_refused(tmp_path, cached, where):
    cache, so = tmp_path / "cache", cached
    planted = plant(so, tmp_path)
    target = {"so": so, "record": record(so), "dir": so.parent}[where]
    os.chown(target, FOREIGN_UID, -1)                   # we run as root: another user's file
    got = load_elsewhere(cache, tmp_path)
    assert_refused(got, so, planted, tmp_path, f"owned by uid {FOREIGN_UID}")


@needs_cc
@pytest.mark.parametrize("damage", ["truncated", "modified", "no-record"])
def test_damaged_entry_rebuilt(tmp_path, cached, pristine, damage):
    cache, so = tmp_path / "cache", cached
    built = sha(pristine)                               # a fresh build
    assert sha(so) == built
    if damage == "truncated":
        os.truncate(so, so.stat().st_size // 2)
    elif damage == "modified":
        plant(so, tmp_path, sign=False)                # the record still names the build
    else:
        plant(so, tmp_path, sign=False)
        record(so).unlink()
    got = load_elsewhere(cache, tmp_path)
    assert "error" not in got, got
    assert got["backend"] == "c" and not got["poisoned"] and got["warnings"] == []
    assert got["file"] == str(so)                       # rebuilt in place
    assert same_M(got["M"])
    assert sha(so) == built
    assert record(so).read_text().split()[0] == built
    assert sorted(p.name for p in cache.iterdir()) == [so.parent.name]   # nothing left aside


@pytest.mark.parametrize("where", ["under-file", "under-proc", "proc"])
def test_unwritable_cache_falls_back(tmp_path, where):
    if where == "under-file":
        (tmp_path / "file").write_text("not a directory")
        cache = tmp_path / "file" / "cache"             # NotADirectoryError
    elif where == "under-proc":
        cache = Path("/proc/eomgen-test-cache")         # cannot be created
    else:
        if compiler() is None or os.stat("/proc").st_uid != os.getuid():
            pytest.skip("needs a compiler, and /proc owned by us (root)")
        cache = Path("/proc")                           # ours, private, but read-only
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = codegen.load(PLANAR, backend="auto", cache=cache)
    assert m.backend == "numpy"
    assert [w.category for w in caught] == [RuntimeWarning]
    assert "using the numpy backend" in str(caught[0].message)
    for call in (lambda: codegen.load(PLANAR, backend="c", cache=cache),
                 lambda: codegen.build_extension(PLANAR, cache=cache)):
        with warnings.catch_warnings():
            warnings.simplefilter("error")              # and no warning besides
            with pytest.raises(BuildError) as err:
                call()
        message = str(err.value)
        assert "\n" not in message and str(cache) in message
        if where != "proc":
            assert "cannot be created" in message


@needs_cc
def test_failing_import_falls_back(tmp_path, cached):
    cache, so = tmp_path / "cache", cached
    plant(so, tmp_path, fail=True)                     # a verified entry whose init raises
    got = load_elsewhere(cache, tmp_path, backend="c")
    assert "\n" not in got["error"] and "planted init fails" in got["error"]
    assert got["warnings"] == []
    got = load_elsewhere(cache, tmp_path, backend="auto")
    assert got["backend"] == "numpy" and same_M(got["M"])
    assert len(got["warnings"]) == 1 and "planted init fails" in got["warnings"][0]


def test_malformed_interface_falls_back(tmp_path):
    folder = tmp_path / "planar2r"
    folder.mkdir()
    for f in PLANAR.iterdir():
        if f.is_file():
            (folder / f.name).write_bytes(f.read_bytes())
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["interface"] = {}                          # render_binding: KeyError
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert codegen.load(folder, cache=tmp_path / "cache").backend == "numpy"
    assert len(caught) == 1 and "KeyError" in str(caught[0].message)
    with pytest.raises(BuildError, match="KeyError"):
        codegen.load(folder, backend="c", cache=tmp_path / "cache")


@needs_cc
@pytest.mark.parametrize("bits", [0o777, 0o1777], ids=["0777", "1777"])
def test_shared_cache_uses_private_subdirectory(tmp_path, bits):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, bits)                              # e.g. EOMGEN_CACHE=/tmp/x
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # the subdirectory is silent
        so = codegen.build_extension(PLANAR, cache=shared)
    own = shared / f"eomgen-{os.getuid()}"
    assert so.parent.parent == own
    assert mode(own) == 0o700 and own.stat().st_uid == os.getuid()


@needs_cc
def test_foreign_subdirectory_of_shared_cache_refused(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o1777)
    own = shared / f"eomgen-{os.getuid()}"
    own.mkdir()
    os.chown(own, FOREIGN_UID, -1)                      # planted by another user
    got = load_elsewhere(shared, tmp_path)
    assert got["backend"] == "c" and got["file"].startswith(str(tmp_path / "tmp"))
    assert len(got["warnings"]) == 1
    assert str(shared) in got["warnings"][0] and str(own) in got["warnings"][0]
    assert list(own.iterdir()) == []


@needs_cc
@pytest.mark.parametrize("umask", [0o002, 0o277], ids=["002", "277"])  # group w; no owner wx
def test_new_cache_directories_are_private(tmp_path, umask):
    if umask & 0o200 and os.getuid() != 0:
        pytest.skip("a umask without owner write leaves mkdtemp's folder unwritable")
    old = os.umask(umask)
    try:
        so = codegen.build_extension(PLANAR, cache=tmp_path / "a" / "b" / "cache")
    finally:
        os.umask(old)
    for d in (tmp_path / "a", tmp_path / "a" / "b", tmp_path / "a" / "b" / "cache", so.parent):
        assert mode(d) == 0o700, d
    assert mode(so) == 0o700 and mode(record(so)) == 0o600
    assert record(so).read_text() == f"{sha(so)}  {so.name}\n"


@needs_cc
def test_concurrent_builds_both_succeed(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    real, raced = build_module._compile, []

    def racing(*args):                                  # another build finishes first
        out = real(*args)
        if not raced:
            raced.append(None)
            raced[0] = codegen.build_extension(PLANAR, cache=cache)
        return out
    monkeypatch.setattr(build_module, "_compile", racing)
    so = codegen.build_extension(PLANAR, cache=cache)
    assert raced == [so] and record(so).read_text().split()[0] == sha(so)
    monkeypatch.undo()
    cache = tmp_path / "cache2"                         # and two real processes at once
    script = "import sys, codegen; print(codegen.build_extension(sys.argv[1], cache=sys.argv[2]))"
    runs = [subprocess.Popen([sys.executable, "-c", script, str(PLANAR), str(cache)], cwd=REPO,
                             stdout=subprocess.PIPE, text=True) for _ in range(2)]
    paths = {r.communicate(timeout=600)[0].strip() for r in runs}
    assert all(r.returncode == 0 for r in runs) and len(paths) == 1
    assert sorted(p.name for p in cache.iterdir()) == [Path(paths.pop()).parent.name]


@needs_cc
def test_checked_after_build(tmp_path, monkeypatch):
    real = build_module._publish

    def tampered(stage, entry, so_name):                # a write between build and import
        real(stage, entry, so_name)
        os.chown(entry / so_name, FOREIGN_UID, -1)
    monkeypatch.setattr(build_module, "_publish", tampered)
    with pytest.raises(BuildError, match=f"fails verification: .*owned by uid {FOREIGN_UID}"):
        codegen.build_extension(PLANAR, cache=tmp_path / "cache")
