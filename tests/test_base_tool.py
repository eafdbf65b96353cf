"""Base, tool and payload: the world pose of the arm, the tool frame at its end, a rigid
payload on the last link; checked against Pinocchio (which places the base, adds the
tool frame and appends the payload as a second body itself) and the numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

from eomgen import TableError, compile_model, derive_model, robot_from_dict
from eomgen.derive.tables.robot import parse_table
from tests.conftest import REPO, rel

TABLE = (REPO / "tests" / "data" / "base_tool_payload.toml").read_bytes()


def _robot(convention="standard", **replace):
    text = TABLE.replace(b'convention = "standard"', f'convention = "{convention}"'.encode())
    for old, new in replace.items():
        text = text.replace(old.encode(), new.encode())
    return parse_table(text, "btp.toml", suffix=".toml")


@pytest.mark.pinocchio
@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_every_check_row_passes_with_pinocchio(convention):
    pytest.importorskip("pinocchio")
    from eomgen.derive.verify.check import compare
    model = derive_model(_robot(convention), derivatives=True)
    rows = compare(model, compile_model(model, "numpy"), states=4, seed=3)
    assert any(r.reference.startswith("Pinocchio") for r in rows)
    assert all(r.ok for r in rows), [(r.quantity, r.reference, r.error) for r in rows if not r.ok]


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def test_fk_and_jacobian_are_the_bare_arms_moved():
    """fk = B fk_0 T and J = diag(R_B, R_B) J_0(tool point), from the same arm without
    base, tool and payload; and M is the bare arm's plus the payload's (which moves only
    with the last link)."""
    with_all = compile_model(derive_model(_robot()), "numpy")
    bare = compile_model(derive_model(_robot(**{
        "base = {": "# base = {", "tool = {": "# tool = {", "payload = {": "# payload = {"})),
        "numpy")
    B = np.eye(4)
    B[:3, :3], B[:3, 3] = _rpy(0.3, -0.2, 0.7), [0.1, -0.2, 0.5]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = _rpy(np.pi / 2, 0.1, -0.4), [0.02, 0.01, 0.15]
    rng = np.random.default_rng(4)
    for q in rng.uniform(-1, 1, size=(4, 3)):
        assert rel(with_all.fk(q), B @ bare.fk(q) @ T) < 1e-12
        F = bare.fk(q)
        lever = F[:3, :3] @ T[:3, 3]                     # frame {n} origin -> tool origin
        J0 = bare.jacobian(q)
        Jt = np.vstack([J0[:3], J0[3:] + np.cross(J0[:3].T, lever).T])
        R = B[:3, :3]
        assert rel(with_all.jacobian(q), np.vstack([R @ Jt[:3], R @ Jt[3:]])) < 1e-12
    assert with_all.M(np.zeros(3))[0, 0] > bare.M(np.zeros(3))[0, 0]


@pytest.mark.parametrize("edit, message", [
    ({"base = { xyz": "base = { xzy"}, "field 'base.xzy': unknown field"),
    ({'xyz = [0.1, -0.2, 0.5]': 'xyz = ["h", -0.2, 0.5]'}, "field 'base.xyz': expected numbers"),
    ({"rpy = [0.3, -0.2, 0.7]": "rpy = [0.3, -0.2]"}, "field 'base.rpy': expected a list of 3"),
    ({"payload = { mass = 1.2": "payload = { mass = -1.2"}, "field 'payload.mass': expected a mass >= 0"),
    ({"inertia = [0.004, 0.005, 0.003, 0.0002, 0.0, 0.0001]": "inertia = [-1, 0.005, 0.003]"},
     "field 'payload.inertia': expected a positive semidefinite"),
    ({"payload = {": "payload = 3 #"}, "field 'payload': expected a table"),
])
def test_table_errors(edit, message):
    with pytest.raises(TableError, match=message):
        _robot(**edit)


def test_a_payload_needs_a_numeric_last_link():
    robot = robot_from_dict(name="x", payload={"mass": 1.0},
                            links=[{"joint": "R", "a": 1, "alpha": 0, "d": 0, "mass": "m1"}])
    with pytest.raises(TableError, match="link 1, field 'payload': a payload needs a numeric"):
        derive_model(robot)
