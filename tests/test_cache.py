"""The C build cache cannot be poisoned (codegen.build): private 0700 directories, entries
of other users or writable by them refused, damaged entries rebuilt, the SHA-256 record
checked before loading, on the very bytes that are then loaded (a copy in a private
directory, not the cache's path: a swap after the check changes nothing); the key covers
the bytes compiled, and nothing in the generated folder but `<name>.c`/`.h` reaches the
compiler; load(..., backend="auto") falls back to numpy on any build or load failure, and
a malformed manifest is a ValueError under every backend.

Loads of a planted object run in a subprocess: a truncated or foreign object must never
be mapped into the test process (SIGBUS, or its code running here), and the in-process
module cache (sys.modules) would hide what a fresh process loads.
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import stat
import subprocess
import sys
import sysconfig
import warnings
from pathlib import Path

import numpy as np
import pytest

from eomgen import codegen
from eomgen.codegen import BuildError
from eomgen.codegen import build as build_module
from eomgen.codegen.build import compiler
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
#ifdef MARKER
#include <stdio.h>
__attribute__((constructor)) static void planted(void)   /* runs at dlopen */
{
    FILE *f = fopen(MARKER, "w");
    if (f != NULL) fclose(f);
}
#endif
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


def plant(so: Path, tmp_path: Path, *, fail: bool = False, sign: bool = True,
          marker: Path | None = None) -> str:
    """Overwrite the cached `so` with another valid extension of the same module name (and,
    if `sign`, a matching record, as a writer of the entry could); returns its SHA-256.
    With `marker`, a constructor creates that file when the object is loaded."""
    name = so.name.split(".")[0]
    src = tmp_path / "plant.c"
    src.write_text(PLANT % {"name": name})
    out = tmp_path / "plant.so"
    defines = (["-DFAIL"] if fail else []) + ([f'-DMARKER="{marker}"'] if marker else [])
    subprocess.run([*compiler(), "-shared", "-fPIC", *defines,
                    f"-I{sysconfig.get_paths()['include']}", str(src), "-o", str(out)],
                   check=True)
    so.write_bytes(out.read_bytes())                   # same inode, owner and mode
    digest = sha(so)
    if sign:
        record(so).write_text(f"{digest}  {so.name}\n")
    return digest


LOAD = """
import json, sys, warnings
from eomgen import codegen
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


