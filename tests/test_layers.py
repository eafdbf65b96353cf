"""The house by stage: no module of derive/ imports one of a later stage, and codegen/
knows nothing of derive. Data flows one way:

    errors, symbols -> tables -> core -> dynamics -> model
        -> export (the one bridge to codegen) | verify | analysis -> present | identify
        -> cli
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# The stage of each module or subpackage of derive; a module may import its own stage
# and earlier ones. export, verify and analysis share a stage but do not import one
# another (checked below): each reads the model on its own.
STAGES = {
    "errors": 0, "symbols": 0, "tables": 1, "core": 2, "dynamics": 3, "model": 4,
    "export": 5, "verify": 5, "analysis": 5, "present": 6, "identify": 6, "cli": 7,
    "__main__": 8,
    "__init__": 8,       # derive itself, which re-exports from export and model
}
SIDEWAYS_FORBIDDEN = {"export", "verify", "analysis"}


def stage_of(parts: tuple[str, ...]) -> str:
    """'derive.tables.robot' -> 'tables'; the package itself -> '__init__'."""
    return parts[1] if len(parts) > 1 else "__init__"


def imports(path: Path, text: str) -> list[tuple[str, ...]]:
    """Every derive module that `text` (the source of `path`) imports, as absolute
    names split at the dots, including imports inside functions."""
    module = ("derive",) + path.relative_to(ROOT / "derive").with_suffix("").parts
    package = module[:-1]                 # a package's __init__ is named <package>.__init__
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else ()
            name = tuple(node.module.split(".")) if node.module else ()
            target = base + name if node.level else name
            if target[:1] != ("derive",):
                continue
            for alias in node.names:       # `from . import symbols` names a module
                out.append(target + (alias.name,) if len(target) < 3 else target)
        elif isinstance(node, ast.Import):
            out += [tuple(a.name.split(".")) for a in node.names if a.name.startswith("derive")]
    return out


def violations(path: Path, text: str | None = None) -> list[str]:
    """The imports of `path` that point to a later stage, or sideways between export,
    verify and analysis."""
    here = stage_of(("derive",) + path.relative_to(ROOT / "derive").with_suffix("").parts)
    if here == "__init__":
        return []                             # the package re-exports what users need
    out = []
    for target in imports(path, text if text is not None else path.read_text(encoding="utf-8")):
        there = stage_of(target)
        if there == "__version__":
            continue
        if there not in STAGES:               # a name the package re-exports (derive_model):
            there = "__init__"                # derive/__init__ imports the later stages
        if STAGES[there] > STAGES[here] or (
                here != there and here in SIDEWAYS_FORBIDDEN and there in SIDEWAYS_FORBIDDEN):
            out.append(f"{path.relative_to(ROOT)} ({here}) imports {'.'.join(target)} ({there})")
    return out


MODULES = sorted((ROOT / "derive").rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_upward_import(path):
    assert not violations(path)


def test_every_module_has_a_stage():
    for path in MODULES:
        parts = path.relative_to(ROOT / "derive").with_suffix("").parts
        assert parts[0] in STAGES or parts == ("__init__",), path


def test_codegen_knows_nothing_of_derive():
    for path in sorted((ROOT / "codegen").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) \
                    else [node.module or ""]
                assert not any(n.startswith("derive") for n in names), path


@pytest.mark.parametrize("where, line", [
    ("core/program.py", "from ..model import Model"),            # upward
    ("core/kinematics.py", "    from ..dynamics import energy"),  # upward, in a function
    ("export.py", "from .verify.numeric import NumericRobot"),   # sideways
    ("tables/robot.py", "import derive.core.inertia"),            # absolute, upward
    ("core/__init__.py", "from ..model import Model"),           # from a package's __init__
    ("dynamics/noc.py", "from .. import derive_model"),          # through the package
])
def test_the_checker_catches_a_wrong_arrow(where, line):
    path = ROOT / "derive" / where
    body = f"def f():\n{line}\n" if line.startswith(" ") else line + "\n"
    assert violations(path, path.read_text(encoding="utf-8") + "\n" + body)
