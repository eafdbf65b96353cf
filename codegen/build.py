"""Building the C backend of a generated folder into a CPython extension, with a cache.

The binding (templates/c/binding.c.jinja) is rendered from the manifest's `interface`
and compiled together with `<name>.c` by the system C compiler into
`<cache>/<key>/_eomgen_<name>_<key>.<ext>`, where the key hashes everything the shared
object depends on: both sources, the header, the binding, the flags (and, with
-march=native, the CPU), the Python ABI and numpy's version. A later load with the same
key imports the cached object without compiling. The cache is `$EOMGEN_CACHE`, else `$XDG_CACHE_HOME/eomgen`, else
`~/.cache/eomgen`: never the user's source tree unless asked (`cache=`).

Builds go to a temporary folder inside the cache and are renamed into place, so two
processes building the same key at once both end with a complete object.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy

from .templating import render

FLAGS = ("-O2", "-fPIC", "-shared")
# Tuned for the CPU that builds (on the Puma 560's inverse dynamics, 240 -> 202 ns per
# state here: FMA and wider registers); the cache key then names that CPU, so a cache
# shared between machines never hands one a build for another. EOMGEN_NATIVE=0 turns it
# off; a compiler that refuses the flag is retried without it.
NATIVE = ("-march=native",)


def native() -> bool:
    """Whether builds add NATIVE: on Linux unless EOMGEN_NATIVE=0."""
    return sys.platform.startswith("linux") and os.environ.get("EOMGEN_NATIVE", "1") != "0"


def compile_flags() -> tuple[str, ...]:
    """Optimisation flags of a build (without -fPIC -shared): what bench/ uses too."""
    return ("-O2",) + (NATIVE if native() else ())


def cpu_id() -> str:
    """The machine and its CPU feature flags, which -march=native depends on."""
    flags = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            flags = next((ln for ln in f if ln.startswith(("flags", "Features"))), "")
    except OSError:
        pass
    return platform.machine() + ":" + hashlib.sha256(flags.encode()).hexdigest()[:16]
BUILD_TIMEOUT = 1800   # seconds; the largest zoo robot takes under two minutes at -O2


class BuildError(RuntimeError):
    """The C backend cannot be built here (no compiler, or the compiler failed)."""


def cache_dir() -> Path:
    """The build cache: $EOMGEN_CACHE, else $XDG_CACHE_HOME/eomgen, else ~/.cache/eomgen."""
    if os.environ.get("EOMGEN_CACHE"):
        return Path(os.environ["EOMGEN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "eomgen"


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


def _c_string(text: str) -> str:
    return json.dumps(text)   # a JSON string of ASCII text is a valid C string literal


def render_binding(manifest: dict, module: str) -> str:
    """The binding's C source for `manifest`, as an extension module named `module`."""
    api = manifest["interface"]
    functions = []
    for f in api["functions"]:
        if len(f["shape"]) > 2:
            raise BuildError(f"{f['name']}: outputs of more than 2 axes are not supported")
        size = 1
        for s in f["shape"]:
            size *= s
        args = ", ".join(a["name"] for a in f["arguments"])
        lines = [f"    {a['name']}: array (..., {a['size']}){': ' + a['doc'] if a['doc'] else ''}"
                 for a in f["arguments"]]
        doc = f"{f['name']}({args})\n--\n\n{f['doc']}\n\nArguments:\n" + "\n".join(lines)
        functions.append({**f, "size": size, "docstring": _c_string(doc)})
    return render("c/binding.c.jinja", name=manifest["name"], module=module,
                  version=manifest.get("eomgen", "?"), functions=functions,
                  max_args=max(len(f["arguments"]) for f in functions))


def _includes() -> list[str]:
    return [sysconfig.get_paths()["include"], numpy.get_include()]


def build_key(folder: Path, manifest: dict) -> str:
    """What the shared object depends on, hashed; the compiler is left out so that a
    cached build is used on a machine without one."""
    name = manifest["name"]
    h = hashlib.sha256()
    for part in (
        (folder / f"{name}.c").read_bytes(),
        (folder / f"{name}.h").read_bytes(),
        render_binding(manifest, "_eomgen_binding").encode(),
        " ".join(FLAGS + (NATIVE + (cpu_id(),) if native() else ())).encode(),
        sysconfig.get_config_var("EXT_SUFFIX").encode(),
        sys.version.encode(),
        numpy.__version__.encode(),
    ):
        h.update(hashlib.sha256(part).digest())
    return h.hexdigest()[:20]


def build(folder: Path, manifest: dict, *, cache: str | os.PathLike | None = None) -> Path:
    """The path of the compiled extension for `folder`, compiling it if not cached.

    Raises BuildError with one line saying what is missing or what failed.
    """
    name = manifest["name"]
    for suffix in (".c", ".h"):
        if not (folder / f"{name}{suffix}").is_file():
            raise BuildError(f"{folder}: no {name}{suffix}; generate with --backend c or all")
    if "interface" not in manifest:
        raise BuildError(f"{folder}: manifest has no interface; regenerate with this eomgen")
    key = build_key(folder, manifest)
    module = f"_eomgen_{name}_{key}"
    root = Path(cache) if cache is not None else cache_dir()
    target = root / key / (module + sysconfig.get_config_var("EXT_SUFFIX"))
    if target.is_file():
        return target
    cc = compiler()
    if cc is None:
        raise BuildError("backend 'c' needs a C compiler: none found ($CC unset or not found, and "
                         "no cc, gcc or clang on PATH); install one (e.g. apt install gcc) or use "
                         "backend='numpy'")
    include = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if not include.is_file():
        raise BuildError(f"backend 'c' needs the Python headers: {include} is missing "
                         "(e.g. apt install python3-dev)")
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".build-") as tmp:
        src = Path(tmp) / f"{module}.c"
        src.write_text(render_binding(manifest, module), encoding="utf-8")
        out = Path(tmp) / target.name
        cmd = [*cc, *FLAGS, *(f"-I{p}" for p in (*_includes(), folder)), str(src),
               str(folder / f"{name}.c"), "-o", str(out), "-lm"]
        if sys.platform == "darwin":
            cmd[len(cc):len(cc)] = ["-undefined", "dynamic_lookup"]
        try:
            run = None
            if native():
                run = subprocess.run(cmd[:len(cc)] + list(NATIVE) + cmd[len(cc):],
                                     capture_output=True, text=True, timeout=BUILD_TIMEOUT)
            if run is None or run.returncode != 0:
                run = subprocess.run(cmd, capture_output=True, text=True, timeout=BUILD_TIMEOUT)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BuildError(f"{name}: compiling the C backend failed: {exc}") from None
        if run.returncode != 0:
            first = next((ln for ln in run.stderr.splitlines() if "error" in ln),
                         run.stderr.strip().splitlines()[-1] if run.stderr.strip() else "")
            raise BuildError(f"{name}: {cc[0]} failed (exit {run.returncode}): {first}")
        os.replace(out, target)
    return target
