"""The eomgen command line: generate, check, list, errors and exit codes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from eomgen import codegen
from eomgen import load_robot
from eomgen.derive.cli import main
from tests.conftest import REPO, ZOO


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "eomgen", *args], cwd=cwd,
                          capture_output=True, text=True)


def test_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ZOO:
        assert name in out
    assert "puma560    6 joints  RRRRRR   standard\n    Robotics Toolbox for Python" in out
    assert "roboticstoolbox/models/DH/Panda.py" in out.replace("\n    ", " ")   # in full
    assert max(len(line) for line in out.splitlines()) <= 100


def test_one_joint_reads_one_joint(tmp_path):
    from eomgen import robot_from_dict
    from eomgen.derive.export import generate
    arm = robot_from_dict(name="pendulum", links=[dict(joint="R", a=0.5, alpha=0, d=0, mass=2.0)])
    assert arm.joints == "1 joint" and load_robot("puma560").joints == "6 joints"
    folder, _ = generate(arm, tmp_path, backend=[])
    assert "pendulum: 1 joint (R)," in (folder / "pendulum.py").read_text()[:400]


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
    from eomgen import load_robot
    from eomgen.derive.verify.check import compare
    from eomgen.derive.export import generate, load
    from eomgen.derive.model import derive_model
    model = derive_model(load_robot("planar2r"))
    good = load(generate(model.robot, tmp_path, model=model)[0])
    bad = types.SimpleNamespace(**{k: getattr(good, k) for k in good.__all__})
    bad.M = lambda q: good.M(q) + 1e-6
    rows = {(r.quantity, r.reference): r for r in compare(model, bad, states=2, use_pinocchio=False)}
    assert not rows[("M", "CRBA (numpy)")].ok and not rows[("M", "symbolic, evaluated")].ok
    assert rows[("fk", "numeric frames")].ok
    import eomgen.derive.verify.check
    monkeypatch.setattr(eomgen.derive.verify.check, "compare", lambda *a, **k: list(rows.values()))
    assert main(["check", "planar2r", "-q"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_show_ops_matches_the_manifest(capsys):
    """`eomgen show --ops` prints the counts that generation writes into the manifest."""
    import json
    assert main(["show", "planar3r", "--ops", "-q"]) == 0
    out = capsys.readouterr().out
    ops = json.loads((REPO / "generated" / "planar3r" / "manifest.json").read_text())["operations"]
    table = out.split("\n\n")[0]
    rows = {line.split()[0]: line.split()[1:] for line in table.splitlines()[2:]}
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
    assert titles[0].startswith("1) angular velocity of link 1") and titles[-1].startswith("15) equations of motion")
    assert any(t.startswith("6) Lagrangian L = T − V") for t in titles)
    r = run("show", "planar2r", "--steps", "--method", "noc", "-q")
    assert r.returncode == 0, r.stderr
    assert "system mass dyad 𝕄" in r.stdout and "Coriolis matrix C = Tᵀ (𝕄 Ṫ + 𝕎 𝕄 T)" in r.stdout
    r = run("show", "planar2r", "--term", "C", "--method", "noc", "-q")
    assert r.returncode == 0 and "by the natural orthogonal complement" in r.stdout
    r = run("show", "planar2r", "--term", "C", "-q")
    assert r.returncode == 0 and "from the Christoffel symbols of M" in r.stdout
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
    """A singular M is a row of the table (both backends agree), not an internal error:
    the module and the reference agree that M is singular, every other row passes, so
    check succeeds."""
    from eomgen.derive.verify.check import SINGULAR_REFERENCE
    from eomgen.derive.cli import EXIT_INTERNAL, EXIT_OK
    from tests.test_check import SINGULAR
    table = tmp_path / f"{name}.toml"
    table.write_text(SINGULAR[name])
    r = run("check", str(table), "--states", "3", "-q")
    assert r.returncode != EXIT_INTERNAL and "internal error" not in r.stderr, r.stderr
    assert r.returncode == EXIT_OK, r.stdout + r.stderr
    assert "FAIL" not in r.stdout and f"{name} (numpy): " in r.stdout
    assert all(line.endswith(" 0 failed") for line in r.stdout.splitlines()
               if line.startswith(f"{name} (")), r.stdout
    rows = [line for line in r.stdout.splitlines() if SINGULAR_REFERENCE in line]
    assert rows and all(f"{SINGULAR_REFERENCE} at 3 of 3 states" in line and line.endswith(" ok")
                        for line in rows), r.stdout


# -- report and plot: one output file, all or nothing ---------------------------------

ONE_JOINT = 'name = "one"\n[[links]]\njoint = "R"\na = 0.5\nalpha = 0\nd = 0\nmass = 2.0\n'


def _file_command(kind, tmp_path):
    """The command line of a fast `report` (a one-joint table) or `plot`, without -o."""
    pytest.importorskip("matplotlib")
    if kind == "report":
        table = tmp_path / "one.toml"
        table.write_text(ONE_JOINT)
        return ["report", str(table), "--states", "1", "--no-pinocchio", "-q"]
    return ["plot", "planar3r", "--pose", "1", "1", "0"]


def _listing(*folders):
    """{folder: sorted (name, kind)}: a link replaced by a file of its name shows."""
    def kind(p):
        return "link" if p.is_symlink() else "folder" if p.is_dir() else "file"
    return {str(f): sorted((p.name, kind(p)) for p in f.iterdir()) for f in folders}


def _bad_target(how, work):
    """(the -o value, relative to `work`, the folders it involves, the reason given)."""
    if how == "dot":
        return ".", [work], "is a folder"
    if how == "folder":
        (work / "out").mkdir()
        (work / "out" / "keep.txt").write_text("keep")
        return "out", [work, work / "out"], "is a folder"
    if how == "missing-folder":
        return "missing/x", [work], "the folder missing does not exist"
    (work / "link").symlink_to("nowhere")
    return "link", [work], "a symbolic link to something that does not exist"


@pytest.mark.parametrize("kind", ["report", "plot"])
@pytest.mark.parametrize("how", ["dot", "folder", "missing-folder", "dangling-symlink"])
def test_report_plot_refuse_a_bad_output_path(tmp_path, kind, how):
    """`-o .`, a folder, a file in a missing folder, a dangling link: exit 2, one line that
    names the path as given, nothing written or left anywhere."""
    args = _file_command(kind, tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    given, folders, reason = _bad_target(how, work)
    before = _listing(tmp_path, *folders)
    r = run(*args, "-o", given, cwd=work)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"eomgen: error: {given}: {reason}"), r.stderr
    assert "Traceback" not in r.stderr and ".tmp" not in r.stderr and r.stdout == ""
    assert _listing(tmp_path, *folders) == before
    assert not (work / "missing").exists() and not (work / "nowhere").exists()


@pytest.mark.parametrize("kind", ["report", "plot"])
@pytest.mark.parametrize("how", ["dot", "folder", "missing-folder", "dangling-symlink"])
def test_report_plot_check_the_output_before_the_work(tmp_path, monkeypatch, capsys, kind, how):
    """A bad output path is refused before the derivation (report) or the drawing (plot)."""
    import eomgen.derive.model
    args = _file_command(kind, tmp_path)
    given, _, reason = _bad_target(how, tmp_path)

    def never(*a, **k):
        raise AssertionError("the work started before the output path was checked")
    monkeypatch.setattr(eomgen.derive.model, "derive_model", never)
    import matplotlib.pyplot
    monkeypatch.setattr(matplotlib.pyplot, "subplots", never)
    monkeypatch.chdir(tmp_path)
    assert main([*args, "-o", given]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"eomgen: error: {given}: {reason}") and err.count("\n") == 1, err


@pytest.mark.parametrize("kind", ["report", "plot"])
@pytest.mark.parametrize("fails", ["replace", "fsync"])
def test_report_plot_full_disk_leaves_no_temporary(tmp_path, monkeypatch, capsys, kind, fails):
    """The disk fills up while the file is written: exit 2 with the path as given and the
    system's reason, no temporary left, and the previous file untouched."""
    import errno
    import os
    args = _file_command(kind, tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    (work / "x.out").write_bytes(b"previous")
    real = getattr(os, fails)

    def full(*a, **k):
        if fails == "fsync" or os.path.basename(a[1]) == "x.out":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(*a, **k)
    monkeypatch.chdir(work)
    monkeypatch.setattr(os, fails, full)
    code = main([*args, "-o", "x.out"])
    monkeypatch.setattr(os, fails, real)
    err = capsys.readouterr().err
    assert code == 2, err
    # (the report may first say that it compiles the C backend)
    assert err.endswith("eomgen: error: x.out: No space left on device\n") and err.count("error") == 1
    assert sorted(os.listdir(work)) == ["x.out"]
    assert (work / "x.out").read_bytes() == b"previous"


@pytest.mark.parametrize("kind", ["report", "plot"])
def test_report_plot_write_the_file(tmp_path, kind):
    """A normal run writes the file (the mode a plain open gives), replacing a previous
    one, prints its path and leaves nothing else."""
    import os
    args = _file_command(kind, tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    name = "page.html" if kind == "report" else "ik.png"
    (work / name).write_bytes(b"previous")
    os.chmod(work / name, 0o600)
    r = run(*args, "-o", name, cwd=work)
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"{name}\n"
    assert sorted(os.listdir(work)) == [name]
    data = (work / name).read_bytes()
    if kind == "report":
        assert data.startswith(b"<!DOCTYPE html>") and b"</html>" in data
    else:
        assert data.startswith(b"\x89PNG\r\n\x1a\n")
    umask = os.umask(0o022)
    os.umask(umask)
    assert (work / name).stat().st_mode & 0o777 == 0o666 & ~umask


def test_write_file_removes_the_temporary_a_killed_writer_left(tmp_path):
    """A temporary whose process is gone is removed by the next write of that file; one of
    a live process, and other files, are kept."""
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True)
    dead = int(proc.stdout)
    (tmp_path / f".x.png.tmp-{dead}-abc").write_bytes(b"half")
    (tmp_path / f".x.png.tmp-{1}-abc").write_bytes(b"init's")
    (tmp_path / ".y.png.tmp-1-abc").write_bytes(b"other")
    assert codegen.write_file(tmp_path / "x.png", b"png") == tmp_path / "x.png"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".x.png.tmp-1-abc",
                                                          ".y.png.tmp-1-abc", "x.png"]
    assert (tmp_path / "x.png").read_bytes() == b"png"


