"""eomgen's code generator: lowers a ModuleSpec (codegen.ir) and emits numpy code.

It knows nothing of robots, only the intermediate representation.
"""

from . import text
from .emit_c import emit_c
from .emit_numpy import emit_numpy, lower_module
from .lower import module_ops
from .ir import (IDENTITY, ZERO, Argument, Call, CompositeSpec, Factor, FunctionSpec, Let,
                 ModuleSpec, Output, Result, Solve, SolveSpec, validate)
from .build import BuildError
from .load import BACKENDS as LOAD_BACKENDS, build_extension, load
from .manifest import MANIFEST, emit_manifest, interface
from .write import OutputError, check_file_target, check_outdir, write_file, write_folder

__all__ = ["Argument", "Call", "FunctionSpec", "ModuleSpec", "Output", "SolveSpec",
           "CompositeSpec", "Let", "Factor", "Solve", "Result", "IDENTITY", "ZERO",
           "validate", "emit_numpy", "emit_c", "BACKENDS", "LOAD_BACKENDS", "lower_module", "module_ops", "emit_manifest", "write_folder",
           "OutputError", "check_outdir", "check_file_target", "write_file", "load",
           "build_extension", "BuildError", "MANIFEST", "generate", "text"]


BACKENDS = ("numpy", "c", "all")


def generate(spec: ModuleSpec, outdir, *, meta: dict, force: bool = False,
             backend: str = "all"):
    """Validate, lower, emit and write `spec` to outdir/<name>; returns (folder, lowered).

    The numpy module is always written; backend "c" or "all" adds `<name>.h`, `<name>.c`.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    validate(spec)
    lowered = lower_module(spec)
    files = emit_numpy(spec, lowered)
    if backend in ("c", "all"):
        files.update(emit_c(spec, lowered))
    ops = {k: {"adds": v.adds, "muls": v.muls, "divs": v.divs, "functions": v.functions,
               "total": v.total}
           for k, v in module_ops(spec, lowered).items()}
    files[MANIFEST] = emit_manifest(spec.name, meta, files, ops, interface(spec))
    return write_folder(files, outdir, spec.name, force=force), lowered
