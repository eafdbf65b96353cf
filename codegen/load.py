"""Loading a generated folder as a module-like object, with the numpy or the C backend."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import re
import shutil
import sys
import tempfile
import warnings
from pathlib import Path
from types import ModuleType

from .build import BuildError, build, build_verified
from .manifest import MANIFEST, frozen, outputs, read_manifest

BACKENDS = ("auto", "c", "numpy", "jax", "casadi")

# The optional backends: the package each needs. (eomgen is not on the package index, so
# the hint names the package, not an extra of eomgen's.)
_OPTIONAL = {"jax": "jax", "casadi": "casadi"}


def _manifest(path) -> tuple[Path, dict]:
    """(folder, manifest) of `path`; FileNotFoundError if it has no manifest, ValueError
    (one line, naming the manifest file) if the manifest is not one eomgen wrote or is
    malformed (see _check_manifest): under every backend, never a KeyError later."""
    folder = Path(path)
    if folder.name == MANIFEST:
        folder = folder.parent
    manifest_path = folder / MANIFEST
    if not manifest_path.is_file():
        raise FileNotFoundError(f"{folder}: no {MANIFEST}; not a folder written by eomgen generate")
    try:
        manifest = read_manifest(manifest_path.read_text(encoding="utf-8"))
        _check_manifest(manifest)
    except ValueError as exc:
        raise ValueError(f"{manifest_path}: {' '.join(str(exc).split())}") from None
    return folder, manifest


# The names pasted into paths (`<name>.py`), C or module attributes must be identifiers.
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_ATTRIBUTE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")     # no dunders: setattr on a module
_MISSING = object()


def _check_manifest(manifest: dict) -> None:
    """ValueError (one line) unless `manifest` has what the loaders read, of the right
    types: `name` an identifier, `files` an object of strings and, if present (an older
    eomgen wrote none: the C backend then is a BuildError), `interface` with its
    `constants` and `functions`."""
    def fail(where: str, expected: str, got) -> None:
        found = "missing" if got is _MISSING else f"got {type(got).__name__}"
        raise ValueError(f"malformed manifest: {where} must be {expected} ({found})")

    def get(obj: dict, key: str, where: str, kind, expected: str):
        value = obj.get(key, _MISSING)
        if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
            fail(where, expected, value)
        return value

    def name(obj: dict, where: str, pattern=_IDENTIFIER) -> None:
        value = get(obj, "name", where, str, "an identifier")
        if not pattern.match(value):
            raise ValueError(f"malformed manifest: {where} must be an identifier "
                             f"(got {value[:40]!r})")

    name(manifest, "'name'")
    files = get(manifest, "files", "'files'", dict, "an object of strings")
    if not all(isinstance(v, str) for v in files.values()):
        fail("'files'", "an object of strings", next(v for v in files.values()
                                                   if not isinstance(v, str)))
    if "interface" not in manifest:
        return
    api = get(manifest, "interface", "'interface'", dict, "an object")
    constants = get(api, "constants", "'interface.constants'", dict, "an object")
    for key in constants:
        if not _ATTRIBUTE.match(key):
            raise ValueError(f"malformed manifest: interface.constants: {key[:40]!r} is not "
                             "an identifier")
    functions = get(api, "functions", "'interface.functions'", list, "a non-empty list")
    if not functions:
        raise ValueError("malformed manifest: 'interface.functions' must be a non-empty list "
                         "(got an empty list)")
    for i, f in enumerate(functions):
        where = f"interface.functions[{i}]"
        if not isinstance(f, dict):
            fail(where, "an object", f)
        name(f, f"{where}.name", _ATTRIBUTE)
        get(f, "doc", f"{where}.doc", str, "a string")
        solve = f.get("solve", _MISSING)
        if solve is not None and not isinstance(solve, str):
            fail(f"{where}.solve", "a string or null", solve)
        if isinstance(solve, str) and not _ATTRIBUTE.match(solve):   # pasted into C text
            raise ValueError(f"malformed manifest: {where}.solve: {solve[:40]!r} is not an "
                             "identifier")
        if "shape" in f or "outputs" not in f:      # format 2 has only `shape`
            _sizes(get(f, "shape", f"{where}.shape", list, "a list of sizes"), f"{where}.shape",
                   fail)
        if "outputs" in f:
            outputs = get(f, "outputs", f"{where}.outputs", list, "a non-empty list")
            if not outputs:
                fail(f"{where}.outputs", "a non-empty list", outputs)
            for j, o in enumerate(outputs):
                if not isinstance(o, dict):
                    fail(f"{where}.outputs[{j}]", "an object", o)
                name(o, f"{where}.outputs[{j}].name", _ATTRIBUTE)
                _sizes(get(o, "shape", f"{where}.outputs[{j}].shape", list, "a list of sizes"),
                       f"{where}.outputs[{j}].shape", fail)
            if "shape" in f and (len(outputs) != 1 or outputs[0]["shape"] != f["shape"]):
                raise ValueError(f"malformed manifest: {where}.shape does not match its outputs")
        for k, a in enumerate(get(f, "arguments", f"{where}.arguments", list, "a list")):
            there = f"{where}.arguments[{k}]"
            if not isinstance(a, dict):
                fail(there, "an object", a)
            name(a, f"{there}.name", _ATTRIBUTE)
            get(a, "doc", f"{there}.doc", str, "a string")
            size = get(a, "size", f"{there}.size", int, "a size (an integer >= 0)")
            if size < 0:
                fail(f"{there}.size", "a size (an integer >= 0)", size)



def _sizes(shape: list, where: str, fail) -> None:
    for k, s in enumerate(shape):
        if not isinstance(s, int) or isinstance(s, bool) or s < 0:
            fail(f"{where}[{k}]", "a size (an integer >= 0)", s)


def load(path: str | os.PathLike, backend: str = "auto", *,
         cache: str | os.PathLike | None = None) -> ModuleType:
    """The generated module in `path` (its folder, or the folder's manifest.json).

    backend "numpy" imports `<name>.py`; "jax" `<name>_jax.py` and "casadi"
    `<name>_casadi.py`, when the folder was generated with them (else FileNotFoundError
    saying how), and when JAX or CasADi is installed (else ModuleNotFoundError naming the
    extra); these two have `solving`, the names of the functions that give NaN at a
    singular M, and the CasADi module `shapes`, {function: (each result's numpy shape)};
    "c" builds (once, into the build cache, see
    eomgen.codegen.build) and imports the C extension, with the same functions, argument names,
    shapes and batch broadcasting; "auto" takes C when the folder has it and it builds
    and imports, else (on any failure: compiler, cache, import) numpy with one warning
    saying why. The module has `name`, `n`, `joint_types`, `convention`, `param_names`,
    `joint_limits` (per joint (lower, upper) or None), `configurations` ({name: q}),
    `backend` and the generated functions. A refused (unsafe) cache directory or entry
    is one RuntimeWarning; the build then goes to a private temporary directory.

    The C extension imported is the object's bytes as verified (owner, mode, SHA-256),
    copied into a fresh private directory (tempfile.mkdtemp, in the system temp dir),
    loaded from there and removed at once: never the cache's path, which may hold
    something else by then. Its `__file__` names the verified cache entry. (A temp dir
    mounted noexec makes that import fail: a BuildError, and numpy under "auto"; point
    TMPDIR elsewhere.)

    Raises FileNotFoundError, or ValueError with a one-line message naming the manifest
    when it is not one eomgen wrote or is malformed (under every backend: not a build
    problem, no fallback), and BuildError (backend "c") when the C cannot be built or
    imported, never an OSError.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    folder, manifest = _manifest(path)
    if backend == "numpy":
        return _load_numpy(folder, manifest)
    if backend in _OPTIONAL:
        return _load_optional(folder, manifest, backend)
    notes: list[str] = []              # refused cache directories, see eomgen.codegen.build
    try:
        module = _load_c(folder, manifest, cache, notes)
    except BuildError as exc:
        if backend == "c":
            _warn(notes)
            raise
        _warn([f"using the numpy backend for {manifest['name']}: {exc}", *notes])
        return _load_numpy(folder, manifest)
    _warn(notes)
    return module


def _warn(lines: list[str]) -> None:
    """One RuntimeWarning (attributed to load's caller) for all of `lines`, if any."""
    if lines:
        warnings.warn("eomgen: " + "; ".join(lines), RuntimeWarning, stacklevel=3)


def build_extension(path: str | os.PathLike, *, cache: str | os.PathLike | None = None) -> Path:
    """Build (or find in the cache) the C extension of the generated folder `path`;
    returns the shared object's path. Raises BuildError."""
    folder, manifest = _manifest(path)
    return build(folder, manifest, cache=cache)


def _load_numpy(folder: Path, manifest: dict) -> ModuleType:
    return _import_python(folder, manifest, f"{manifest['name']}.py", "numpy")


def _load_optional(folder: Path, manifest: dict, backend: str) -> ModuleType:
    """The JAX or CasADi module, after checking that the folder has it and that its
    package is installed."""
    package = _OPTIONAL[backend]
    file = f"{manifest['name']}_{backend}.py"
    if file not in manifest["files"]:
        raise FileNotFoundError(f"{folder}: generated without the {backend} backend; "
                                f"regenerate with eomgen generate ... --backend numpy,c,{backend}")
    if importlib.util.find_spec(package) is None:
        raise ModuleNotFoundError(f"the {backend} backend needs {package}: "
                                  f"pip install {package}", name=package)
    module = _import_python(folder, manifest, file, backend)
    # the functions that solve with M: NaN, not an exception, at a singular M here
    setattr(module, "solving", tuple(f["name"] for f in manifest["interface"]["functions"]
                                     if f.get("solve")))
    if backend == "casadi":
        # what numpy returns, which CasADi's n x 1 columns and 1 x 1 scalars do not say
        setattr(module, "shapes", {f["name"]: tuple(tuple(o["shape"]) for o in outputs(f))
                                   for f in manifest["interface"]["functions"]})
    return module


def _import_python(folder: Path, manifest: dict, file: str, backend: str) -> ModuleType:
    """Import the generated Python module `file` once per content (its hash in the
    manifest names it in sys.modules)."""
    source = folder / file
    digest = manifest["files"].get(file, "")[:16]
    module_name = f"_eomgen_{Path(file).stem}_{digest}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    spec = importlib.util.spec_from_file_location(module_name, source)
    if spec is None or spec.loader is None:
        raise FileNotFoundError(f"{source}: cannot be imported")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    setattr(module, "backend", backend)
    sys.modules[module_name] = module
    return module


def _one_line(exc: BaseException) -> str:
    """`exc` as one line, for a BuildError: its type and its message's words."""
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"


def _load_c(folder: Path, manifest: dict, cache, notes: list[str]) -> ModuleType:
    """Build (or find verified in the cache) and import the C extension. Any failure,
    also an unexpected one or a failing module init, is a one-line BuildError, so that
    "auto" can always fall back to numpy."""
    name = manifest["name"]
    try:
        path, data = build_verified(folder, manifest, cache=cache, notes=notes)
    except BuildError:
        raise
    except Exception as exc:
        raise BuildError(f"{name}: building the C backend failed: {_one_line(exc)}") from None
    module_name = path.name.split(".")[0]
    if module_name in sys.modules:
        return sys.modules[module_name]
    module = _import_verified(name, module_name, path, data)
    api = manifest["interface"]
    for key, value in api["constants"].items():
        setattr(module, key, frozen(value))
    setattr(module, "backend", "c")
    setattr(module, "__all__", [*api["constants"], *(f["name"] for f in api["functions"])])
    sys.modules[module_name] = module
    return module


def _import_verified(name: str, module_name: str, path: Path, data: bytes) -> ModuleType:
    """Import the extension `module_name` from `data`, the verified bytes of the cached
    `path`: written into a fresh private directory (mkdtemp: 0700, in the system temp
    dir), loaded (dlopen) from there, and the directory removed right after, loaded or
    not (the mapping stays). BuildError (one line) on any failure."""
    try:
        tmp = tempfile.mkdtemp(prefix="eomgen-load-")
    except OSError as exc:
        raise BuildError(f"{name}: no private temporary directory to load {path.name} from: "
                         f"{_one_line(exc)}") from None
    try:
        copy = os.path.join(tmp, path.name)
        fd = os.open(copy, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
                     | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0), 0o700)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        loader = importlib.machinery.ExtensionFileLoader(module_name, copy)
        spec = importlib.util.spec_from_file_location(module_name, copy, loader=loader)
        assert spec is not None                   # a spec always, given the loader
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except Exception as exc:
        raise BuildError(f"{name}: importing {path} failed: {_one_line(exc)}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    module.__file__ = str(path)
    return module