def test_generate_check_and_show_derivatives(tmp_path):
    """--derivatives adds the five functions to generate, their rows to check, and the
    symbolic matrices to show --term."""
    r = run("generate", "planar2r", "--derivatives", "-o", str(tmp_path), "-q")
    assert r.returncode == 0, r.stderr
    gen = codegen.load(tmp_path / "planar2r", backend="numpy")
    for name in ("inverse_dynamics_derivatives", "forward_dynamics_derivatives", "Minv",
                 "gravity_derivatives", "linearize"):
        assert name in gen.__all__
    header = (tmp_path / "planar2r" / "planar2r.py").read_text()
    assert "inverse_dynamics_derivatives" in header.split('"""')[1]       # ops in the header
    r = run("check", "planar2r", "--derivatives", "--states", "3", "-q")
    assert r.returncode == 0 and "0 failed" in r.stdout, r.stdout + r.stderr
    assert "forward_dynamics_derivatives" in r.stdout and "finite differences, dqdd/dq" in r.stdout
    import importlib.util
    if importlib.util.find_spec("pinocchio") is not None:
        assert "Pinocchio, dqdd/dq" in r.stdout
    r = run("show", "planar2r", "--term", "dg_dq", "-q")
    assert r.returncode == 0 and "dg_dq of planar2r" in r.stdout and "sin" in r.stdout
    r = run("show", "planar2r", "--derivatives", "-q")
    assert "linearize" in r.stdout and "LDL^T" in r.stdout


