"""Building the C backend of a generated folder into a CPython extension, with a cache.

The binding (templates/c/binding.c.jinja) is rendered from the manifest's `interface`
and compiled together with `<name>.c` by the system C compiler into
`<cache>/<key>/_eomgen_<name>_<key>.<ext>`, where the key hashes everything the shared
object depends on: both sources, the header, the binding, the flags (and, with
-march=native, the CPU), the Python ABI and numpy's version. A later load with the same
key imports the cached object without compiling. The cache is `$EOMGEN_CACHE`, else `$XDG_CACHE_HOME/eomgen`, else
`~/.cache/eomgen`: never the user's source tree unless asked (`cache=`).

What is compiled is what is hashed: `<name>.c` and `<name>.h` are read from the folder
once, the key is computed from those bytes, and the compiler gets copies of them written
next to the rendered binding in a fresh private directory (tempfile.mkdtemp: 0700, in
the system temp dir), with no -I of the folder. So a later edit of the folder cannot
slip into a build under an older key, a `math.h` or `stddef.h` in the folder cannot
shadow the system's, and `#include "<name>.h"` finds the robot's header (next to the
including source) even when Python's include dir has one of that name (`datetime.h`).
The object is read back into memory there and staged into the cache from those bytes.

Builds are staged in a temporary folder inside the cache and `<key>/` is renamed into
place, so two processes building the same key at once both end with a complete entry.

The cache holds code that is loaded into the process, so nobody else may write it:

- Directories we create (the cache, its missing parents, each `<key>/`) are 0700.
- A cache root must be a directory owned by us and not group/other-writable; else (a
  shared `$EOMGEN_CACHE=/tmp/x`) its `eomgen-<uid>/` is used, made 0700; if that is not
  ours and private either, a fresh private temporary directory, with one warning.
- Each `<key>/` holds the object and `<module>.sha256`, its SHA-256, and is renamed into
  place whole. Before an object is loaded (found cached, or just built), the directory
  and both files must be ours, not group/other-writable, regular files (no symlinks),
  and the object's SHA-256 must match the record.
- An entry of ours that fails this (truncated, modified, record missing) is rebuilt in
  place; one owned by another user or group/other-writable is refused with one warning
  and never touched, and the build goes to a private temporary directory.

What is loaded is what was verified, by construction, not by path: each file is read
once through one descriptor (opened without following a symlink or blocking on a FIFO),
its owner, mode and type are checked with fstat on that descriptor, and the object's
SHA-256 is computed from the very bytes read. build_verified() returns those bytes, and
eomgen.codegen.load writes them into a fresh private directory (tempfile.mkdtemp), loads
(dlopen) that copy and removes it at once. Whatever happens to the cache afterwards (a
user who may rename entries of a shared root moving our `eomgen-<uid>/` away and putting
a library of theirs in its place between the check and the load) cannot change what is
loaded. That is also why the ancestors of the cache (the shared `/tmp/x` above
`eomgen-<uid>/`, the parents of `~/.cache/eomgen`) need not be vetted: a path swapped
anywhere above an entry can only make the entry fail verification (refused, or rebuilt),
never get unverified bytes loaded. The checks on the root and the entry directory decide
only where we write.
"""

from __future__ import annotations

import atexit
import errno
import hashlib
import os
import platform
import re
import shlex
import shutil
import stat
import subprocess
import sys
import sysconfig
import tempfile
import warnings
from pathlib import Path

import numpy

from .emit_c import LANES
from .emit_numpy import OUT_DOC, SINGULAR
from .ir import MAX_AXES, MAX_OUTPUTS, RCOND
from .manifest import outputs
from .templating import render
from .text import c_comment, c_string

