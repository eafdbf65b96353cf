"""The house: one import name (eomgen), its stages pointing one way, no import circles.

The folders derive/ and codegen/ are installed as eomgen.derive and eomgen.codegen
(pyproject.toml's package-dir); eomgen/ is the public face that re-exports them. Within
derive, data flows one way:

    errors, symbols, version -> tables -> core -> dynamics -> model
        -> export (the one bridge to codegen) | verify | analysis -> present | identify
        -> cli

codegen knows nothing of derive; no module imports another that (directly or through
others) imports it back; no module imports the face of a package it is part of.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# where each installed package's files live (pyproject.toml, [tool.setuptools])
FOLDERS = {("eomgen",): ROOT / "eomgen", ("eomgen", "derive"): ROOT / "derive",
           ("eomgen", "codegen"): ROOT / "codegen"}
# The stage of each module or subpackage of derive; a module may import its own stage
# and earlier ones. export, verify and analysis share a stage but do not import one
# another (checked below): each reads the model on its own.
STAGES = {
    "errors": 0, "symbols": 0, "version": 0, "tables": 1, "core": 2, "dynamics": 3,
    "model": 4, "export": 5, "verify": 5, "analysis": 5, "present": 6, "identify": 6,
    "cli": 7,
}
SIDEWAYS_FORBIDDEN = {"export", "verify", "analysis"}

Name = tuple[str, ...]


def module_files() -> dict[Name, Path]:
    """Installed module name -> its file; a package's __init__ is named by the package."""
    out = {}
    for package, folder in FOLDERS.items():
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(folder).with_suffix("").parts
            if parts[:1] == ("templates",) or any(p.startswith(".") for p in parts):
                continue
            name = package + parts
            out[name[:-1] if parts[-1] == "__init__" else name] = path
    return out


def imports(name: Name, path: Path, text: str, known: set[Name]) -> set[Name]:
    """The eomgen modules that the source `text` of module `name` imports, inside
    functions too; `from package import module` names the module, `from module import
    function` the module."""
    package = name if path.name == "__init__.py" else name[:-1]
    out = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else ()
            target = base + (tuple(node.module.split(".")) if node.module else ())
            if target[:1] != ("eomgen",):
                continue
            for alias in node.names:
                out.add(target + (alias.name,) if target + (alias.name,) in known else target)
        elif isinstance(node, ast.Import):
            out |= {tuple(a.name.split(".")) for a in node.names if a.name.split(".")[0] == "eomgen"}
    return out


def graph(planted: dict[Name, str] | None = None) -> dict[Name, set[Name]]:
    """module -> the modules it imports; `planted` adds source lines to a module."""
    files = module_files()
    known = set(files)
    return {name: imports(name, path, path.read_text(encoding="utf-8")
                          + "\n" + (planted or {}).get(name, ""), known)
            for name, path in files.items()}


