"""Malformed tables: each input and the exact one-line error it gets (file, link, field,
what was expected). The table text is built from a valid one-link table by one edit."""

from __future__ import annotations

import time
import warnings

import pytest

from eomgen import TableError
from eomgen.derive.errors import TableWarning
from eomgen.derive.tables.robot import MAX_JOINTS, parse_table

GOOD = '''name = "arm"
[[links]]
joint = "revolute"
a = 1.0
alpha = 0.0
d = 0.0
mass = 2.0
'''


def sub(a, b):
    return GOOD.replace(a, b)


CASES = [
    ("toml", sub('a = 1.0', 'a = '),
     't.toml: invalid TOML: Invalid value (at line 4, column 5)'),
    ("toml", sub('name = "arm"', 'name = "arm'),
     "t.toml: invalid TOML: Illegal character '\\n' (at line 1, column 12)"),
    ("toml", sub('[[links]]', '[[links]'),
     "t.toml: invalid TOML: Expected ']]' at the end of an array declaration (at line 2, column 8)"),
    ("toml", GOOD + 'a = 2.0\n',
     't.toml: invalid TOML: Cannot overwrite a value (at line 8, column 8)'),
    ("json", '{"name": "arm", "links": [}',
     't.json: invalid JSON: Expecting value (line 1, column 27)'),
    ("json", '{"name": "arm",\n "links": [\n  {"joint": "R",}\n ]\n}',
     't.json: invalid JSON: Expecting property name enclosed in double quotes (line 3, column 17)'),
    ("json", '[1, 2]',
     't.json: expected a JSON object at the top level'),
    ("toml", sub('name = "arm"\n', ''),
     "t.toml: field 'name': missing; expected a robot name like 'puma560'"),
    ("toml", 'name = "arm"\n',
     "t.toml: field 'links': missing; expected a list of [[links]] tables"),
    ("toml", 'name = "arm"\nlinks = []\n',
     "t.toml: field 'links': empty; expected at least one link"),
    ("toml", 'name = "arm"\nlinks = 3\n',
     "t.toml: field 'links': expected a list of tables ([[links]] in TOML)"),
    ("toml", sub('joint = "revolute"\n', ''),
     "t.toml: link 1, field 'joint': missing"),
    ("toml", sub('a = 1.0\n', ''),
     "t.toml: link 1, field 'a': missing"),
    ("toml", sub('alpha = 0.0\n', ''),
     "t.toml: link 1, field 'alpha': missing"),
    ("toml", sub('d = 0.0\n', ''),
     "t.toml: link 1, field 'd': missing"),
    ("toml", sub('mass = 2.0', 'mas = 2.0'),
     "t.toml: link 1, field 'mas': unknown field (did you mean 'mass'?); expected one of: joint, a, alpha, d, theta, mass, com, inertia, motor_inertia, gear_ratio, viscous, coulomb, limits, name (or the Robotics Toolbox's m, r, I, Jm, G, B, Tc, qlim, offset)"),
    ("toml", sub('name = "arm"', 'name = "arm"\nconvension = "standard"'),
     "t.toml: field 'convension': unknown field (did you mean 'convention'?); expected one of: name, convention, gravity, source, description, configurations, base, tool, payload, links"),
    ("toml", sub('name = "arm"', 'name = "arm"\ncolour = 1'),
     "t.toml: field 'colour': unknown field; expected one of: name, convention, gravity, source, description, configurations, base, tool, payload, links"),
    ("toml", sub('joint = "revolute"', 'joint = "spherical"'),
     "t.toml: link 1, field 'joint': expected 'revolute' or 'prismatic' (or 'R' / 'P'), got 'spherical'"),
    ("toml", sub('joint = "revolute"', 'joint = 1'),
     "t.toml: link 1, field 'joint': expected 'revolute' or 'prismatic' (or 'R' / 'P'), got 1"),
    ("toml", sub('name = "arm"', 'name = "arm"\nconvention = "craig"'),
     "t.toml: field 'convention': expected 'standard' or 'modified', got 'craig'"),
    ("toml", sub('name = "arm"', 'name = 7'),
     "t.toml: field 'name': expected a C identifier in lower case ([a-z_][a-z0-9_]*, at most 64 characters), got 7"),
    ("toml", sub('name = "arm"', 'name = "Arm-1"'),
     "t.toml: field 'name': expected a C identifier in lower case ([a-z_][a-z0-9_]*, at most 64 characters), got 'Arm-1'"),
    ("toml", sub('name = "arm"', 'name = "../x"'),
     "t.toml: field 'name': expected a C identifier in lower case ([a-z_][a-z0-9_]*, at most 64 characters), got '../x'"),
    ("toml", sub('name = "arm"', 'name = "a/b"'),
     "t.toml: field 'name': expected a C identifier in lower case ([a-z_][a-z0-9_]*, at most 64 characters), got 'a/b'"),
    ("toml", sub('name = "arm"', 'name = "while"'),
     "t.toml: field 'name': 'while' is reserved (a name the generated code uses); choose another robot name"),
    ("toml", sub('name = "arm"', 'name = "int"'),
     "t.toml: field 'name': 'int' is reserved (a name the generated code uses); choose another robot name"),
    ("toml", sub('name = "arm"', 'name = "eomgen"'),
     "t.toml: field 'name': 'eomgen' is reserved (a name the generated code uses); choose another robot name"),
    ("toml", sub('name = "arm"', 'name = "eomgen_rows"'),
     "t.toml: field 'name': 'eomgen_rows' is reserved (a name the generated code uses); choose another robot name"),
    ("toml", sub('name = "arm"', 'name = "1arm"'),
     "t.toml: field 'name': expected a C identifier in lower case ([a-z_][a-z0-9_]*, at most 64 characters), got '1arm'"),
    ("toml", sub('name = "arm"', 'name = ""'),
     "t.toml: field 'name': expected a C identifier in lower case ([a-z_][a-z0-9_]*, at most 64 characters), got ''"),
    ("toml", sub('d = 0.0', 'd = nan'),
     "t.toml: link 1, field 'd': expected a finite number, got nan"),
    ("toml", sub('d = 0.0', 'd = inf'),
     "t.toml: link 1, field 'd': expected a finite number, got inf"),
    ("toml", sub('d = 0.0', 'd = -inf'),
     "t.toml: link 1, field 'd': expected a finite number, got -inf"),
    ("toml", sub('d = 0.0', 'd = true'),
     "t.toml: link 1, field 'd': expected a number or an expression string, got bool True"),
    ("toml", sub('d = 0.0', 'd = [1.0]'),
     "t.toml: link 1, field 'd': expected a number or an expression string, got list [1.0]"),
    ("toml", sub('mass = 2.0', 'mass = -1.0'),
     "t.toml: link 1, field 'mass': expected a mass >= 0 kg, got -1.0"),
    ("toml", sub('mass = 2.0', 'mass = "abc def"'),
     "t.toml: link 1, field 'mass': unexpected 'def' in expression 'abc def'"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\ncom = [1, 2]'),
     "t.toml: link 1, field 'com': expected a list of 3 numbers, got 2 entries"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\ncom = "0"'),
     "t.toml: link 1, field 'com': expected a list of 3 numbers, got str"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\ninertia = [1, 1, 1, 1]'),
     "t.toml: link 1, field 'inertia': expected [Ixx, Iyy, Izz, Ixy, Iyz, Ixz], the diagonal "
     "[Ixx, Iyy, Izz] or a 3x3 tensor, got 4 entries"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\ninertia = [1, -1, 1, 0, 0, 0]'),
     "t.toml: link 1, field 'inertia': expected a moment Iyy >= 0, got -1.0"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\ninertia = [1, 1, 1, 2, 0, 0]'),
     "t.toml: link 1, field 'inertia': expected a positive semidefinite inertia tensor; its principal moments are -1, 1, 3"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\nlimits = [1, -1]'),
     "t.toml: link 1, field 'limits': expected [lower, upper] with lower < upper, got [1.0, -1.0]"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\nlimits = [1]'),
     "t.toml: link 1, field 'limits': expected a list of 2 numbers, got 1 entry"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\ncoulomb = [1, 2, 3]'),
     "t.toml: link 1, field 'coulomb': expected a list of 2 numbers, got 3 entries"),
    ("toml", sub('mass = 2.0', 'mass = 2.0\ngear_ratio = "nan"'),
     "t.toml: link 1, field 'gear_ratio': symbol name 'nan' is reserved (joint variables, sin/cos atoms and code names)"),
    ("toml", sub('name = "arm"', 'name = "arm"\ngravity = [0, 0]'),
     "t.toml: field 'gravity': expected a list of 3 numbers, got 2 entries"),
    ("toml", sub('d = 0.0', 'd = "q1"'),
     "t.toml: link 1, field 'd': symbol name 'q1' is reserved (joint variables, sin/cos atoms and code names)"),
    ("toml", sub('d = 0.0', 'd = "__import__(\'os\')"'),
     't.toml: link 1, field \'d\': unexpected character "\'" in expression "__import__(\'os\')"'),
    ("toml", sub('d = 0.0', 'd = "x.__class__"'),
     "t.toml: link 1, field 'd': unexpected character '.' in expression 'x.__class__'"),
    ("toml", sub('d = 0.0', 'd = "lambda: 1"'),
     "t.toml: link 1, field 'd': unexpected character ':' in expression 'lambda: 1'"),
    ("toml", sub('d = 0.0', 'd = "9**9**9"'),
     "t.toml: link 1, field 'd': an exponent must be a number of magnitude at most 16 in expression '9**9**9'"),
    ("toml", sub('d = 0.0', 'd = "' + '(' * 40 + '1' + ')' * 40 + '"'),
     "t.toml: link 1, field 'd': nesting deeper than 16 in expression '((((((((((((((((((((((((((((((((((((((((1))))))))))))))))))))))))))))))))))))))))'"),
    ("toml", sub('d = 0.0', 'd = "1/0"'),
     "t.toml: link 1, field 'd': division by zero in expression '1/0'"),
    ("toml", sub('d = 0.0', 'd = "exp(1)"'),
     "t.toml: link 1, field 'd': unknown function 'exp' (the functions are sqrt, sin, cos) in expression 'exp(1)'"),
    ("toml", sub('d = 0.0', 'd = "' + '1+' * 150 + '1"'),
     "t.toml: link 1, field 'd': expression longer than 200 characters"),
    ("toml", sub('d = 0.0', 'd = "a b"'),
     "t.toml: link 1, field 'd': unexpected 'b' in expression 'a b'"),
    ("toml", sub('d = 0.0', 'd = "_secret"'),
     "t.toml: link 1, field 'd': symbol name '_secret' is reserved (joint variables, sin/cos atoms and code names)"),
    ("toml", sub('d = 0.0', 'd = "x_"'),
     "t.toml: link 1, field 'd': symbol name 'x_' is reserved (joint variables, sin/cos atoms and code names)"),
    ("toml", sub('d = 0.0', 'd = "double"'),
     "t.toml: link 1, field 'd': symbol name 'double' is reserved (joint variables, sin/cos atoms and code names)"),
    ("toml", sub('joint = "revolute"', 'joint = "prismatic"\ntheta = 0.0') + 'limits = [-1, 1]\nd = 0.5\n',
     't.toml: invalid TOML: Cannot overwrite a value (at line 10, column 8)'),
]