def load_elsewhere(cache: Path, tmp_path: Path, backend: str = "c", folder: Path = PLANAR,
                   script: str = LOAD, *args: str) -> dict:
    """eomgen.codegen.load(folder: planar2r or a copy) in a fresh process with its temporary files
    in tmp_path/tmp: what it loaded, or its BuildError, and its RuntimeWarnings. Nothing
    is left in tmp_path/tmp (the loaded copy, the build folder, a temporary cache)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)
    run = subprocess.run([sys.executable, "-c", script, str(folder), backend, str(cache), *args],
                         cwd=REPO, env={**os.environ, "TMPDIR": str(tmp)},
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr            # no crash (SIGBUS), no traceback
    assert list(tmp.iterdir()) == []
    return json.loads(run.stdout)


def copy_folder(tmp_path: Path, source: Path = PLANAR) -> Path:
    """A copy of the generated folder `source` at tmp_path/<its name>, to edit."""
    folder = tmp_path / source.name
    shutil.copytree(source, folder, ignore=shutil.ignore_patterns("__pycache__"))
    return folder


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


def test_unexpected_build_failure_falls_back(tmp_path, monkeypatch):
    def broken(manifest, module):                      # a bug in the binding's rendering
        raise KeyError("functions")
    monkeypatch.setattr(build_module, "render_binding", broken)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert codegen.load(PLANAR, cache=tmp_path / "cache").backend == "numpy"
    assert len(caught) == 1 and "KeyError" in str(caught[0].message)
    with pytest.raises(BuildError, match="KeyError"):
        codegen.load(PLANAR, backend="c", cache=tmp_path / "cache")


def _drop(*path):
    """An edit removing the key at `path` from the manifest."""
    def edit(m):
        *outer, last = path
        for k in outer:
            m = m[k]
        del m[last]
        return None
    return edit


def _set(path, value):
    """An edit setting the key at `path` of the manifest to `value`."""
    def edit(m):
        *outer, last = path
        for k in outer:
            m = m[k]
        m[last] = value
        return None
    return edit


# Manifests eomgen would not write, and what the error names.
MALFORMED = {
    "list": (lambda m: [m], "not an eomgen manifest"),       # the only edit returning one
    "no-name": (_drop("name"), "'name' must be an identifier (missing)"),
    "name-int": (_set(["name"], 3), "'name' must be an identifier (got int)"),
    "name-path": (_set(["name"], "../planar2r"), "'name' must be an identifier"),
    "no-files": (_drop("files"), "'files' must be an object of strings (missing)"),
    "files-list": (_set(["files"], []), "'files' must be an object of strings (got list)"),
    "files-value": (_set(["files", "planar2r.py"], 1), "'files' must be an object of strings"),
    "interface-list": (_set(["interface"], []), "'interface' must be an object (got list)"),
    "interface-empty": (_set(["interface"], {}),
                        "'interface.constants' must be an object (missing)"),
    "no-constants": (_drop("interface", "constants"),
                     "'interface.constants' must be an object (missing)"),
    "constants-list": (_set(["interface", "constants"], [1]), "'interface.constants' must be"),
    "constant-dunder": (_set(["interface", "constants", "__class__"], 1),
                        "'__class__' is not an identifier"),
    "no-functions": (_drop("interface", "functions"), "'interface.functions' must be"),
    "functions-empty": (_set(["interface", "functions"], []), "must be a non-empty list"),
    "function-str": (_set(["interface", "functions", 0], "fk"),
                     "interface.functions[0] must be an object (got str)"),
    "function-no-name": (_drop("interface", "functions", 1, "name"),
                         "interface.functions[1].name must be an identifier (missing)"),
    "shape-str": (_set(["interface", "functions", 0, "shape"], ["4", 4]),
                  "interface.functions[0].shape[0] must be a size"),
    "outputs-empty": (_set(["interface", "functions", 0, "outputs"], []),
                      "interface.functions[0].outputs must be a non-empty list"),
    "output-name": (_set(["interface", "functions", 0, "outputs", 0, "name"], "a b"),
                    "interface.functions[0].outputs[0].name must be an identifier"),
    "output-shape": (_set(["interface", "functions", 0, "outputs", 0, "shape"], [-1]),
                     "interface.functions[0].outputs[0].shape[0] must be a size"),
    "outputs-disagree": (_set(["interface", "functions", 0, "outputs", 0, "shape"], [3, 3]),
                         "interface.functions[0].shape does not match its outputs"),
    "solve-not-identifier": (_set(["interface", "functions", 0, "solve"], 'M" ; x'),
                             "is not an identifier"),
    "size-bool": (_set(["interface", "functions", 0, "arguments", 0, "size"], True),
                  "interface.functions[0].arguments[0].size must be a size"),
    "arguments-dict": (_set(["interface", "functions", 0, "arguments"], {}),
                       "interface.functions[0].arguments must be a list (got dict)"),
    "solve-int": (_set(["interface", "functions", 0, "solve"], 1),
                  "solve must be a string or null"),
}


@pytest.mark.parametrize("case", MALFORMED)
def test_malformed_manifest_is_a_value_error(tmp_path, case):
    edit, message = MALFORMED[case]
    folder = copy_folder(tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest = edit(manifest) or manifest              # a new manifest, or edited in place
    (folder / "manifest.json").write_text(json.dumps(manifest))
    calls = [lambda b=b: codegen.load(folder, backend=b, cache=tmp_path / "cache")
             for b in ("numpy", "c", "auto")]
    calls.append(lambda: codegen.build_extension(folder, cache=tmp_path / "cache"))
    for call in calls:
        with warnings.catch_warnings():
            warnings.simplefilter("error")              # no fallback, no warning
            with pytest.raises(ValueError) as err:
                call()
        assert type(err.value) is ValueError            # not a KeyError or a BuildError
        text = str(err.value)
        assert text.startswith(f"{folder / 'manifest.json'}: ") and "\n" not in text
        assert message in text
    assert not (tmp_path / "cache").exists()            # nothing was built


def test_manifest_without_interface_is_a_build_problem(tmp_path):
    """A folder of an older eomgen (format 1: no `interface`) still loads with numpy."""
    folder = copy_folder(tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    del manifest["interface"]
    (folder / "manifest.json").write_text(json.dumps(manifest))
    assert codegen.load(folder, backend="numpy").backend == "numpy"
    with pytest.raises(BuildError, match="manifest has no interface"):
        codegen.load(folder, backend="c", cache=tmp_path / "cache")
    with pytest.warns(RuntimeWarning, match="manifest has no interface"):
        assert codegen.load(folder, cache=tmp_path / "cache").backend == "numpy"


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
    script = "import sys; from eomgen import codegen; print(codegen.build_extension(sys.argv[1], cache=sys.argv[2]))"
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


# codegen.load(backend="auto") in a process where, right after the entry is verified,
# "another user" renames the entry away and puts a planted one (signed, with a constructor)
# in its place: the race that loading by path loses.
RACE = """
import hashlib, importlib.machinery, json, os, shutil, stat, sys, tempfile, warnings
from eomgen import codegen
from eomgen.codegen import build as build_module
folder, backend, cache, planted = sys.argv[1:5]
real, swapped, loaded = build_module._inspect, [], []