# -std=c99: the generated C and the binding are C99; Python's and numpy's headers build
# under it too (gcc 12: only -Wpedantic notes from numpy's headers, no errors). -pthread:
# the binding splits large batches across POSIX threads (glibc before 2.34 keeps them in
# libpthread; gcc and clang accept the flag everywhere, a no-op on macOS). OPTIMISE:
# -ffp-contract=fast lets the compiler fuse a*b + c into one FMA where the CPU has it (in
# ISO C mode it would not: the Puma 560's batch inverse dynamics 40 -> 31 ns a state
# here); -fno-trapping-math lets it compute both sides of a ?: and select, as SIMD lanes
# must (Coulomb friction's sign, the lane sine's quadrant), where the target has no
# masked operations. A fused a*b + c rounds once where the two operations rounded twice,
# so results may differ in the last bit from a build without it (the tests allow for
# rounding); FP exception flags are not part of our interface. -fno-tree-slp-vectorize:
# gcc's basic-block vectoriser packs a single state's scalar statements into vectors, which
# with -march=native made straight-line code slower (Puma 560 in C: M 106 -> 70 ns,
# dynamics 205 -> 126 without it); the lane loops use the loop vectoriser, which stays on.
# clang takes the same spelling.
OPTIMISE = ("-O2", "-ffp-contract=fast", "-fno-trapping-math", "-fno-tree-slp-vectorize")
FLAGS = ("-std=c99", *OPTIMISE, "-pthread", "-fPIC", "-shared")
# Tuned for the CPU that builds (on the Puma 560's inverse dynamics, 240 -> 202 ns per
# state here: FMA and wider registers); the cache key then names that CPU, so a cache
# shared between machines never hands one a build for another. EOMGEN_NATIVE=0 turns it
# off; a compiler that refuses the flag is retried without it.
NATIVE = ("-march=native",)


def native() -> bool:
    """Whether builds add NATIVE: on Linux unless EOMGEN_NATIVE=0."""
    return sys.platform.startswith("linux") and os.environ.get("EOMGEN_NATIVE", "1") != "0"


# Set to "1", this environment variable silences the one line a build prints on stderr.
QUIET = "EOMGEN_QUIET"


def compile_flags() -> tuple[str, ...]:
    """Optimisation flags of a build (without -fPIC -shared): what bench/ uses too."""
    return OPTIMISE + (NATIVE if native() else ())


def cpu_id() -> str:
    """The machine and its CPU feature flags, which -march=native depends on."""
    flags = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            flags = next((ln for ln in f if ln.startswith(("flags", "Features"))), "")
    except OSError:
        pass
    return platform.machine() + ":" + hashlib.sha256(flags.encode()).hexdigest()[:16]
BUILD_TIMEOUT = 1800   # seconds; a 20-joint chain builds in about a minute here (emit_c.SPLIT_OPS)


class BuildError(RuntimeError):
    """The C backend cannot be built here (no compiler, or the compiler failed)."""


def cache_dir() -> Path:
    """The build cache: $EOMGEN_CACHE, else $XDG_CACHE_HOME/eomgen, else ~/.cache/eomgen."""
    if os.environ.get("EOMGEN_CACHE"):
        return Path(os.environ["EOMGEN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "eomgen"


# What check_entry finds in `<root>/<key>/`.
OK, MISSING, DAMAGED, FOREIGN = "ok", "missing", "damaged", "foreign"
_TEMP_ROOT: Path | None = None   # this process's private fallback cache, see _temp_root


def _refusal(st: os.stat_result) -> str | None:
    """Why a cache directory or file with status `st` may hold another user's writes
    (None if it cannot): not owned by us, or writable by group or others."""
    if not hasattr(os, "getuid"):
        return None                                   # no POSIX owners (Windows)
    if st.st_uid != os.getuid():
        return f"owned by uid {st.st_uid}, not {os.getuid()}"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"writable by group or others (mode {stat.S_IMODE(st.st_mode):04o})"
    return None


def _root_refusal(path: Path, follow: bool = True) -> str | None:
    """Why `path` cannot be a cache root (None if it can): it must be a directory of ours
    that only we can write (a symlink to one, if `follow`: ~/.cache may be one)."""
    try:
        st = os.stat(path, follow_symlinks=follow)
    except OSError as exc:
        return exc.strerror or str(exc)
    if not stat.S_ISDIR(st.st_mode):
        return "not a directory"
    return _refusal(st)


def _mkdir_private(path: Path) -> bool:
    """Create directory `path` 0700 (chmod after mkdir: the umask may mask the owner's
    bits); False if it exists already."""
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        return False
    os.chmod(path, 0o700)
    return True


def _makedirs(path: Path) -> None:
    """Create `path` and its missing parents, each 0700 (Path.mkdir gives the parents
    the umask's mode)."""
    missing = []
    while not os.path.lexists(path) and path.parent != path:
        missing.append(path)
        path = path.parent
    for p in reversed(missing):
        _mkdir_private(p)


def _cache_root(cache: str | os.PathLike | None, notes: list[str]) -> Path:
    """The private directory builds go to: `cache` (else cache_dir()), created 0700 if
    missing, if it is ours and only we can write it; else its `eomgen-<uid>/` (a shared
    cache such as /tmp/x), if that is; else a private temporary directory, with a line
    appended to `notes` saying which directories were refused and why.

    Raises BuildError if `cache` does not exist and cannot be created.
    """
    root = Path(cache) if cache is not None else cache_dir()
    try:
        _makedirs(root)
    except OSError as exc:
        raise BuildError(f"the build cache {root} cannot be created: "
                         f"{exc.strerror or exc}: {exc.filename or root}") from None
    why = _root_refusal(root)
    if why is None:
        return root
    own = root / f"eomgen-{os.getuid()}"
    try:
        _mkdir_private(own)
        own_why = _root_refusal(own, follow=False)   # in a shared folder: no symlinks
    except OSError as exc:
        own_why = f"cannot be created: {exc.strerror or exc}"
    if own_why is None:
        return own
    temp = _temp_root()
    notes.append(f"refused the build cache {root} ({why}) and {own} ({own_why}); "
                 f"building in {temp}")
    return temp


def _temp_root() -> Path:
    """This process's private temporary cache (mkdtemp: 0700), made once and removed at
    exit: where builds go when the cache cannot be trusted."""
    global _TEMP_ROOT
    if _TEMP_ROOT is None or _root_refusal(_TEMP_ROOT) is not None:
        try:
            _TEMP_ROOT = Path(tempfile.mkdtemp(prefix="eomgen-"))
        except OSError as exc:
            raise BuildError(f"no private temporary directory for the build: {exc}") from None
        atexit.register(_remove_temp_root, _TEMP_ROOT, os.getpid())
    return _TEMP_ROOT


def _remove_temp_root(path: Path, pid: int) -> None:
    if os.getpid() == pid:                            # not in a forked child
        shutil.rmtree(path, ignore_errors=True)


def _record(so_name: str) -> str:
    """The name of the file recording the SHA-256 of the shared object `so_name`."""
    return so_name.split(".")[0] + ".sha256"


# One descriptor per file read: never follow a symlink, never block on a FIFO.
_READ = (os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
         | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))
_WRITE = (os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
          | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))


