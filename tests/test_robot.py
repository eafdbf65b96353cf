"""Table parsing and validation: formats, defaults, conventions and one-line errors."""

from __future__ import annotations

import json

import pytest
import sympy as sp

from eomgen import TableError, load_robot
from eomgen.derive.tables.robot import parse_table, zoo_names

GOOD = b"""
name = "arm"
[[links]]
joint = "revolute"
a = 1.0
alpha = 0.0
d = 0.0
mass = 2.0
"""


def table(text: str, suffix=".toml"):
    return parse_table(text.encode(), "t" + suffix, suffix=suffix)


def test_zoo_loads_and_is_documented():
    assert zoo_names() == ["panda", "planar2r", "planar3r", "puma560", "stanford", "ur5"]
    for name in zoo_names():
        r = load_robot(name)
        assert r.source, f"{name} has no source"
    assert load_robot("stanford").joint_types == "RRPRRR"
    assert load_robot("panda").convention == "modified"


def test_defaults_and_json_equivalence(tmp_path):
    r = parse_table(GOOD, "t.toml", suffix=".toml")
    assert r.gravity == (0, 0, sp.Float(-9.81))
    link = r.links[0]
    assert (link.theta, link.gear_ratio, link.coulomb, link.limits) == (0, 1, (0, 0), None)
    data = {"name": "arm", "links": [{"joint": "R", "a": 1.0, "alpha": 0.0, "d": 0.0, "mass": 2.0}]}
    path = tmp_path / "arm.json"
    path.write_text(json.dumps(data))
    j = load_robot(path)
    assert j.links == r.links and j.file == "arm.json"


def test_pasted_float_pi_over_2_is_exact():
    r = table(GOOD.decode().replace("alpha = 0.0", "alpha = 1.5707963267948966"))
    assert r.links[0].alpha == sp.pi / 2


def test_coulomb_single_number_means_symmetric():
    r = table(GOOD.decode() + "coulomb = 0.5\n")
    assert r.links[0].coulomb == (sp.Float(0.5), sp.Float(-0.5))


@pytest.mark.parametrize("edit, message", [
    (("mass = 2.0", "mass = -1.0"), "t.toml: link 1, field 'mass': expected a mass >= 0 kg, got -1.0"),
    (("mass = 2.0", "mas = 2.0"), "t.toml: link 1, field 'mas': unknown field (did you mean 'mass'?)"),
    (('joint = "revolute"', 'joint = "spherical"'), "field 'joint': expected 'revolute' or 'prismatic'"),
    (("a = 1.0\n", ""), "t.toml: link 1, field 'a': missing"),
    (('name = "arm"', 'name = "Arm-1"'), "t.toml: field 'name': expected a C identifier"),
    (('name = "arm"', 'name = "../x"'), "t.toml: field 'name': expected a C identifier"),
    (('name = "arm"', 'name = "while"'), "'while' is reserved"),
    (("d = 0.0", "d = nan"), "field 'd': expected a finite number, got nan"),
    (("d = 0.0", "d = inf"), "field 'd': expected a finite number, got inf"),
    (("d = 0.0", 'd = "q1"'), "symbol name 'q1' is reserved"),
    (("d = 0.0", 'd = "__import__"'), "symbol name '__import__' is reserved"),
    (("d = 0.0", 'd = "1/0"'), "field 'd': division by zero in expression '1/0'"),
    (("d = 0.0", "d = true"), "field 'd': expected a number or an expression string, got bool"),
    (("mass = 2.0", "mass = 2.0\ncom = [1, 2]"), "field 'com': expected a list of 3 numbers, got 2 entries"),
    (("mass = 2.0", "mass = 2.0\nlimits = [1, -1]"), "field 'limits': expected [lower, upper] with lower < upper"),
    (('name = "arm"', 'name = "arm"\nconvention = "craig"'), "field 'convention': expected 'standard' or 'modified'"),
    (('name = "arm"', 'name = "arm"\ncolour = 1'), "field 'colour': unknown field"),
    (("a = 1.0", "a = "), "t.toml: invalid TOML"),
])
def test_errors_are_one_line_with_location(edit, message):
    with pytest.raises(TableError) as err:
        table(GOOD.decode().replace(*edit))
    text = str(err.value)
    assert message in text and "\n" not in text


def test_empty_links_and_unknown_source(tmp_path):
    with pytest.raises(TableError, match="field 'links': empty"):
        table('name = "arm"\nlinks = []\n')
    with pytest.raises(TableError, match="no such table file or zoo robot 'nonexistent'"):
        load_robot("nonexistent")
    bad = tmp_path / "x.yaml"
    bad.write_text("name: x")
    with pytest.raises(TableError, match="expected .toml or .json"):
        load_robot(bad)
    j = tmp_path / "x.json"
    j.write_text('{"name": "x",\n "links": [}')
    with pytest.raises(TableError, match=r"invalid JSON: .*\(line 2"):
        load_robot(j)
