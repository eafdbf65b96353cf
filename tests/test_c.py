"""The generated C: compiles with strict warnings as errors, and a tiny main.c linked
against it (no Python) prints the same M and tau as the numpy backend."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from eomgen import load_robot
from tests.conftest import GENERATED, ZOO, rel, states

COMPILERS = [c for c in ("gcc", "clang") if shutil.which(c)]
FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
pytestmark = [pytest.mark.cc,
              pytest.mark.skipif(not COMPILERS, reason="no C compiler (gcc or clang) on PATH")]

MAIN = """#include <stdio.h>
#include "{name}.h"
int main(void) {{
    const double q[{n}] = {{{q}}}, qd[{n}] = {{{qd}}}, qdd[{n}] = {{{qdd}}};
    double M[{n} * {n}], tau[{n}], qdd2[{n}];
    double qb[2 * {n}], qdb[2 * {n}], qddb[2 * {n}], taub[2 * {n}], Mb[2 * {n} * {n}];
    int i;
    for (i = 0; i < 2 * {n}; ++i) {{ qb[i] = q[i % {n}]; qdb[i] = qd[i % {n}]; qddb[i] = qdd[i % {n}]; }}
    {name}_M_batch(2, qb, Mb);
    {name}_inverse_dynamics_batch(2, qb, qdb, qddb, taub);
    {name}_M(q, M);
    {name}_inverse_dynamics(q, qd, qdd, tau);
    if ({name}_forward_dynamics(q, qd, tau, qdd2) != 0) return 1;
    for (i = 0; i < {n} * {n}; ++i) printf("%.17g\\n", M[i]);
    for (i = 0; i < {n}; ++i) printf("%.17g\\n", tau[i]);
    for (i = 0; i < {n}; ++i) printf("%.17g\\n", qdd2[i]);
    for (i = 0; i < 2 * {n} * {n}; ++i) printf("%.17g\\n", Mb[i]);
    for (i = 0; i < 2 * {n}; ++i) printf("%.17g\\n", taub[i]);
    return 0;
}}
"""


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("name", ZOO)
def test_standalone_c_matches_numpy(tmp_path, zoo_module, name, cc):
    robot = load_robot(name)
    gen = zoo_module(name)
    n = robot.n
    q, qd, qdd = (x[0] for x in states(robot, count=1, seed=7))
    fmt = lambda v: ", ".join(repr(float(x)) for x in v)  # noqa: E731
    (tmp_path / "main.c").write_text(MAIN.format(name=name, n=n, q=fmt(q), qd=fmt(qd), qdd=fmt(qdd)))
    exe = tmp_path / "main"
    subprocess.run([cc, *FLAGS, f"-I{GENERATED / name}", str(tmp_path / "main.c"),
                    str(GENERATED / name / f"{name}.c"), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    out = np.array([float(x) for x in subprocess.run([str(exe)], check=True, capture_output=True,
                                                     text=True).stdout.split()])
    M, tau, qdd2 = out[: n * n].reshape(n, n), out[n * n: n * n + n], out[n * n + n: n * n + 2 * n]
    Mb, taub = out[n * n + 2 * n: 3 * n * n + 2 * n], out[3 * n * n + 2 * n:]
    # the batch entry points (SIMD lanes, their own sine and cosine): the single-state
    # functions' numbers to rounding
    assert rel(Mb, np.tile(M.ravel(), 2)) < 1e-14 and rel(taub, np.tile(tau, 2)) < 1e-14
    assert rel(M, gen.M(q)) < 1e-12
    assert rel(tau, gen.inverse_dynamics(q, qd, qdd)) < 1e-12
    assert rel(qdd2, qdd) < 1e-9
