"""The Python API for notebooks, without the CLI (README, "Python API"): a robot from a
dict or keywords, derive_model, terms as SymPy matrices, compile_model."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import eomgen
from eomgen import TableError, compile_model, derive_model, load_robot, robot_from_dict

PENDULUM = dict(name="pendulum", gravity=[0.0, -9.81, 0.0],
                links=[dict(joint="revolute", a=0.5, alpha=0.0, d=0.0, mass=2.0)])


def test_a_dict_and_keywords_give_the_table_a_file_gives(tmp_path):
    path = tmp_path / "pendulum.toml"
    path.write_text('name = "pendulum"\ngravity = [0.0, -9.81, 0.0]\n[[links]]\n'
                    'joint = "revolute"\na = 0.5\nalpha = 0.0\nd = 0.0\nmass = 2.0\n')
    from_file = load_robot(path)
    for robot in (robot_from_dict(PENDULUM), robot_from_dict(**PENDULUM),
                  robot_from_dict({"name": "other"}, **{k: v for k, v in PENDULUM.items()
                                                        if k != "name"}, name="pendulum")):
        assert (robot.links, robot.gravity, robot.name) == (from_file.links, from_file.gravity,
                                                            from_file.name)
        assert robot.file == "<dict>"


def test_a_bad_dict_is_a_located_table_error():
    bad = dict(PENDULUM, links=[dict(PENDULUM["links"][0], mass=-1.0)])
    with pytest.raises(TableError, match=r"^<dict>: link 1, field 'mass': expected a mass"):
        robot_from_dict(bad)
    with pytest.raises(TableError, match="^<dict>: not a table"):
        robot_from_dict(dict(PENDULUM, source=object()))


def test_terms_are_sympy_matrices_with_the_closed_form():
    model = derive_model(robot_from_dict(PENDULUM))
    c1 = sp.Symbol("c1", real=True)
    assert sp.simplify(model.M[0, 0] - 0.5) == 0                  # m l^2
    assert sp.simplify(model.dVdq[0, 0] - 9.81 * c1) == 0         # m g l cos q
    assert isinstance(model.tau, sp.MatrixBase) and model.tau.shape == (1, 1)


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_compile_model_returns_the_functions_and_leaves_no_folder(backend, tmp_path, monkeypatch):
    # a temporary folder of this test's own: other workers compile at the same time
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    before = set(Path(tempfile.gettempdir()).glob("eomgen-compile-*"))
    assert Path(tempfile.gettempdir()) == tmp_path
    pend = compile_model(derive_model(robot_from_dict(PENDULUM)), backend=backend)
    q = np.array([0.3])
    assert np.allclose(pend.M(q), [[0.5]], rtol=1e-15, atol=0)
    assert np.allclose(pend.gravity(q), [9.81 * np.cos(0.3)], rtol=1e-15, atol=0)
    assert set(Path(tempfile.gettempdir()).glob("eomgen-compile-*")) == before


def test_compile_model_into_a_folder_matches_the_committed_module(tmp_path, zoo_module):
    robot = load_robot("planar2r")
    mod = compile_model(derive_model(robot), backend="numpy", outdir=tmp_path)
    assert (tmp_path / "planar2r" / "manifest.json").is_file()
    q, qd, qdd = np.array([0.3, -0.7]), np.array([0.2, 0.5]), np.array([1.0, -2.0])
    ref = zoo_module("planar2r")
    assert np.array_equal(mod.inverse_dynamics(q, qd, qdd), ref.inverse_dynamics(q, qd, qdd))


def test_the_package_exports_what_a_user_needs():
    for name in ("load_robot", "robot_from_dict", "derive_model", "compile_model", "Model",
                 "Robot", "TableError"):
        assert getattr(eomgen, name).__doc__, name


def test_robot_from_dict_takes_numpy_numbers_and_refuses_other_things():
    links = [dict(PENDULUM["links"][0], a=np.float64(0.5), mass=np.int64(2))]
    robot = robot_from_dict(dict(PENDULUM, links=links, gravity=np.array([0.0, -9.81, 0.0])))
    assert robot.links == robot_from_dict(PENDULUM).links
    with pytest.raises(TableError, match="^<dict>: expected a dict of table fields, got str"):
        robot_from_dict("puma560")


def test_compile_model_refuses_an_unknown_backend_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="unknown backend 'fortran'"):
        compile_model(derive_model(robot_from_dict(PENDULUM)), backend="fortran", outdir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_the_readme_jacobian_example():
    """README's first Jacobian: rows [omega; v] of the 0.5 m pendulum's tip, by hand
    [0, 0, 1, -0.5 sin q, 0.5 cos q, 0], and the one-line swap to [v; omega]."""
    pend = compile_model(derive_model(robot_from_dict(PENDULUM)), backend="numpy")
    q = 0.3
    by_hand = np.array([0, 0, 1, -0.5 * np.sin(q), 0.5 * np.cos(q), 0])
    J = pend.jacobian([q])
    assert J.shape == (6, 1) and np.allclose(J.ravel(), by_hand, rtol=0, atol=1e-15)
    assert np.allclose(J[[3, 4, 5, 0, 1, 2]].ravel(), np.r_[by_hand[3:], by_hand[:3]])