@pytest.mark.parametrize("kind, text, message", CASES)
def test_malformed_table(kind, text, message):
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(TableError) as err:
            parse_table(text.encode(), "t." + kind, suffix="." + kind)
    assert str(err.value) == message
    assert time.perf_counter() - start < 1.0          # refused fast (injection attempts too)


def test_there_are_at_least_forty():
    assert len(CASES) >= 40


def test_too_many_joints_is_refused_with_an_estimate():
    links = "".join('[[links]]\njoint = "R"\na = 1.0\nalpha = 0.0\nd = 0.0\n' for _ in range(MAX_JOINTS + 1))
    with pytest.raises(TableError, match=rf"field 'links': {MAX_JOINTS + 1} links; at most {MAX_JOINTS} "
                       r"are supported \(deriving 33 joints would take about \d+ min here and "
                       r"generate about [\d.]+ million operations, whose C build would take "
                       r"about \d+ min more\)"):
        parse_table(('name = "big"\n' + links).encode(), "big.toml", suffix=".toml")


def test_triangle_inequality_is_a_warning():
    """As in the Robotics Toolbox's own Stanford arm (link 5): kept, with a warning."""
    text = sub("mass = 2.0", "mass = 2.0\ninertia = [0.0, 0.0004, 0.003, 0, 0, 0]")
    with pytest.warns(TableWarning, match=r"t.toml: link 1, field 'inertia': principal moments "
                      r"0 \+ 0.0004 < 0.003 violate the triangle inequality"):
        robot = parse_table(text.encode(), "t.toml", suffix=".toml")
    assert float(robot.links[0].inertia[2]) == 0.003
