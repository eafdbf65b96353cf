"""eomgen's code generator: lowers a ModuleSpec (eomgen.codegen.ir) and emits numpy, C, JAX and
CasADi code.

It knows nothing of robots, only the intermediate representation.
"""

from typing import Callable

from . import text
from .emit_c import emit_c
from .emit_casadi import emit_casadi
from .emit_jax import emit_jax
from .emit_numpy import emit_numpy
from .lower import LoweredFunction, lower_module, module_ops
from .ir import (IDENTITY, ZERO, Argument, Call, CompositeSpec, Contract, Factor, FunctionSpec,
                 Let, ModuleSpec, Output, Result, Solve, SolveSpec, validate)
from .build import BuildError
from .load import BACKENDS as LOAD_BACKENDS, build_extension, load
from .manifest import MANIFEST, emit_manifest, interface
from .write import OutputError, check_file_target, check_outdir, write_file, write_folder

__all__ = ["Argument", "Call", "FunctionSpec", "ModuleSpec", "Output", "SolveSpec",
           "CompositeSpec", "Let", "Factor", "Solve", "Contract", "Result", "IDENTITY", "ZERO",
           "validate", "emit_numpy", "emit_c", "emit_jax", "emit_casadi", "BACKENDS",
           "EMITTERS", "backends", "LOAD_BACKENDS", "lower_module", "module_ops", "emit_manifest", "write_folder",
           "OutputError", "check_outdir", "check_file_target", "write_file", "load",
           "build_extension", "BuildError", "MANIFEST", "generate", "text"]


# The emitters, in the order their files are made; "all" is numpy and C (what generated/
# holds); JAX and CasADi are emitted when named.
EMITTERS: dict[str, Callable[[ModuleSpec, dict[str, LoweredFunction]], dict[str, str]]] = {
    "numpy": emit_numpy, "c": emit_c, "jax": emit_jax, "casadi": emit_casadi}
BACKENDS = (*EMITTERS, "all")


def backends(backend) -> tuple[str, ...]:
    """The emitters a `backend` names: one name, "all" (numpy and C), a comma-separated
    list of them, or a sequence; numpy always (it is every module's reference). ValueError
    (one line) for an unknown name."""
    names = backend.split(",") if isinstance(backend, str) else list(backend)
    chosen = {"numpy"}
    for name in (n.strip() for n in names):
        if name == "all":
            chosen |= {"numpy", "c"}
        elif name in EMITTERS:
            chosen.add(name)
        else:
            raise ValueError(f"unknown backend {name!r}: expected one of {', '.join(BACKENDS)}")
    return tuple(k for k in EMITTERS if k in chosen)


def generate(spec: ModuleSpec, outdir, *, meta: dict, force: bool = False,
             backend="all"):
    """Validate, lower, emit and write `spec` to outdir/<name>; returns (folder, lowered).

    `backend` as `backends` reads it: the numpy module `<name>.py` is always written; "c"
    adds `<name>.h`, `<name>.c`, "jax" `<name>_jax.py`, "casadi" `<name>_casadi.py`.
    """
    chosen = backends(backend)
    validate(spec)
    lowered = lower_module(spec)
    files = {}
    for name in chosen:
        files.update(EMITTERS[name](spec, lowered))
    ops = {k: {"adds": v.adds, "muls": v.muls, "divs": v.divs, "functions": v.functions,
               "total": v.total}
           for k, v in module_ops(spec, lowered).items()}
    files[MANIFEST] = emit_manifest(spec.name, meta, files, ops, interface(spec))
    return write_folder(files, outdir, spec.name, force=force), lowered
