"""Loading a generated folder as a module-like object."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

from .manifest import MANIFEST, read_manifest

BACKENDS = ("numpy",)


def load(path: str | os.PathLike, backend: str = "numpy") -> ModuleType:
    """Import the generated module in `path` (its folder, or the folder's manifest.json).

    Returns a module with `name`, `n`, `param_names` and the generated functions.
    Raises FileNotFoundError or ValueError with a one-line message.
    """
    if backend == "c":
        raise ValueError("backend 'c': the Python binding of the generated C is not available "
                         "yet; compile <name>.c yourself or use backend='numpy'")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    folder = Path(path)
    if folder.name == MANIFEST:
        folder = folder.parent
    manifest_path = folder / MANIFEST
    if not manifest_path.is_file():
        raise FileNotFoundError(f"{folder}: no {MANIFEST}; not a folder written by eomgen generate")
    try:
        manifest = read_manifest(manifest_path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ValueError(f"{manifest_path}: {exc}") from None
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
    sys.modules[module_name] = module
    return module