def _write_private(path: Path, data: bytes, mode: int) -> None:
    """Create `path` (which must not exist) holding `data`, with `mode` (fchmod after
    the open: the umask may mask the owner's bits)."""
    fd = os.open(path, _WRITE, mode)
    with os.fdopen(fd, "wb") as f:
        if hasattr(os, "fchmod"):
            os.fchmod(f.fileno(), mode)
        f.write(data)


def _write_record(entry: Path, so_name: str, digest: str) -> None:
    """Write `<module>.sha256` (sha256sum's format) for the object in `entry`, 0600."""
    _write_private(entry / _record(so_name), f"{digest}  {so_name}\n".encode("ascii"), 0o600)


def _read_checked(path: Path, limit: int = -1) -> tuple[str, str, bytes]:
    """(state, why, bytes) of the cache file `path`, read once through one descriptor
    whose fstat is checked: the bytes returned are those of the file that was checked.
    FOREIGN if that file is another user's or group/other-writable; DAMAGED if it is
    gone, not a regular file (a symlink or FIFO swapped in) or unreadable."""
    try:
        fd = os.open(path, _READ)
    except FileNotFoundError:
        return DAMAGED, f"{path}: missing", b""
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return DAMAGED, f"{path}: not a regular file", b""
        return DAMAGED, f"{path}: unreadable: {exc.strerror or exc}", b""
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        why = _refusal(st)
        if why:
            return FOREIGN, f"{path}: {why}", b""
        if not stat.S_ISREG(st.st_mode):
            return DAMAGED, f"{path}: not a regular file", b""
        try:
            return OK, "", f.read(limit)
        except OSError as exc:
            return DAMAGED, f"{path}: unreadable: {exc.strerror or exc}", b""


def check_entry(entry: Path, so_name: str) -> tuple[str, str]:
    """(state, why) of the cache entry `entry` for the object `so_name`: OK if it may be
    loaded; MISSING; FOREIGN if the directory or a file is another user's or group/other-
    writable (refused, never touched); DAMAGED if it is ours but not a verified build
    (not a directory or not regular files, record missing or malformed, SHA-256 mismatch).

    Symlinks are not followed: lstat throughout. What may be loaded is the bytes
    _inspect returns with OK, not whatever the path holds later.
    """
    return _inspect(entry, so_name)[:2]