def racing(entry, so_name):
    got = real(entry, so_name)
    if got[0] == build_module.OK and not swapped:
        swapped.append(str(entry))
        os.rename(entry, str(entry) + ".away")
        shutil.copytree(planted, entry)
    return got
build_module._inspect = racing

create = importlib.machinery.ExtensionFileLoader.create_module

def spy(self, spec):                                   # what is dlopened, and from where
    where = os.path.dirname(spec.origin)
    st = os.lstat(where)
    with open(spec.origin, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    loaded.append({"origin": spec.origin, "dir": where, "mode": stat.S_IMODE(st.st_mode),
                   "uid": st.st_uid, "tmp": tempfile.gettempdir(), "sha": digest})
    return create(self, spec)
importlib.machinery.ExtensionFileLoader.create_module = spy

with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    m = codegen.load(folder, backend=backend, cache=cache)
print(json.dumps({"backend": m.backend, "poisoned": hasattr(m, "POISONED"),
                  "file": getattr(m, "__file__", None), "swapped": swapped, "loaded": loaded,
                  "left": [os.path.exists(l["dir"]) for l in loaded],
                  "M": m.M([0.1, 0.2]).tolist() if hasattr(m, "M") else None,
                  "warnings": [str(w.message) for w in caught]}))
"""


@needs_cc
@pytest.mark.parametrize("when", ["cached", "built"])
def test_swap_after_verification_changes_nothing(tmp_path, pristine, when):
    """The object loaded is the one verified: its bytes, copied into a fresh private
    directory in the system temp dir (removed right after), not the cache's path."""
    planted = tmp_path / "planted"
    shutil.copytree(pristine.parent, planted)           # a signed entry of the same module
    marker = tmp_path / "PWNED"
    planted_sha = plant(planted / pristine.name, tmp_path, marker=marker)
    cache = tmp_path / "cache"
    if when == "cached":
        shutil.copytree(pristine.parent.parent, cache)
    got = load_elsewhere(cache, tmp_path, "auto", PLANAR, RACE, str(planted))
    so = cache / pristine.parent.name / pristine.name
    assert got["swapped"] == [str(so.parent)]           # the race happened ...
    assert sha(so) == planted_sha                       # ... and the plant is in the cache
    assert got["warnings"] == [] and got["backend"] == "c"
    assert not got["poisoned"] and not marker.exists()
    assert same_M(got["M"])
    assert got["file"] == str(so)
    [copy] = got["loaded"]                              # one dlopen: of the verified bytes
    assert copy["sha"] == sha(pristine) != planted_sha
    assert Path(copy["dir"]).parent == Path(copy["tmp"]) == tmp_path / "tmp"
    assert copy["mode"] == 0o700 and copy["uid"] == os.getuid()
    assert got["left"] == [False]                       # removed right after loading


@needs_cc
@pytest.mark.parametrize("header, planted", [
    ("math.h", "#error planted math.h\n"),
    ("stddef.h", "#error planted stddef.h\n"),
    ("math.h", "#include_next <math.h>\n#define sin(x) 0.0\n#define cos(x) 1.0\n"),
], ids=["math-error", "stddef-error", "math-poison"])
def test_headers_in_the_folder_do_not_shadow_the_system(tmp_path, header, planted):
    folder = copy_folder(tmp_path)
    (folder / header).write_text(planted)
    got = load_elsewhere(tmp_path / "cache", tmp_path, "c", folder)
    assert "error" not in got, got
    assert got["backend"] == "c" and same_M(got["M"])


PYMEM = b"""name = "pymem"
[[links]]
joint = "R"
a = 1.0
alpha = 0.0
d = 0.0
mass = 1.0
"""


@needs_cc
def test_robot_named_like_a_python_header(tmp_path, monkeypatch):
    """`#include "pymem.h"` in the binding is the robot's header, not Python's (a robot
    may not be named as a module, like datetime, whose header Python also has)."""
    from eomgen.derive.export import generate
    from eomgen.derive.tables.robot import parse_table
    folder, _ = generate(parse_table(PYMEM, "pymem.toml", suffix=".toml"), tmp_path / "out")
    monkeypatch.setenv("CC", shlex.join([*compiler(), "-Werror=implicit-function-declaration"]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = codegen.load(folder, backend="c", cache=tmp_path / "cache")
    py = codegen.load(folder, backend="numpy")
    assert c.backend == "c" and c.name == "pymem"
    q = np.array([[0.3], [-1.2], [2.0]])
    assert np.allclose(c.M(q), py.M(q), rtol=1e-12, atol=0)
    assert np.allclose(c.M([0.3]), py.M([0.3]), rtol=1e-12, atol=0)


@needs_cc
def test_key_covers_the_bytes_compiled(tmp_path, monkeypatch):
    folder = copy_folder(tmp_path)
    manifest = json.loads((folder / "manifest.json").read_text())
    source = folder / "planar2r.c"
    original = source.read_bytes()
    cache = tmp_path / "cache"
    real, keys = build_module.build_key, []

    def edited_after_hashing(*args):                    # the folder changes mid-build
        keys.append(real(*args))
        source.write_bytes(original + b"\n#error edited after hashing\n")
        return keys[-1]
    monkeypatch.setattr(build_module, "build_key", edited_after_hashing)
    so = codegen.build_extension(folder, cache=cache)   # compiles the bytes it hashed
    monkeypatch.undo()
    assert so.parent.name == keys[0] == build_module.build_key(
        manifest, original, (folder / "planar2r.h").read_bytes())
    assert build_module.read_sources(folder, "planar2r")[0] != original
    with pytest.raises(BuildError, match="edited after hashing"):   # another key: a rebuild
        codegen.build_extension(folder, cache=cache)
    source.write_bytes(original + b"\n/* edited */\n")
    rebuilt = codegen.build_extension(folder, cache=cache)
    assert rebuilt.parent.name != so.parent.name and so.is_file()
    assert rebuilt.parent.name == build_module.build_key(
        manifest, *build_module.read_sources(folder, "planar2r"))
