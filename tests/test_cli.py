"""The eomgen command line: generate, check, list, errors and exit codes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import codegen
from derive.cli import main
from tests.conftest import REPO, ZOO


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "derive", *args], cwd=cwd,
                          capture_output=True, text=True)


def test_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ZOO:
        assert name in out


def test_generate_import_and_compare(tmp_path, capsys):
    """The tutorial: write a table, generate, import, compare with a hand formula."""
    table = tmp_path / "pendulum.toml"
    table.write_text('name = "pendulum"\ngravity = [0, -9.81, 0]\n'
                     '[[links]]\njoint = "R"\na = 0.5\nalpha = 0\nd = 0\nmass = 2.0\n')
    assert main(["generate", str(table), "-o", str(tmp_path / "out"), "-q"]) == 0
    pend = codegen.load(tmp_path / "out" / "pendulum")
    q = np.array([0.3])
    # point mass 2 kg at 0.5 m: M = m l^2, gravity torque = m g l cos q
    assert np.isclose(pend.M(q)[0, 0], 2.0 * 0.25, rtol=1e-15)
    assert np.isclose(pend.gravity(q)[0], 2.0 * 9.81 * 0.5 * np.cos(0.3), rtol=1e-15)


def test_massless_last_joint_forward_dynamics_raises(tmp_path):
    table = tmp_path / "bad.toml"
    table.write_text('name = "bad"\n[[links]]\njoint = "R"\na = 1\nalpha = 0\nd = 0\nmass = 1\n'
                     '[[links]]\njoint = "R"\na = 0\nalpha = 0\nd = 0\n')
    assert main(["generate", str(table), "-o", str(tmp_path), "-q"]) == 0
    gen = codegen.load(tmp_path / "bad")
    with pytest.raises(np.linalg.LinAlgError):
        gen.forward_dynamics([0.1, 0.2], [0, 0], [1, 1])


@pytest.mark.parametrize("name", ["planar2r", "planar3r"])
def test_check_passes(name):
    r = run("check", name, "--states", "4", "-q")
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{name} (numpy): " in r.stdout and " 0 failed" in r.stdout
    assert f"{name} (c): " in r.stdout or "C backend not checked" in r.stderr
    assert " failed" in r.stdout and not any(
        line.endswith("failed") and not line.endswith(" 0 failed") for line in r.stdout.splitlines())


@pytest.mark.slow
@pytest.mark.parametrize("name", ["puma560", "stanford", "ur5", "panda"])
def test_check_passes_for_the_zoo(name):
    assert main(["check", name, "--states", "3", "-q"]) == 0


def test_check_symbolic_table_with_params(capsys):
    table = REPO / "tests" / "data" / "planar2r_symbolic.toml"
    assert main(["check", str(table), "--states", "3", "-q", "--param", "g=9.81"]) == 0
    assert "params: g=9.81" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["generate", "nonexistent"], "no such table file or zoo robot 'nonexistent'"),
    (["check", "planar2r", "--states", "0"], "--states: expected a number from 1 to 10000"),
    (["check", "planar2r", "--param", "x=1"], "the table has no symbol of that name"),
])
def test_bad_input_exit_2_without_traceback(args, message):
    r = run(*args)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_bad_table_error_names_file_link_field(tmp_path):
    table = tmp_path / "t.toml"
    table.write_text('name = "t"\n[[links]]\njoint = "R"\na = 1\nalpha = 0\nd = 0\nmass = -3\n')
    r = run("generate", str(table), "-o", str(tmp_path))
    assert r.returncode == 2
    assert f"{table}: link 1, field 'mass': expected a mass >= 0 kg, got -3.0" in r.stderr
    assert not (tmp_path / "t").exists()
    r = run("--debug", "generate", str(table), "-o", str(tmp_path))
    assert "Traceback" in r.stderr


def test_refuses_to_replace_a_folder_it_did_not_generate(tmp_path):
    (tmp_path / "planar2r").mkdir()
    (tmp_path / "planar2r" / "mine.txt").write_text("keep me")
    r = run("generate", "planar2r", "-o", str(tmp_path), "-q")
    assert r.returncode == 2 and "--force" in r.stderr
    assert (tmp_path / "planar2r" / "mine.txt").read_text() == "keep me"
    assert run("generate", "planar2r", "-o", str(tmp_path), "-q", "--force").returncode == 0
    assert (tmp_path / "planar2r" / "manifest.json").is_file()
    # regenerating over its own output is fine and leaves no temporaries behind
    assert run("generate", "planar2r", "-o", str(tmp_path), "-q").returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar2r"]


def test_import_generated_from_repo_root():
    r = subprocess.run([sys.executable, "-c", "import generated.puma560 as p; print(p.n, p.M([0]*6).shape)"],
                       cwd=REPO, capture_output=True, text=True)
    assert r.stdout.strip() == "6 (6, 6)", r.stderr


def test_check_detects_a_wrong_module(tmp_path, monkeypatch, capsys):
    """The comparison can fail: a module whose M is off by 1e-6 fails, and check exits 1."""
    import types
    from derive import load_robot
    from derive.check import compare
    from derive.export import generate, load
    from derive.lagrange import euler_lagrange
    model = euler_lagrange(load_robot("planar2r"))
    good = load(generate(model.robot, tmp_path, model=model)[0])
    bad = types.SimpleNamespace(**{k: getattr(good, k) for k in good.__all__})
    bad.M = lambda q: good.M(q) + 1e-6
    rows = {(r.quantity, r.reference): r for r in compare(model, bad, states=2, use_pinocchio=False)}
    assert not rows[("M", "CRBA (numpy)")].ok and not rows[("M", "symbolic, evaluated")].ok
    assert rows[("fk", "numeric frames")].ok
    import derive.check
    monkeypatch.setattr(derive.check, "compare", lambda *a, **k: list(rows.values()))
    assert main(["check", "planar2r", "-q"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_show_ops_matches_the_manifest(capsys):
    """`eomgen show --ops` prints the counts that generation writes into the manifest."""
    import json
    assert main(["show", "planar3r", "--ops", "-q"]) == 0
    out = capsys.readouterr().out
    ops = json.loads((REPO / "generated" / "planar3r" / "manifest.json").read_text())["operations"]
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines()[2:]}
    assert set(rows) == set(ops)
    for name, counts in ops.items():
        assert rows[name] == [str(counts[k]) for k in ("adds", "muls", "divs", "functions", "total")]


def test_generate_symbolic_inertia(tmp_path):
    r = run("generate", "planar2r", "--symbolic-inertia", "-o", str(tmp_path), "-q")
    assert r.returncode == 0, r.stderr
    gen = codegen.load(tmp_path / "planar2r", backend="numpy")
    assert gen.param_names[:3] == ("m1", "mx1", "my1") and len(gen.param_names) == 20
    r = run("check", "planar2r", "--symbolic-inertia", "--states", "3", "-q", "--backend", "numpy")
    assert r.returncode == 0 and "0 failed" in r.stdout, r.stdout + r.stderr


def test_show_terms_and_steps():
    r = run("show", "planar2r", "--term", "M", "--latex", "-q")
    assert r.returncode == 0 and r.stdout.startswith("M of planar2r:") and r"\cos{\left(q_{2} \right)}" in r.stdout
    r = run("show", "planar2r", "--steps", "-q")
    assert r.returncode == 0
    titles = [line for line in r.stdout.splitlines() if line.endswith(":") and ")" in line]
    assert titles[0].startswith("1) angular velocity of link 1") and titles[-1].startswith("11) equations of motion")
    r = run("show", "puma560", "--term", "M", "-q")
    assert r.returncode == 2 and "at most 3 joints, this one has 6 (use --ops)" in r.stderr
    assert "Traceback" not in r.stderr


def test_check_readme_pendulum_passes(tmp_path):
    """The README tutorial's one-joint pendulum: Mdot and dT/dq are exactly zero against
    finite-difference noise, and Pinocchio's one-column Jacobian has shape (6,)."""
    from tests.test_check import PENDULUM
    table = tmp_path / "pendulum.toml"
    table.write_text(PENDULUM)
    r = run("check", str(table), "--states", "6", "-q")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "pendulum (numpy): " in r.stdout and "FAIL" not in r.stdout


@pytest.mark.parametrize("name", ["massless_tip", "point_wrist"])
def test_check_singular_mass_matrix_is_a_row(tmp_path, name):
    """A singular M is a row of the table (both backends agree), not an internal error."""
    from derive.check import SINGULAR_REFERENCE
    from derive.cli import EXIT_CHECK_FAILED, EXIT_OK
    from tests.test_check import SINGULAR
    table = tmp_path / f"{name}.toml"
    table.write_text(SINGULAR[name])
    r = run("check", str(table), "--states", "3", "-q")
    assert r.returncode in (EXIT_OK, EXIT_CHECK_FAILED), r.stdout + r.stderr
    assert "internal error" not in r.stderr
    rows = [line for line in r.stdout.splitlines() if SINGULAR_REFERENCE in line]
    assert rows and all(f"{SINGULAR_REFERENCE} at 3 of 3 states" in line and line.endswith(" ok")
                        for line in rows), r.stdout