def _inspect(entry: Path, so_name: str) -> tuple[str, str, bytes | None]:
    """check_entry's (state, why), and with OK the object's bytes: read once, checked
    (owner, mode, type, with fstat on the descriptor they were read through) and hashed;
    the only bytes of the entry that may be loaded."""
    try:
        st = os.lstat(entry)
    except FileNotFoundError:
        return MISSING, "", None
    except OSError as exc:
        return FOREIGN, f"{entry}: cannot be inspected: {exc.strerror or exc}", None
    why = _refusal(st)
    if why:
        return FOREIGN, f"{entry}: {why}", None
    if not stat.S_ISDIR(st.st_mode):
        return DAMAGED, f"{entry}: not a directory", None
    files = {}
    for file in (entry / so_name, entry / _record(so_name)):
        try:
            files[file] = os.lstat(file)
        except FileNotFoundError:
            continue
        except OSError as exc:
            return FOREIGN, f"{file}: cannot be inspected: {exc.strerror or exc}", None
        why = _refusal(files[file])
        if why:
            return FOREIGN, f"{file}: {why}", None
    for file in (entry / so_name, entry / _record(so_name)):
        if file not in files:
            return DAMAGED, f"{file}: missing", None
        if not stat.S_ISREG(files[file].st_mode):
            return DAMAGED, f"{file}: not a regular file", None
    state, why, text = _read_checked(entry / _record(so_name), 200)
    if state != OK:
        return state, why, None
    recorded = text.decode("ascii", errors="replace").split()
    state, why, data = _read_checked(entry / so_name)
    if state != OK:
        return state, why, None
    actual = hashlib.sha256(data).hexdigest()
    if not recorded or recorded[0] != actual:
        return (DAMAGED, f"{entry / so_name}: SHA-256 {actual[:16]}... does not match its "
                "record", None)
    return OK, "", data


def _discard(path: Path) -> None:
    """Remove a damaged entry of ours: renamed aside first, so the name frees at once."""
    trash = tempfile.mkdtemp(dir=path.parent, prefix=".old-")
    try:
        os.rename(path, os.path.join(trash, "entry"))
    except FileNotFoundError:
        pass                                          # a concurrent rebuild moved it first
    finally:
        shutil.rmtree(trash, ignore_errors=True)


def _publish(stage: Path, entry: Path, so_name: str) -> None:
    """Rename the finished `stage` directory to `entry`, so readers see a whole entry or
    none. An entry there already is kept if it verifies (a concurrent build of the same
    key won) and replaced if damaged (rebuilt in place)."""
    for _ in range(5):
        try:
            os.rename(stage, entry)
            return
        except OSError as exc:
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR):
                raise
        state, why = check_entry(entry, so_name)
        if state == OK:
            return
        if state == FOREIGN:
            raise BuildError(f"refused the cached build {why}")
        if state == DAMAGED:
            _discard(entry)
    raise BuildError(f"{entry}: replaced by other processes while publishing the build")


def compiler() -> list[str] | None:
    """The C compiler command: `$CC` if set, else the first of cc, gcc, clang on PATH."""
    if os.environ.get("CC"):
        cmd = shlex.split(os.environ["CC"])
        return cmd if cmd and shutil.which(cmd[0]) else None
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    return None


_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def _identifiers(api: dict, name: str) -> None:
    """The names the binding pastes into C as identifiers must be identifiers (a
    manifest is a file, and a file can be edited)."""
    names = [name] + [f["name"] for f in api["functions"]] + [
        a["name"] for f in api["functions"] for a in f["arguments"]] + [
        f["solve"] for f in api["functions"] if f["solve"] is not None]
    for n in names:
        if not isinstance(n, str) or not _IDENTIFIER.match(n):
            raise BuildError(f"manifest: {n!r} is not an identifier; regenerate the folder")


