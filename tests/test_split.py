"""The C of the largest functions, compiled in parts (codegen/emit_c.py, SPLIT_OPS):
with the thresholds lowered so that small robots split into many parts, the parts'
numbers are the numpy backend's, the C is strict C99, and an output that is an
argument's memory still sees the argument's values (the copy made before the parts)."""

from __future__ import annotations

import shutil
import subprocess

import pytest
import sympy as sp

from eomgen import codegen
import importlib
from eomgen.codegen.ir import Argument, FunctionSpec, ModuleSpec, Output
from eomgen.codegen.lower import lower_module
from eomgen import load_robot
from eomgen.derive.export import generate
from tests.conftest import DATA, as_tuple, call_arguments, rel

emit_c = importlib.import_module("eomgen.codegen.emit_c")   # (codegen.emit_c is also a function)
CC = next((c for c in ("cc", "gcc", "clang") if shutil.which(c)), None)
pytestmark = [pytest.mark.cc, pytest.mark.skipif(CC is None, reason="no C compiler on PATH")]
ROBOTS = ["planar3r", str(DATA / "friction2r.toml"), str(DATA / "symbolic_pi.toml")]


@pytest.fixture(scope="module")
def split(tmp_path_factory):
    """{table: (robot, folder)} generated with parts of 5 statements above 40 operations,
    and, as for the large functions that split (SPLIT_OPS > LANE_MAX_OPS), no lane loop
    above 40: their batches loop over the single-state function in parts."""
    saved = emit_c.SPLIT_OPS, emit_c.PART_STATEMENTS, emit_c.LANE_MAX_OPS
    emit_c.SPLIT_OPS, emit_c.PART_STATEMENTS, emit_c.LANE_MAX_OPS = 40, 5, 40
    try:
        out = {}
        for table in ROBOTS:
            robot = load_robot(table)
            folder, _ = generate(robot, tmp_path_factory.mktemp("split"), backend="numpy,c")
            out[table] = robot, folder
        return out
    finally:
        emit_c.SPLIT_OPS, emit_c.PART_STATEMENTS, emit_c.LANE_MAX_OPS = saved


@pytest.mark.parametrize("table", ROBOTS)
def test_parts_compute_what_numpy_computes(split, table):
    robot, folder = split[table]
    source = (folder / f"{robot.name}.c").read_text()
    assert source.count("_part1_(") >= 3          # several functions in several parts
    assert "\n        EOMGEN_LANE_LOOP\n" in source   # the small ones in lanes
    c, py = codegen.load(folder, backend="c"), codegen.load(folder, backend="numpy")
    names = sorted(f for f in py.__all__ if callable(getattr(py, f)))   # (not ArrayLike)
    count = 2 * emit_c.LANES + 3          # the batch entry points (from MIN_LANES states)
    for k, fname in enumerate(names):
        args = call_arguments(robot, py, getattr(py, fname), seed=80 + k, count=count)
        for got, want in zip(as_tuple(getattr(c, fname)(*args)), as_tuple(getattr(py, fname)(*args))):
            assert rel(got, want) < 1e-13, fname
        one = [a[1] if a.ndim == 2 else a for a in args]        # the single-state function
        for got, want in zip(as_tuple(getattr(c, fname)(*one)), as_tuple(getattr(py, fname)(*one))):
            assert rel(got, want) < 1e-13, fname


def test_parts_are_strict_c99(split):
    robot, folder = split[ROBOTS[1]]
    subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-c",
                    str(folder / f"{robot.name}.c"), "-o", str(folder / "strict.o")],
                   check=True, capture_output=True, text=True)


@pytest.mark.parametrize("parts", [True, False])
def test_an_output_in_an_arguments_memory(tmp_path, parts):
    """out = (x1 x0, x0 + x1) written over x. In parts of one statement, the second part
    reads x0 after the first wrote out[0] (x0's memory): the copy of the arguments made
    before the parts keeps the x that was passed. In one function (codegen.schedule's
    order, out[0] stored as soon as known), every argument is read before the first
    store."""
    x0, x1 = sp.symbols("x0 x1")
    f = FunctionSpec("swap", "test", (Argument("x", (x0, x1)),),
                     Output.from_matrix(sp.Matrix([x1 * x0, x0 + x1]), (2,)))
    spec = ModuleSpec("split_alias", ("test",), (), (f,))
    saved = emit_c.SPLIT_OPS, emit_c.PART_STATEMENTS
    if parts:
        emit_c.SPLIT_OPS, emit_c.PART_STATEMENTS = 0, 1
    try:
        files = emit_c.emit_c(spec, lower_module(spec))
    finally:
        emit_c.SPLIT_OPS, emit_c.PART_STATEMENTS = saved
    # the part functions: defined and called, or none
    assert files["split_alias.c"].count("split_alias_swap_part1_(") == (2 if parts else 0)
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "main.c").write_text(MAIN)
    exe = tmp_path / "main"
    subprocess.run([CC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-o",
                    str(exe), str(tmp_path / "main.c"), str(tmp_path / "split_alias.c")],
                   check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    assert [float(v) for v in out] == [6.0, 5.0]        # x = (2, 3): (3 * 2, 2 + 3)


MAIN = """#include <stdio.h>
#include "split_alias.h"
int main(void) {
    double x[2] = {2.0, 3.0};
    split_alias_swap(x, x);
    printf("%.17g %.17g\\n", x[0], x[1]);
    return 0;
}
"""
