"""The JAX backend: the numpy module's values, composable with jit, vmap and the
derivatives of JAX, which agree with the generated derivatives and with closed forms."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

jax = pytest.importorskip("jax")
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402

from eomgen import codegen  # noqa: E402
from eomgen import load_robot  # noqa: E402
from tests.conftest import CASES, REPO, as_tuple as _tuple, call_arguments as _arguments, rel, states  # noqa: E402

@pytest.mark.parametrize("name, symbolic", CASES)
def test_every_function_equals_numpy(fresh_module, name, symbolic):
    """In float64 on a batch of seeded states, every function (derivatives, solves and
    composites among them) equals the numpy backend to 1e-12 relative."""
    robot = load_robot(name)
    num, jx = fresh_module(name, "numpy", symbolic), fresh_module(name, "jax", symbolic)
    assert jx.backend == "jax" and jx.n == num.n and jx.__all__ == num.__all__
    for k, fname in enumerate(f for f in num.__all__ if callable(getattr(num, f))):
        args = _arguments(robot, num, getattr(num, fname), seed=k)
        want, got = _tuple(getattr(num, fname)(*args)), _tuple(getattr(jx, fname)(*args))
        assert len(want) == len(got), fname
        for w, g in zip(want, got):
            assert g.dtype == jnp.float64 and g.shape == w.shape, fname
            assert rel(g, w) < 1e-12, fname


def test_batch_axes_broadcast_like_numpy(fresh_module):
    robot = load_robot("planar3r")
    num, jx = fresh_module("planar3r", "numpy"), fresh_module("planar3r", "jax")
    q, qd, qdd = states(robot, count=12, seed=3)
    q, qd = q.reshape(3, 1, 4, 3)[:, :, :1], qd[:4]        # (3, 1, 1, 3) with (4, 3)
    for f, args in (("inverse_dynamics", (q, qd, qdd[0])), ("linearize", (q, qd, qdd[:4]))):
        for w, g in zip(_tuple(getattr(num, f)(*args)), _tuple(getattr(jx, f)(*args))):
            assert g.shape == w.shape and rel(g, w) < 1e-12
    with pytest.raises(ValueError, match=r"M: q must have shape \(\.\.\., 3\)"):
        jx.M(np.zeros(4))


@pytest.mark.parametrize("name", ["planar3r", pytest.param("puma560", marks=pytest.mark.slow)])
def test_jacfwd_equals_the_generated_derivatives(fresh_module, name):
    """JAX's forward mode through inverse_dynamics and forward_dynamics (through the
    unrolled LDL^T) against the generated d tau/d(q, qd) and d qdd/d(q, qd, tau)."""
    robot = load_robot(name)
    jx = fresh_module(name, "jax")
    q, qd, qdd = (x[0] for x in states(robot, count=1, seed=5))
    dq, dqd = jax.jacfwd(jx.inverse_dynamics, argnums=(0, 1))(q, qd, qdd)
    want_dq, want_dqd = jx.inverse_dynamics_derivatives(q, qd, qdd)
    assert rel(dq, want_dq) < 1e-10 and rel(dqd, want_dqd) < 1e-10
    tau = jx.inverse_dynamics(q, qd, qdd)
    X, Y, Z = jax.jacfwd(jx.forward_dynamics, argnums=(0, 1, 2))(q, qd, tau)
    want = jx.forward_dynamics_derivatives(q, qd, tau)
    assert all(rel(g, w) < 1e-9 for g, w in zip((X, Y, Z), want))


def test_grad_of_the_kinetic_energy_is_the_momentum(fresh_module):
    """dT/dqd = M qd (the generalized momentum) and dT/dq = the generated dTdq, by
    reverse mode: a closed form, independent of any generated derivative."""
    robot = load_robot("stanford")
    jx = fresh_module("stanford", "jax")
    q, qd, _ = (x[0] for x in states(robot, count=1, seed=8))
    p = jax.grad(jx.kinetic_energy, argnums=1)(q, qd)
    assert rel(p, jx.M(q) @ qd) < 1e-12
    assert rel(jax.grad(jx.kinetic_energy, argnums=0)(q, qd), jx.dTdq(q, qd)) < 1e-12
    assert rel(jax.grad(jx.potential_energy)(q), jx.gravity(q)) < 1e-12


def test_jit_and_vmap_equal_the_batch_call(fresh_module):
    robot = load_robot("planar3r")
    jx = fresh_module("planar3r", "jax")
    q, qd, qdd = states(robot, count=7, seed=9)
    batch = jx.forward_dynamics(q, qd, qdd)
    assert rel(jax.vmap(jx.forward_dynamics)(q, qd, qdd), batch) < 1e-14
    assert rel(jax.jit(jx.forward_dynamics)(q, qd, qdd), batch) < 1e-12
    A, B = jax.jit(jax.vmap(jx.linearize))(q, qd, qdd)
    A1, B1 = jx.linearize(q, qd, qdd)
    assert rel(A, A1) < 1e-12 and rel(B, B1) < 1e-12


def test_singular_M_gives_nan_not_an_exception(fresh_module):
    """JAX cannot raise on traced values: a singular M (all inertial parameters zero)
    gives NaN, in eager and jitted calls alike."""
    jx = fresh_module("planar3r", "jax", symbolic=True)
    zero = np.zeros(len(jx.param_names))
    q = np.array([0.1, 0.2, 0.3])
    assert np.all(np.isnan(jx.forward_dynamics(q, q, q, zero)))
    assert np.all(np.isnan(jax.jit(jx.Minv)(q, zero)))


def test_float32_warns_once_per_function(fresh_module):
    jx = fresh_module("planar3r", "jax")
    q = jnp.asarray([0.1, 0.2, 0.3], dtype=jnp.float32)
    with pytest.warns(RuntimeWarning, match=r"gravity: computing in float32.*jax_enable_x64"):
        jx.gravity(q)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert jx.gravity(q).dtype == jnp.float32


def test_missing_package_and_missing_file_are_one_line_errors(fresh_module, monkeypatch, tmp_path):
    fresh_module("planar3r", "numpy")
    folder = fresh_module.folder[("planar3r", False)]
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda n, *a: None if n == "jax" else real(n, *a))
    with pytest.raises(ModuleNotFoundError, match=r"needs jax: pip install jax$"):
        codegen.load(folder, backend="jax")
    monkeypatch.undo()
    with pytest.raises(FileNotFoundError, match="generated without the jax backend"):
        codegen.load(REPO / "generated" / "planar2r", backend="jax")


def test_importing_eomgen_imports_neither_jax_nor_casadi():
    code = ("import sys, eomgen, eomgen.derive.cli, eomgen.derive.export; "
            "assert 'jax' not in sys.modules and 'casadi' not in sys.modules, "
            "[m for m in ('jax', 'casadi') if m in sys.modules]")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)


def test_generated_text_is_deterministic(tmp_path):
    """The JAX and CasADi files, like the others, are byte-identical whatever the hash
    seed."""
    texts = []
    for seed in ("0", "12345"):
        out = tmp_path / seed
        subprocess.run([sys.executable, "-m", "eomgen", "generate", "planar3r", "--derivatives",
                        "--backend", "jax,casadi", "-o", str(out), "-q"], check=True, cwd=REPO,
                       capture_output=True, env={**os.environ, "PYTHONHASHSEED": seed})
        texts.append({p.name: p.read_bytes() for p in (out / "planar3r").iterdir()})
    assert texts[0] == texts[1]
    assert {"planar3r_jax.py", "planar3r_casadi.py", "planar3r.py"} <= set(texts[0])
    assert "planar3r.c" not in texts[0]       # jax,casadi do not imply C
    head = texts[0]["planar3r_jax.py"][:600].decode()
    assert "Generated by eomgen" in head and "from planar3r.toml" in head