def render_binding(manifest: dict, module: str) -> str:
    """The binding's C source for `manifest`, as an extension module named `module`."""
    api = manifest["interface"]
    _identifiers(api, manifest["name"])
    functions = []
    for f in api["functions"]:
        outs = []
        for o in outputs(f):
            if len(o["shape"]) > MAX_AXES:
                raise BuildError(f"{f['name']}: outputs of more than {MAX_AXES} axes are not "
                                 "supported")
            size = 1
            for s in o["shape"]:
                size *= s
            outs.append({**o, "size": size})
        if len(outs) > MAX_OUTPUTS:
            raise BuildError(f"{f['name']}: more than {MAX_OUTPUTS} outputs")
        args = ", ".join(a["name"] for a in f["arguments"])
        lines = [f"    {a['name']}: array (..., {a['size']}){': ' + a['doc'] if a['doc'] else ''}"
                 for a in f["arguments"]]
        lines.append("    threads: the threads a large batch is split across (default: the "
                     "cores this process may use; results do not depend on it)")
        lines.append("    out: " + OUT_DOC[len(outs) > 1])
        doc = (f"{f['name']}({args}, *, threads=None, out=None)\n--\n\n{f['doc']}\n\nArguments:\n"
               + "\n".join(lines))
        if len(outs) > 1:
            doc += ("\n\nReturns the tuple (" + ", ".join(
                f"{o['name']} (..., {', '.join(map(str, o['shape']))})" for o in outs) + ").")
        if f["solve"]:
            doc += "\n\n" + SINGULAR
        functions.append({**f, "outputs": outs, "docstring": c_string(doc)})
    return render("c/binding.c.jinja", name=manifest["name"], module=module, rcond=f"{RCOND:g}",
                  version=c_comment(str(manifest.get("eomgen", "?"))), functions=functions,
                  max_args=max(len(f["arguments"]) for f in functions),
                  max_outputs=MAX_OUTPUTS, max_axes=MAX_AXES, lanes=LANES)


def _includes() -> list[str]:
    return [sysconfig.get_paths()["include"], numpy.get_include()]


def read_sources(folder: Path, name: str) -> tuple[bytes, bytes]:
    """The bytes of `<name>.c` and `<name>.h` in `folder`, each read once: what the key
    is computed from and what is compiled. BuildError if one is missing or not a
    regular file (a FIFO is not waited on)."""
    out = []
    for suffix in (".c", ".h"):
        path = Path(folder) / f"{name}{suffix}"
        try:
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)
                         | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0))
        except FileNotFoundError:
            raise BuildError(f"{folder}: no {name}{suffix}; generate with --backend c "
                             "or all") from None
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise BuildError(f"{path}: not a regular file")
            out.append(f.read())
    return out[0], out[1]


def build_key(manifest: dict, source: bytes, header: bytes) -> str:
    """What the shared object depends on, hashed: `source` and `header` are the bytes
    of `<name>.c` and `<name>.h` that are compiled (see read_sources). The compiler is
    left out so that a cached build is used on a machine without one."""
    h = hashlib.sha256()
    for part in (
        source,
        header,
        render_binding(manifest, "_eomgen_binding").encode(),
        " ".join(FLAGS + (NATIVE + (cpu_id(),) if native() else ())).encode(),
        sysconfig.get_config_var("EXT_SUFFIX").encode(),
        sys.version.encode(),
        numpy.__version__.encode(),
    ):
        h.update(hashlib.sha256(part).digest())
    return h.hexdigest()[:20]


def build(folder: Path, manifest: dict, *, cache: str | os.PathLike | None = None,
          notes: list[str] | None = None) -> Path:
    """The path of the compiled extension for `folder`, compiling it if not cached (or if
    the cached entry is damaged), verified as the module docstring says.

    A cache directory or entry refused as unsafe is reported as a line appended to
    `notes`, or (when None) as one RuntimeWarning. Raises BuildError with one line
    saying what is missing or what failed, also for OS errors on the cache.
    """
    collected = [] if notes is None else notes
    try:
        return build_verified(folder, manifest, cache=cache, notes=collected)[0]
    finally:
        if notes is None:
            for note in collected:
                warnings.warn(f"eomgen: {note}", RuntimeWarning, stacklevel=3)


def build_verified(folder: Path, manifest: dict, *, cache: str | os.PathLike | None,
                   notes: list[str]) -> tuple[Path, bytes]:
    """build()'s path and the object's bytes as verified: read once, and owner, mode and
    SHA-256 checked on those bytes. Load these, never the path (see the module
    docstring): the path may hold something else by then. Refusals go to `notes`."""
    try:
        return _build(folder, manifest, cache, notes)
    except OSError as exc:
        raise BuildError(f"{manifest['name']}: building the C backend failed: {exc}") from None


