"""What a new user meets first: one import name, the Python API on a par with the CLI,
one clear line for every common mistake, and terms that print as formulas."""

from __future__ import annotations

import io
import subprocess
import sys
import warnings

import numpy as np
import pytest
import sympy as sp

import eomgen
from eomgen import TableError, load_robot
from eomgen.derive.cli import main
from tests.conftest import REPO

PLANAR = """<robot name="two">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tcp"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="l2"/><child link="tcp"/><origin xyz="0.5 0 0"/></joint>
</robot>
"""
for _link in ("l1", "l2"):
    PLANAR = PLANAR.replace(f'<link name="{_link}"/>', f'<link name="{_link}"><inertial><origin xyz="0.5 0 0"/>'
                            '<mass value="1"/><inertia ixx="0.01" iyy="0.08" izz="0.08" ixy="0" '
                            'ixz="0" iyz="0"/></inertial></link>')


def _error(argv, capsys) -> str:
    """The CLI's one line for argv, which must exit with status 2."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("eomgen: error: "), err
    return err


def test_the_package_is_eomgen_and_its_face_has_the_api():
    for name in ("load_robot", "derive_model", "generate", "load", "compile_model", "identify",
                 "TableError", "OutputError", "BuildError", "__version__"):
        assert hasattr(eomgen, name), name
    # the subpackages come along, as documented (a reader, not a private module)
    assert eomgen.derive.tables.urdf.load_urdf is not None and eomgen.codegen.load is eomgen.load


def test_a_fresh_process_reaches_the_documented_modules():
    code = ("import eomgen; eomgen.derive.tables.urdf.load_urdf; eomgen.codegen.ir.ModuleSpec; "
            "import sys; assert 'derive' not in sys.modules and 'codegen' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_load_robot_takes_a_urdfs_tip_base_and_lock(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(PLANAR)
    whole = load_robot(path)                        # the one leaf: tcp
    one = load_robot(path, tip="l1", lock={"j2": 0.4})     # j2 is off the chain to l1
    assert whole.n == 2 and one.n == 1
    with pytest.raises(TableError, match=r"two\.urdf: field '--tip': no link 'nowhere' below"):
        load_robot(path, tip="nowhere")
    with pytest.raises(TableError, match="tip: for a URDF only"):
        load_robot("planar2r", tip="tool0")


def test_an_unquoted_expression_hints_at_the_quotes(tmp_path, capsys):
    table = tmp_path / "arm.toml"
    table.write_text('name = "arm"\n[[links]]\njoint = "R"\na = 1\nalpha = pi/2\nd = 0\n')
    err = _error(["show", str(table)], capsys)
    assert "Invalid value (at line 5, column 9)" in err and 'alpha = "pi/2"' in err
    table.write_text('name = "arm"\n[[links]]\njoint = "R"\na = 1\nalpha = 0\nd = [1,\n')
    assert "quoted string" not in _error(["show", str(table)], capsys)   # another TOML error


def test_a_misspelt_zoo_name_gets_a_suggestion(capsys):
    assert "(did you mean 'puma560'?)" in _error(["show", "pumaa560"], capsys)
    assert "did you mean" not in _error(["show", "nothing_like_it"], capsys)


def test_a_missing_path_is_no_such_file(capsys):
    assert _error(["show", "robots/ur5.urdf"], capsys).endswith("robots/ur5.urdf: no such file\n")
    assert _error(["show", "ur5_robot.urdf"], capsys).endswith("ur5_robot.urdf: no such file\n")


def test_an_unknown_format_lists_urdf(tmp_path, capsys):
    (tmp_path / "arm.yaml").write_text("name: arm\n")
    assert ".urdf" in _error(["show", str(tmp_path / "arm.yaml")], capsys)


def test_a_urdf_without_a_moving_joint_does_not_blame_tip(tmp_path, capsys):
    path = tmp_path / "fixed.urdf"
    path.write_text('<robot name="f"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
                    '<parent link="a"/><child link="b"/></joint></robot>')
    err = _error(["show", str(path)], capsys)
    assert "--tip" not in err and "no moving joint" in err
    assert "--tip" in _error(["show", str(path), "--tip", "b"], capsys)   # now it was given


def test_help_names_every_input_and_no_readme(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    assert "URDF" in top and "puma560" in top
    for command in ("generate", "check", "show", "analyze", "plot", "report", "identify", "list"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = capsys.readouterr().out
        assert "README" not in text and "eomgen[" not in text, command


def test_generating_for_a_backend_that_is_not_installed_says_so(tmp_path, capsys, monkeypatch):
    import importlib.util
    find = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "jax" else find(name, *a))
    assert main(["generate", "planar2r", "-o", str(tmp_path), "-q", "--backend", "numpy,jax"]) == 0
    err = capsys.readouterr().err
    assert "planar2r_jax.py is written, but jax is not installed here: pip install jax" in err
    assert (tmp_path / "planar2r" / "planar2r_jax.py").is_file()
    monkeypatch.undo()
    assert main(["generate", "planar2r", "-o", str(tmp_path), "-q", "--backend", "numpy,jax"]) == 0
    assert "not installed" not in capsys.readouterr().err     # jax is installed for the tests


def test_a_progress_bar_in_a_log_is_one_line_a_drawing():
    pytest.importorskip("dask")
    from dask.diagnostics import ProgressBar
    import dask.array as da
    from eomgen.derive.cli import _Lines
    log = io.StringIO()
    with ProgressBar(out=_Lines(log), dt=0.001):
        da.ones((400, 400), chunks=50).sum().compute()
    text = log.getvalue()
    assert "\r" not in text and text.endswith("\n")
    assert all("Completed" in line for line in text.splitlines()), text
    assert "100% Completed" in text.splitlines()[-1]


def test_a_regeneration_from_another_source_says_so(tmp_path):
    eomgen.generate(load_robot("planar2r"), tmp_path, backend="numpy")
    table = tmp_path / "mine.toml"
    table.write_text('name = "planar2r"\n[[links]]\njoint = "R"\na = 1\nalpha = 0\nd = 0\nmass = 1\n')
    with pytest.warns(eomgen.derive.errors.ReplacedWarning,
                      match=r"planar2r: replaced the module generated from planar2r\.toml with "
                            r"one from mine\.toml$"):
        eomgen.generate(load_robot(str(table)), tmp_path, backend="numpy")
    with warnings.catch_warnings():
        warnings.simplefilter("error")                    # the same source again: silent
        eomgen.generate(load_robot(str(table)), tmp_path, backend="numpy")


def test_a_warning_points_at_the_users_line():
    """A table's warning is attributed to the caller's line (Python then echoes that line,
    not one of eomgen's), as numpy's and the toolbox's are."""
    table = dict(name="odd", links=[dict(joint="R", a=1, alpha=0, d=0, mass=1,
                                         inertia=[0.1, 0.1, 1.0, 0, 0, 0])])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        eomgen.robot_from_dict(table)
    assert [w.filename for w in caught] == [__file__], [(w.filename, str(w.message)) for w in caught]


def test_terms_are_written_in_the_named_atoms():
    """model.M is a formula in c2 (and prints as one), what subs, diff and lambdify see;
    the closed form of the planar 2R's M (unit rods, I = m a^2/12) is independent of the
    derivation: M11 = 5/3 + c2, M12 = 1/3 + c2/2, M22 = 1/3."""
    model = eomgen.derive_model(load_robot("planar2r"))
    c2 = sp.Symbol("c2", real=True)
    assert model.M.free_symbols == {c2}
    assert "_" not in str(model.M) and "_" not in str(model.C) and "Ic" not in sp.latex(model.tau)
    closed = sp.Matrix([[sp.Rational(5, 3) + c2, sp.Rational(1, 3) + c2 / 2],
                        [sp.Rational(1, 3) + c2 / 2, sp.Rational(1, 3)]])
    assert max(abs(float(e)) for e in (model.M - closed).subs(c2, 0.3)) < 1e-12
    assert max(abs(float(e)) for e in (model.M.diff(c2) - closed.diff(c2))) < 1e-12
    M = sp.lambdify([c2], model.M)(0.7)
    assert np.allclose(M, np.array(closed.subs(c2, 0.7), dtype=float), rtol=1e-14, atol=0)
    assert all(s.name[0] != "_" for s in model.tau.free_symbols | model.T.free_symbols)
    # the derivation's own form, in the program's intermediates, is still there
    assert any(s.name.startswith("_") for s in model.forms.M.free_symbols)
    assert model.program.write_out(model.forms.M) == model.M


@pytest.mark.slow
def test_a_large_model_is_written_out_on_use():
    """The Panda's M, tau and derivatives are written out when first read, in seconds."""
    import time
    model = eomgen.derive_model(load_robot("panda"), derivatives=True)
    start = time.perf_counter()
    M, tau, dtau = model.M, model.tau, model.dtau_dq
    assert time.perf_counter() - start < 60
    assert M.shape == (7, 7) and tau.shape == (7, 1) and dtau.shape == (7, 7)
    assert all(s.name[0] != "_" for s in M.free_symbols | tau.free_symbols)
    assert model.M is M                                 # kept, not written out again


def test_the_numpy_backend_names_the_argument_that_does_not_broadcast():
    gen = eomgen.load(REPO / "generated" / "planar2r", backend="numpy")
    with pytest.raises(ValueError, match=r"^inverse_dynamics: the batch shapes of the arguments "
                                         r"do not broadcast \(qd has 3 along batch axis 0, "
                                         r"another has 10\)$"):
        gen.inverse_dynamics(np.zeros((10, 2)), np.zeros((3, 2)), np.zeros(2))
    # and what does broadcast still does, as numpy's own rule has it
    assert gen.inverse_dynamics(np.zeros((4, 1, 2)), np.zeros((5, 2)), np.zeros(2)).shape == (4, 5, 2)
