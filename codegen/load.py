"""Loading a generated folder as a module-like object, with the numpy or the C backend."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
import warnings
from pathlib import Path
from types import ModuleType

from .build import BuildError, build
from .manifest import MANIFEST, read_manifest

BACKENDS = ("auto", "c", "numpy")


def _manifest(path) -> tuple[Path, dict]:
    folder = Path(path)
    if folder.name == MANIFEST:
        folder = folder.parent
    manifest_path = folder / MANIFEST
    if not manifest_path.is_file():
        raise FileNotFoundError(f"{folder}: no {MANIFEST}; not a folder written by eomgen generate")
    try:
        return folder, read_manifest(manifest_path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ValueError(f"{manifest_path}: {exc}") from None


def load(path: str | os.PathLike, backend: str = "auto", *,
         cache: str | os.PathLike | None = None) -> ModuleType:
    """The generated module in `path` (its folder, or the folder's manifest.json).

    backend "numpy" imports `<name>.py`; "c" builds (once, into the build cache, see
    codegen.build) and imports the C extension, with the same functions, argument names,
    shapes and batch broadcasting; "auto" takes C when the folder has it and it builds
    and imports, else (on any failure: compiler, cache, import) numpy with one warning
    saying why. The module has `name`, `n`, `joint_types`, `convention`, `param_names`,
    `backend` and the generated functions. A refused (unsafe) cache directory or entry
    is one RuntimeWarning; the build then goes to a private temporary directory.
    Raises FileNotFoundError or ValueError with a one-line message, and BuildError
    (backend "c") when the C cannot be built or imported, never an OSError.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    folder, manifest = _manifest(path)
    if backend == "numpy":
        return _load_numpy(folder, manifest)
    notes: list[str] = []              # refused cache directories, see codegen.build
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
    name = manifest["name"]
    source = folder / f"{name}.py"
    digest = manifest["files"].get(f"{name}.py", "")[:16]
    module_name = f"_eomgen_{name}_{digest}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    spec = importlib.util.spec_from_file_location(module_name, source)
    if spec is None or spec.loader is None:
        raise FileNotFoundError(f"{source}: cannot be imported")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.backend = "numpy"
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
        path = build(folder, manifest, cache=cache, notes=notes)
    except BuildError:
        raise
    except Exception as exc:
        raise BuildError(f"{name}: building the C backend failed: {_one_line(exc)}") from None
    module_name = path.name.split(".")[0]
    if module_name in sys.modules:
        return sys.modules[module_name]
    try:
        loader = importlib.machinery.ExtensionFileLoader(module_name, str(path))
        spec = importlib.util.spec_from_file_location(module_name, path, loader=loader)
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except Exception as exc:
        raise BuildError(f"{name}: importing {path} failed: {_one_line(exc)}") from None
    for key, value in manifest["interface"]["constants"].items():
        setattr(module, key, tuple(value) if isinstance(value, list) else value)
    module.backend = "c"
    module.__all__ = [*manifest["interface"]["constants"],
                      *(f["name"] for f in manifest["interface"]["functions"])]
    sys.modules[module_name] = module
    return module