def _build(folder: Path, manifest: dict, cache, notes: list[str]) -> tuple[Path, bytes]:
    """build_verified(): find a verified entry, or compile, publish and verify one."""
    name = manifest["name"]
    source, header = read_sources(folder, name)
    if "interface" not in manifest:
        raise BuildError(f"{folder}: manifest has no interface; regenerate with this eomgen")
    key = build_key(manifest, source, header)
    module = f"_eomgen_{name}_{key}"
    so_name = module + sysconfig.get_config_var("EXT_SUFFIX")
    root = _cache_root(cache, notes)
    state, why, data = _inspect(root / key, so_name)
    if state == FOREIGN:
        root = _temp_root()
        notes.append(f"refused the cached build {why}; building {name} in {root}")
        state, why, data = _inspect(root / key, so_name)
    if state == OK:
        assert data is not None                   # _inspect gives OK with the bytes
        return root / key / so_name, data
    if state == FOREIGN:
        raise BuildError(f"{name}: refused the cached build {why}")
    cc = compiler()
    if cc is None:
        raise BuildError("backend 'c' needs a C compiler: none found ($CC unset or not found, and "
                         "no cc, gcc or clang on PATH); install one (e.g. apt install gcc) or use "
                         "backend='numpy'")
    include = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if not include.is_file():
        raise BuildError(f"backend 'c' needs the Python headers: {include} is missing "
                         "(e.g. apt install python3-dev)")
    # the first load compiles for seconds: say so, once per build, as `generate` does
    # (EOMGEN_QUIET=1, which `eomgen ... -q` sets, silences it)
    if os.environ.get(QUIET) != "1":
        print(f"eomgen: compiling the C backend of {name} (once; cached in {root})",
              file=sys.stderr, flush=True)
    built = _compile(cc, manifest, module, source, header, so_name)
    entry = root / key
    with tempfile.TemporaryDirectory(dir=root, prefix=".build-") as tmp:
        stage = Path(tmp) / "entry"
        _mkdir_private(stage)
        _write_private(stage / so_name, built, 0o700)
        _write_record(stage, so_name, hashlib.sha256(built).hexdigest())
        _publish(stage, entry, so_name)
    state, why, data = _inspect(entry, so_name)   # what is imported is what was verified
    if state != OK:
        raise BuildError(f"{name}: the build in {entry} fails verification: {why}")
    assert data is not None
    return entry / so_name, data


def _compile(cc: list[str], manifest: dict, module: str, source: bytes, header: bytes,
             so_name: str) -> bytes:
    """The bytes of the extension compiled from the binding and `source` (with `header`
    beside it); -march=native first when on, retried without it.

    All three are written into a fresh private directory (mkdtemp: 0700, in the system
    temp dir, not in the cache, whose path another user may be able to swap) and
    compiled there with no -I of the generated folder: `"<name>.h"` is found next to
    the including source, `<math.h>` only among the system's headers. The compiler runs
    in that folder with the sources named relatively, so its random name is not written
    into the object: a rebuild gives the same bytes.
    """
    name = manifest["name"]
    binding = render_binding(manifest, module).encode("utf-8")
    with tempfile.TemporaryDirectory(prefix="eomgen-build-") as tmp:
        work = Path(tmp)
        for file, data in ((f"{module}.c", binding), (f"{name}.c", source),
                           (f"{name}.h", header)):
            _write_private(work / file, data, 0o600)
        cmd = [*cc, *FLAGS, *(f"-I{p}" for p in _includes()), f"{module}.c", f"{name}.c",
               "-o", so_name, "-lm"]
        if sys.platform == "darwin":
            cmd[len(cc):len(cc)] = ["-undefined", "dynamic_lookup"]
        try:
            run = None
            if native():
                run = subprocess.run(cmd[:len(cc)] + list(NATIVE) + cmd[len(cc):], cwd=work,
                                     capture_output=True, text=True, timeout=BUILD_TIMEOUT)
            if run is None or run.returncode != 0:
                run = subprocess.run(cmd, cwd=work, capture_output=True, text=True,
                                     timeout=BUILD_TIMEOUT)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BuildError(f"{name}: compiling the C backend failed: {exc}") from None
        if run.returncode != 0:
            first = next((ln for ln in run.stderr.splitlines() if "error" in ln),
                         run.stderr.strip().splitlines()[-1] if run.stderr.strip() else "")
            raise BuildError(f"{name}: {cc[0]} failed (exit {run.returncode}): {first}")
        os.chmod(work / so_name, 0o700)             # a umask of 002 leaves it group-writable
        state, why, data = _read_checked(work / so_name)
        if state != OK:
            raise BuildError(f"{name}: the compiler's output {why}")
        return data