def test_the_first_c_build_says_so_once_and_q_silences_it(tmp_path):
    import os
    env = {**os.environ, "EOMGEN_CACHE": str(tmp_path / "cache")}
    env.pop("EOMGEN_QUIET", None)
    args = [sys.executable, "-m", "eomgen", "check", "planar2r", "--states", "1", "--backend", "c"]
    first = subprocess.run(args, capture_output=True, text=True, env=env, cwd=REPO)
    again = subprocess.run(args, capture_output=True, text=True, env=env, cwd=REPO)
    quiet = subprocess.run(args + ["-q"], capture_output=True, text=True, cwd=REPO,
                           env={**env, "EOMGEN_CACHE": str(tmp_path / "other")})
    assert first.returncode == again.returncode == quiet.returncode == 0, first.stderr
    assert first.stderr.count("eomgen: compiling the C backend of planar2r (once; cached in") == 1
    assert "compiling" not in again.stderr and "compiling" not in quiet.stderr


def test_report_says_what_it_does_and_when_pinocchio_is_not_used(tmp_path):
    """Progress on stderr while the page is made; the page says Pinocchio was not used
    when it does not import (a shadowing package that fails to import stands in)."""
    import os
    pytest.importorskip("matplotlib")
    fake = tmp_path / "site"
    (fake / "pinocchio").mkdir(parents=True)
    (fake / "pinocchio" / "__init__.py").write_text("raise ImportError('no pinocchio here')\n")
    env = {**os.environ, "PYTHONPATH": f"{fake}{os.pathsep}{REPO}"}
    out = tmp_path / "p.html"
    r = subprocess.run([sys.executable, "-m", "eomgen", "report", "planar2r", "-o", str(out),
                        "--states", "1"], capture_output=True, text=True, env=env, cwd=REPO)
    assert r.returncode == 0, r.stderr
    for stage in ("drawing the arm", "simplifying the symbolic terms",
                  "checking against the independent references", "timing the generated functions"):
        assert stage in r.stderr, stage
    assert "Pinocchio not used: it is not installed (pip install pin)." in out.read_text()