def circles(edges: dict[Name, set[Name]]) -> list[list[Name]]:
    """The import circles: strongly connected components of more than one module, or a
    module that imports itself (Tarjan's algorithm, iterative)."""
    index: dict[Name, int] = {}
    low: dict[Name, int] = {}
    stack: list[Name] = []
    on_stack: set[Name] = set()
    found = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        component.append(top)
                        if top == node:
                            break
                    if len(component) > 1 or node in edges.get(node, ()):
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(edges.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return found


def faces_imported(edges: dict[Name, set[Name]]) -> list[str]:
    """Modules that import the face (__init__) of a package they belong to: eomgen itself
    from inside it, eomgen.derive from derive's modules, and so on."""
    files = module_files()
    out = []
    for name, targets in edges.items():
        is_package = files[name].name == "__init__.py"
        for target in targets:
            inside = name[:len(target)] == target and (len(name) > len(target) or not is_package)
            if inside and files.get(target, Path()).name == "__init__.py":
                out.append(f"{'.'.join(name)} imports {'.'.join(target)}, its own package's face")
    return out


def stage_violations(edges: dict[Name, set[Name]]) -> list[str]:
    """derive's imports that point to a later stage, or sideways between export, verify
    and analysis; codegen's imports of derive or of the face."""
    out = []
    for name, targets in edges.items():
        if name[:2] == ("eomgen", "codegen"):
            out += [f"{'.'.join(name)} (codegen) imports {'.'.join(t)}"
                    for t in targets if t[:2] != ("eomgen", "codegen")]
        if name[:2] != ("eomgen", "derive") or len(name) < 3:
            continue
        here = name[2]
        for target in targets:
            if target[:2] != ("eomgen", "derive"):
                if target[:2] == ("eomgen", "codegen") and here == "export":
                    continue
                if target[:2] == ("eomgen", "codegen"):
                    out.append(f"{'.'.join(name)} imports codegen (only export may)")
                elif target == ("eomgen",):
                    out.append(f"{'.'.join(name)} imports the face eomgen")
                continue
            there = target[2] if len(target) > 2 else "__init__"
            if there == "__init__" or STAGES[there] > STAGES[here] or (
                    here != there and here in SIDEWAYS_FORBIDDEN and there in SIDEWAYS_FORBIDDEN):
                out.append(f"{'.'.join(name)} ({here}) imports {'.'.join(target)} ({there})")
    return out


def test_the_stages_point_one_way():
    assert not stage_violations(graph())


def test_no_import_circle():
    assert not circles(graph())


def test_no_module_imports_its_own_package_face():
    assert not faces_imported(graph())


def test_every_module_of_derive_has_a_stage():
    for name in module_files():
        if name[:2] == ("eomgen", "derive") and len(name) > 2:
            assert name[2] in STAGES, name


def test_the_packages_pyproject_installs_are_the_folders_here():
    import tomllib
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert {tuple(k.split(".")): ROOT / v for k, v in tool["package-dir"].items()} == FOLDERS
    packages = {".".join(n) for n, p in module_files().items() if p.name == "__init__.py"}
    assert set(tool["packages"]) == packages


def test_the_version_is_written_once():
    import tomllib
    from eomgen.derive.version import __version__
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"] == __version__


T = ("eomgen", "derive", "tables")


@pytest.mark.parametrize("where, line", [
    (T + ("robot",), "def f():\n    from .urdf import load_urdf"),          # robot <-> urdf
    (T + ("urdf",), "from .load import load_robot"),      # the dispatch and a reader
    (("eomgen", "codegen", "ir"), "from .lower import lower_module"),      # ir <-> lower
])
def test_the_checker_finds_a_planted_circle(where, line):
    assert circles(graph({where: line}))


@pytest.mark.parametrize("where, line", [
    (("eomgen", "derive", "export"), "from .. import __version__"),
    (("eomgen", "derive", "core", "trig"), "from eomgen import load_robot"),
    (("eomgen", "codegen", "dask"), "from . import generate"),  # codegen's face, inside
])
def test_the_checker_finds_a_face_imported_from_inside(where, line):
    assert faces_imported(graph({where: line}))


@pytest.mark.parametrize("where, line", [
    (("eomgen", "derive", "core", "program"), "from ..model import Model"),       # upward
    (("eomgen", "derive", "core", "kinematics"), "def f():\n    from ..dynamics import energy"),
    (("eomgen", "derive", "export"), "from .verify.numeric import NumericRobot"),  # sideways
    (("eomgen", "derive", "tables", "robot"), "import eomgen.derive.core.inertia"),
    (("eomgen", "derive", "core"), "from ..model import Model"),   # from a package's __init__
    (("eomgen", "derive", "verify", "check"), "from ...codegen import load"),  # not the bridge
    (("eomgen", "codegen", "lower"), "from ..derive.tables.robot import Robot"),
])
def test_the_checker_catches_a_wrong_arrow(where, line):
    assert stage_violations(graph({where: line}))
