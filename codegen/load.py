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
    shapes and batch broadcasting; "auto" takes C when the folder has it and it builds,
    else numpy with one warning saying why. The module has `name`, `n`, `joint_types`,
    `convention`, `param_names`, `backend` and the generated functions.
    Raises FileNotFoundError or ValueError with a one-line message, and BuildError
    (backend "c") when the C cannot be built.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    folder, manifest = _manifest(path)
    if backend == "numpy":
        return _load_numpy(folder, manifest)
    if backend == "c":
        return _load_c(folder, manifest, cache)
    try:
        return _load_c(folder, manifest, cache)
    except BuildError as exc:
        warnings.warn(f"eomgen: using the numpy backend for {manifest['name']}: {exc}",
                      RuntimeWarning, stacklevel=2)
        return _load_numpy(folder, manifest)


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


def _load_c(folder: Path, manifest: dict, cache) -> ModuleType:
    path = build(folder, manifest, cache=cache)
    module_name = path.name.split(".")[0]
    if module_name in sys.modules:
        return sys.modules[module_name]
    loader = importlib.machinery.ExtensionFileLoader(module_name, str(path))
    spec = importlib.util.spec_from_file_location(module_name, path, loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    for key, value in manifest["interface"]["constants"].items():
        setattr(module, key, tuple(value) if isinstance(value, list) else value)
    module.backend = "c"
    module.__all__ = [*manifest["interface"]["constants"],
                      *(f["name"] for f in manifest["interface"]["functions"])]
    sys.modules[module_name] = module
    return module
