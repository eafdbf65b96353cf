"""Hostile and awkward input (README, "Security"): nothing in a table or its file name
becomes code, no input costs more than seconds and bounded memory, and every user or
environment error is one line with exit status 2.

Each payload goes through every text field that reaches output (`source`,
`description`, a link's `name`) and into the table's file name; the generated module
must import, the C must compile under -std=c99 -Werror, and no payload may run (a
marker file is never created).
"""

from __future__ import annotations

import ast
import errno
import math
import os
import shutil
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from eomgen import codegen
from eomgen.codegen import text
from eomgen.derive import cli
from eomgen.derive.errors import TableError
from eomgen.derive.export import generate
from eomgen.derive.tables.load import load_robot
from eomgen.derive.tables.robot import MAX_TABLE_BYTES, parse_table

CC = shutil.which("gcc") or shutil.which("clang")
CXX = shutil.which("g++") or shutil.which("clang++")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]


def payloads(marker: Path) -> list[str]:
    """Texts that would run code, end a comment or a string, or hide characters, if
    they were pasted into generated files unescaped."""
    touch = f"__import__('os').system('touch {marker}')"
    return [
        f'"""+str({touch})+"""',                               # ends a Python docstring
        f"'''+str({touch})+'''",
        f'\\"""+str({touch})+\\"""',                           # an escaped quote first
        f'x\\\n"""\n{touch}\n"""',                             # newline + backslash
        f"*/ __attribute__((constructor)) static void pwn(void) {{ system(\"touch {marker}\"); }} /*",
        "C:\\Users\\lab\\dh.xlsx",                              # a Windows path: \U escapes
        "ends with a backslash \\",
        "trigraph ??/\n*/ int pwn;",                            # ??/ is a backslash in C99
        "nul \x00 and escape \x1b[31m and bell \x07",
        "bidi \u202e}; int pwn; /*\u202c and line separator \u2028 paragraph \u2029",
        "form feed \x0c vertical tab \x0b \x85 next line",
        "{{ jinja }} {% if x %} {# comment #} $HOME `id` %s %n",
        "/* nested /* comment */",
        "\\N{BULLET} \\x41 \\u0041 \\",
    ]


def table(payload: str) -> str:
    """A one-joint arm with `payload` in every free-text field (TOML basic strings)."""
    quoted = '"' + "".join(c if c not in '"\\' and c.isprintable() else f"\\u{ord(c):04x}"
                           for c in payload) + '"'
    return f"""
name = "hostile"
source = {quoted}
description = {quoted}

[[links]]
joint = "revolute"
name = {quoted}
a = 0.5
alpha = "pi/4"
d = 0.1
theta = "pi/3"
mass = 2.0
"""


def file_names() -> list[str]:
    return ['a"""b.toml', "star*.toml", "back\\slash.toml", "new\nline.toml", "q??=.toml",
            "bidi\u202e.toml"]


@pytest.mark.parametrize("index", range(14))
def test_payload_in_every_text_field_is_harmless(tmp_path, index):
    marker = tmp_path / "PWNED"
    payload = payloads(marker)[index]
    name = file_names()[index % len(file_names())]
    path = tmp_path / name
    path.write_text(table(payload), encoding="utf-8")
    robot = load_robot(path)
    assert robot.source == payload            # kept as data, unchanged
    folder, _ = generate(robot, tmp_path / "out")
    source = (folder / "hostile.py").read_text(encoding="utf-8")
    tree = ast.parse(source)                  # a SyntaxError would fail here
    doc = ast.get_docstring(tree, clean=False)
    shown = "".join(text.clean("Data: " + payload).split())     # wrapping moves spaces only
    assert shown[:60] in "".join(doc.split()), "source not shown"
    module = codegen.load(folder, backend="numpy")
    assert module.M([0.3]).shape == (1, 1)
    for f in ("hostile.py", "__init__.py", "hostile.h", "hostile.c", "manifest.json"):
        assert "\x00" not in (folder / f).read_text(encoding="utf-8")
    assert not marker.exists()


@pytest.mark.cc
@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("index", [0, 4, 7, 9, 12])
def test_payload_c_compiles_strictly_and_runs_nothing(tmp_path, index):
    marker = tmp_path / "PWNED"
    path = tmp_path / file_names()[index % len(file_names())]
    path.write_text(table(payloads(marker)[index]), encoding="utf-8")
    folder, _ = generate(load_robot(path), tmp_path / "out")
    for src in ("hostile.c", "hostile.h"):
        subprocess.run([CC, *STRICT, "-Wcomment", "-Wtrigraphs", "-c", "-x", "c",
                        str(folder / src), "-o", str(tmp_path / "x.o")], check=True)
    headers = (folder / "hostile.h").read_text() + (folder / "hostile.c").read_text()
    assert "constructor" not in headers.split("*/")[-1], "payload escaped its comment"
    if index in (0, 4):       # the extension runs module init code: load it for real
        module = codegen.load(folder, backend="c", cache=tmp_path / "cache")
        assert module.backend == "c" and module.M([0.1]).shape == (1, 1)
    assert not marker.exists()


@given(st.text())
@settings(max_examples=300, derandomize=True, deadline=None)
def test_escapes_keep_text_inside_its_literal(s):
    doc = text.python_doc(s)
    assert ast.literal_eval('"""' + doc + '"""') == text.visible(s)
    comment = text.c_comment(s)
    assert "*/" not in comment and "/*" not in comment and "??" not in comment
    assert "\\" not in comment and "\n" not in comment
    literal = text.c_string(s)
    assert literal.isascii() and "??" not in literal
    assert ast.literal_eval("b" + literal.replace("\\?", "?")) == s.encode("utf-8")
    assert ast.literal_eval(text.python_string(s)) == s
    line = text.clean(s)
    assert line.isprintable() and "\n" not in line


def test_c_string_is_a_c_literal_of_the_utf8_bytes():
    assert text.c_string('a"b\\c??/d\né') == '"a\\"b\\\\c\\?\\?/d\\012\\303\\251"'


def test_long_free_text_is_capped_and_wraps_fast():
    start = time.perf_counter()
    lines = text.paragraph("x" * 5_000_000)
    assert time.perf_counter() - start < 2
    assert sum(map(len, lines)) <= text.MAX_TEXT


# -- expression bombs and special files: refused within 2 s and 200 MB ---------------

BOMBS = ["sin(1e300*sin(1e300*sin(1e300*sin(1e300*sin(1e300*sin(1e300*sin(1e300*sin(1e300*"
         "x))))))))**17", "(pi**16)**16", "(2**(1/16))**16**16", "1e400", "1e308*10", "-1e400", "1e99999999", "1e-99999999", "1e-320",
         "((((2**16)**16)**16)**16)", "(((x+1)**16)**16)**16", "(x+1)*(x+1)*(x+1)*(x+1)*(x+1)"
         "*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)*(x+1)",
         "2**16**16", "10**16*10**16*10**16*10**16*10**16*10**16*10**16*10**16*10**16*10**16"
         "*10**16*10**16*10**16*10**16*10**16*10**16*10**16*10**16*10**16*10**16",
         "sqrt(1e300*1e300)", "(1e-200)*(1e-200)", "1e300*x*1e300", "0.1**16**16",
         "(-8)**(1/3)", "(2**(1/7))**16*2**1000"]


def arm(field: str, value: str) -> bytes:
    return (f'name = "arm"\n[[links]]\njoint = "R"\na = 1.0\nalpha = 0.0\nd = 0.0\n'
            f'mass = 1.0\n{field} = {value}\n').encode()


def bounded(fn):
    """fn() must raise TableError within 2 s and 200 MB of allocations."""
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(TableError) as err:
            fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert time.perf_counter() - start < 2
    assert peak < 200e6
    assert "\n" not in str(err.value)
    return str(err.value)


@pytest.mark.parametrize("bomb", BOMBS)
def test_expression_bombs_are_refused_quickly(bomb):
    message = bounded(lambda: parse_table(arm("theta", f'"{bomb}"'), "t.toml", suffix=".toml"))
    assert message.startswith("t.toml: link 1, field 'theta': ")


@pytest.mark.parametrize("field, value, expected", [
    ("viscous", "1e-310", "magnitude from 1e-30 to 1e+30"),   # a subnormal literal
    ("viscous", "1e-400", "underflows to 0"),                  # TOML reads it as 0.0
    ("viscous", "1e31", "magnitude from 1e-30 to 1e+30"),
    ("viscous", '"1e20*1e20"', "magnitude from 1e-30 to 1e+30"),
    ("viscous", '"1e-40*x"', "magnitude from 1e-30 to 1e+30"),
    ("viscous", "1" + "0" * 400, "integer of magnitude at most 1e12"),  # no float holds it
    ("limits", '["-1e400", 1]', "beyond float64's range"),
    ("com", '[1e400, 0, 0]', "finite"),                       # TOML's own inf
    ("com", "[" + "9" * 5000 + ", 0, 0]", "invalid TOML"),    # past Python's 4300 digits
])
def test_numbers_outside_float64_are_refused(field, value, expected):
    assert expected in bounded(lambda: parse_table(arm(field, value), "t.toml", suffix=".toml"))


def test_constants_are_folded_in_float64_not_evaluated_by_sympy():
    # each level of sin(1e300 * ...) once doubled the precision SymPy needed (minutes)
    deep = "sin(1e300*" * 8 + "1" + ")" * 8
    start = time.perf_counter()
    robot = parse_table(arm("theta", f'"{deep}"'), "t.toml", suffix=".toml")
    assert time.perf_counter() - start < 1
    value = 1.0
    for _ in range(8):
        value = math.sin(1e300 * value)
    assert float(robot.links[0].theta) == value
    exact = parse_table(arm("theta", '"-3*pi/4"'), "t.toml", suffix=".toml")
    assert exact.links[0].theta == -3 * sp.pi / 4           # a rational multiple of pi: exact
    roots = parse_table(arm("theta", '"cos(pi/4) + sin(pi/3)"'), "t.toml", suffix=".toml")
    assert roots.links[0].theta == sp.Float((2 ** 0.5 + 3 ** 0.5) / 2)   # others: float64
    with_symbol = parse_table(arm("theta", '"L*cos(pi/4)"'), "t.toml", suffix=".toml")
    assert with_symbol.links[0].theta == sp.Symbol("L", real=True) * sp.sqrt(2) / 2


def test_numbers_whose_expansion_explodes():
    """A power of a sum of roots is one float64; a power of a sum of symbols that would
    expand into more than MAX_EXPANDED_TERMS terms is refused, before SymPy expands it;
    the budget counts an expression's expansion."""
    def length(text):
        return arm("viscous", "0.5").replace(b"a = 1.0", f'a = "{text}"'.encode())
    roots = "(sqrt(2)+sqrt(3)+sqrt(5)+sqrt(7)+sqrt(11)+sqrt(13))**16/1e18"
    robot = parse_table(length(roots).replace(b"mass = 1.0", f'mass = "{roots}"'.encode()),
                        "t.toml", suffix=".toml")
    want = sum(k ** 0.5 for k in (2, 3, 5, 7, 11, 13)) ** 16 / 1e18
    assert robot.links[0].a.is_Float and abs(float(robot.links[0].a) / want - 1) < 1e-13
    for bomb in ("(w+x+y+z)**16", "1/(a+b+c+d+e+f+g+h)**16", "(a+b+c+d+e+f+g+h)**15.5",
                 "((w+x+y+z)**-8+v)**-8", "(((((((((x+y)**16+x)**16+x)**16+x)**16+x)**16+x)**16"
                 "+x)**16+x)**16+x)**16"):
        assert "expands into more than 64 terms" in bounded(
            lambda: parse_table(length(bomb), "t.toml", suffix=".toml"))
    assert "more than 24 operations together" in bounded(     # 3 ops written, 33 expanded
        lambda: parse_table(length("(w+x+y)**3"), "t.toml", suffix=".toml"))
    parse_table(length("(w+x)**2"), "t.toml", suffix=".toml")          # 3 terms: fine


def test_symbolic_expressions_have_a_budget():
    sums = "+".join(f"p{k}" for k in range(10))                 # 9 operations each
    table = arm("viscous", f'"{sums}"').replace(b"mass = 1.0", f'mass = "{sums}"'.encode())
    parse_table(table, "t.toml", suffix=".toml")                # 18 operations: fine
    table = table.replace(b"a = 1.0", f'a = "{sums.replace("p", "r")}"'.encode())
    assert "more than 24 operations together" in bounded(
        lambda: parse_table(table, "t.toml", suffix=".toml"))


def test_deep_nesting_is_refused():
    for raw, suffix in ((b"a = " + b"[" * 100_000 + b"]" * 100_000, ".toml"),
                        (b'{"a": ' + b"[" * 100_000 + b"]" * 100_000 + b"}", ".json")):
        assert "nested" in bounded(lambda: parse_table(raw, "t" + suffix, suffix=suffix))


def test_brackets_in_strings_and_comments_do_not_count_as_nesting():
    text = 'source = "' + "[" * 100 + '" # ' + "{" * 100 + "\n"
    good = arm("viscous", "0.5").replace(b'name = "arm"\n', b'name = "arm"\n' + text.encode())
    assert parse_table(good, "t.toml", suffix=".toml").source == "[" * 100
    raw = b'{"source": "' + b"[" * 100 + b'", "name": "a", "links": []}'
    assert "empty" in bounded(lambda: parse_table(raw, "t.json", suffix=".json"))


def test_duplicate_json_key_and_byte_order_mark():
    raw = b'{"name": "a", "name": "b", "links": []}'
    assert "given twice" in bounded(lambda: parse_table(raw, "t.json", suffix=".json"))
    good = arm("viscous", "0.5")
    assert parse_table(b"\xef\xbb\xbf" + good, "t.toml", suffix=".toml").name == "arm"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_special_files_are_refused(tmp_path):
    fifo = tmp_path / "t.toml"
    os.mkfifo(fifo)
    assert "FIFO" in bounded(lambda: load_robot(fifo))          # and does not block
    assert "regular" in bounded(lambda: load_robot("/dev/zero"))
    (tmp_path / "d.toml").mkdir()
    assert "folder" in bounded(lambda: load_robot(tmp_path / "d.toml"))
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(MAX_TABLE_BYTES + 1)                        # sparse: costs no disk
    assert f"at most {MAX_TABLE_BYTES} bytes" in bounded(lambda: load_robot(big))
    link = tmp_path / "zero.toml"
    link.symlink_to("/dev/zero")
    assert "regular" in bounded(lambda: load_robot(link))
    ok = tmp_path / "ok.toml"
    ok.write_bytes(arm("viscous", "0.5"))
    (tmp_path / "via-link.toml").symlink_to(ok)                # a symlink to a file is fine
    assert load_robot(tmp_path / "via-link.toml").name == "arm"


def test_zoo_name_is_not_shadowed_by_the_working_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "puma560").mkdir()
    (tmp_path / "planar2r").write_text("not a table")
    assert load_robot("puma560").n == 6 and load_robot("planar2r").n == 2
    assert "found a folder" in bounded(lambda: load_robot("./puma560"))


@pytest.mark.parametrize("name", ["M_PI", "M_E", "M_SQRT2", "HUGE_VAL", "FP_NAN", "asm",
                                  "typeof", "INFINITY", "isnan", "pow", "exp", "restrict"])
def test_names_that_c_reserves_are_refused(name):
    message = bounded(lambda: parse_table(arm("viscous", f'"{name}"'), "t.toml", suffix=".toml"))
    assert f"symbol name {name!r} is reserved" in message


# -- C99 and C++ -----------------------------------------------------------------------

EXACT = b"""
name = "exact"
[[links]]
joint = "R"
a = "L1"
alpha = "pi/4"
d = 0.0
theta = "th0 + pi/3"
mass = "m1"
com = ["-L1/2", 0, 0]
[[links]]
joint = "P"
a = 0.0
alpha = "-pi/2"
d = "sqrt(2)/3"
mass = 1.5
inertia = [0.1, 0.2, 0.25, 0, 0, 0]
"""


@pytest.mark.cc
@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_c_with_exact_angles_and_symbols_is_strict_c99(tmp_path):
    robot = parse_table(EXACT, "exact.toml", suffix=".toml")
    folder, _ = generate(robot, tmp_path)
    source = (folder / "exact.c").read_text()
    assert "M_PI" not in source and "M_SQRT" not in source
    subprocess.run([CC, *STRICT, "-c", str(folder / "exact.c"), "-o", str(tmp_path / "e.o")],
                   check=True)


@pytest.mark.cc
@pytest.mark.skipif(CC is None or CXX is None, reason="no C and C++ compilers")
def test_header_links_from_cpp(tmp_path):
    robot = parse_table(EXACT, "exact.toml", suffix=".toml")
    folder, _ = generate(robot, tmp_path)
    (tmp_path / "main.cpp").write_text(
        '#include "exact.h"\n#include <cstdio>\nint main() {\n'
        "    double q[2] = {0.3, 0.2}, p[EXACT_N + 1] = {0.7, 0.1, 2.0}, out[4];\n"
        "    exact_M(q, p, out);\n    std::printf(\"%.17g\\n\", out[0]);\n}\n")
    subprocess.run([CC, *STRICT, "-c", str(folder / "exact.c"), "-o", str(tmp_path / "e.o")],
                   check=True)
    subprocess.run([CXX, "-Wall", "-Werror", f"-I{folder}", str(tmp_path / "main.cpp"),
                    str(tmp_path / "e.o"), "-o", str(tmp_path / "main"), "-lm"], check=True)
    out = subprocess.run([str(tmp_path / "main")], capture_output=True, text=True, check=True)
    module = codegen.load(folder, backend="numpy")
    want = module.M([0.3, 0.2], [0.7, 0.1, 2.0])[0, 0]
    assert abs(float(out.stdout) - want) <= 1e-12 * abs(want)


# -- exit codes ------------------------------------------------------------------------

def run_cli(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    return subprocess.run([sys.executable, "-m", "eomgen", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120)


@pytest.mark.parametrize("case", ["file", "dangling", "nested", "digits", "seed", "nan",
                                  "limits", "states", "pose"])
def test_user_and_environment_errors_exit_2(tmp_path, case):
    (tmp_path / "file").write_text("")
    (tmp_path / "dangling").symlink_to(tmp_path / "missing")
    (tmp_path / "nested.toml").write_bytes(b"a = " + b"[" * 100_000 + b"]" * 100_000)
    (tmp_path / "digits.toml").write_bytes(arm("viscous", "9" * 5000))
    (tmp_path / "limits.toml").write_bytes(arm("limits", '["-1e400", 1]'))
    args = {
        "file": ["generate", "planar2r", "-q", "-o", "file"],
        "dangling": ["generate", "planar2r", "-q", "-o", "dangling"],
        "nested": ["generate", "nested.toml"],
        "digits": ["generate", "digits.toml"],
        "seed": ["check", "planar2r", "--seed", "-1"],
        "nan": ["analyze", "planar2r", "--q", "nan", "0"],
        "limits": ["check", "limits.toml"],
        "states": ["check", "planar2r", "--states", "100000000"],
        "pose": ["plot", "planar3r", "--pose", "inf", "0", "0"],
    }[case]
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("eomgen: error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr


def test_full_disk_leaves_nothing_half_written(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert cli.main(["generate", "planar2r", "-o", str(out), "-q", "--backend", "numpy"]) == 0
    before = {p.name: p.read_bytes() for p in (out / "planar2r").iterdir()}
    real = Path.write_text

    def full(self, *args, **kwargs):
        if self.name.endswith(".py"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real(self, *args, **kwargs)
    monkeypatch.setattr(Path, "write_text", full)
    assert cli.main(["generate", "planar2r", "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and err.count("\n") == 1
    assert sorted(p.name for p in out.iterdir()) == ["planar2r"]        # no temporaries
    assert {p.name: p.read_bytes() for p in (out / "planar2r").iterdir()} == before


def test_payload_in_the_html_report_stays_text(tmp_path):
    pytest.importorskip("matplotlib")
    from eomgen.derive.model import derive_model
    from eomgen.derive.present.report import write
    marker = tmp_path / "PWNED"
    payload = '<script>alert(1)</script><img src=x onerror="alert(2)"> \u202e "quoted"'
    path = tmp_path / "<b>x.toml"
    path.write_text(table(payload), encoding="utf-8")
    robot = load_robot(path)
    page = write(derive_model(robot), tmp_path / "r.html", states=1,
                 use_pinocchio=False).read_text(encoding="utf-8")
    assert "<script" not in page and "<img src=x" not in page and "<b>x" not in page
    assert "&lt;script&gt;" in page and "\u202e" not in page
    assert not marker.exists()


@pytest.mark.cc
@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_large_integer_valued_numbers_keep_their_value_in_c(tmp_path):
    # 3e9 is an exact integer beyond C's int, 1e20 one beyond float64's exact integers:
    # as C integer literals they changed type or did not fit (C once gave 7.4e18 for 9.5e19)
    raw = (b'name = "big"\n[[links]]\njoint = "R"\na = 1e20\nalpha = 0.0\nd = 3e9\n'
           b'mass = 1e7\n')
    folder, _ = generate(parse_table(raw, "big.toml", suffix=".toml"), tmp_path)
    subprocess.run([CC, *STRICT, "-c", str(folder / "big.c"), "-o", str(tmp_path / "b.o")],
                   check=True)
    c = codegen.load(folder, backend="c", cache=tmp_path / "cache")
    py = codegen.load(folder, backend="numpy")
    q = [0.3]
    assert abs(c.fk(q)[0, 3] - 1e20 * math.cos(0.3)) <= 1e-15 * 1e20
    assert (c.fk(q) == py.fk(q)).all() and (c.M(q) == py.M(q)).all()
    assert c.fk(q)[2, 3] == 3e9


def test_second_review_findings_stay_fixed(tmp_path):
    """Keys with newlines and terminal escapes, and huge ones, in one short line; symbol
    names that the C defines itself (<float.h>, the module's helpers and prefix); robot
    names of modules; --q beyond 1e6; a symbolic link as the output folder."""
    for key, shown in (('"a\\nb"', "'a\\nb'"), ('"\\u001b[2J\\u0007"', "'\\x1b[2J\\x07'")):
        message = str(bounded(lambda: parse_table(arm(key, "1"), "t.toml", suffix=".toml")))
        assert message.isprintable() and shown in message, message
    huge = str(bounded(lambda: parse_table(arm('"' + "k" * 100_000 + '"', "1"), "t.toml",
                                           suffix=".toml")))
    assert len(huge) < 1000 and "characters in all)" in huge and "unknown field" in huge
    for symbol in ("DBL_MAX", "FLT_EVAL_METHOD", "EOMGEN_ROUND", "eomgen_sin"):
        assert "is reserved" in str(bounded(lambda: parse_table(
            arm("viscous", f'"{symbol}"'), "t.toml", suffix=".toml")))
    for symbol in ("arm_M", "ARM_N"):
        assert "has the prefix of the generated C's names for robot 'arm'" in str(bounded(
            lambda: parse_table(arm("viscous", f'"{symbol}"'), "t.toml", suffix=".toml")))
    for name in ("typing", "json", "scipy"):
        assert "is the name of a Python module" in str(bounded(lambda: parse_table(
            arm("viscous", "0.5").replace(b'name = "arm"', f'name = "{name}"'.encode()),
            "t.toml", suffix=".toml")))
    run = subprocess.run([sys.executable, "-m", "eomgen", "analyze", "stanford", "--q", "0", "0",
                          "1e308", "0", "0", "0"], capture_output=True, text=True)
    assert run.returncode == 2 and "--q: expected numbers of magnitude at most 1e+06" in run.stderr
    for argv, shown in ((["show", "planar2r", "--x\n\x1b[31mRED"], "--x\\n\\x1b[31mRED"),
                        (["analyze", "planar2r", "--q", "\u09ea", "1_0"], "got '\u09ea'"),
                        (["analyze", "planar2r", "--q", "0", "0", "--qd", "1_0", "2"],
                         "invalid number value: '1_0'")):
        run = subprocess.run([sys.executable, "-m", "eomgen", *argv], capture_output=True,
                             text=True)
        error = run.stderr.splitlines()[-1]
        assert run.returncode == 2 and shown in error and error.isprintable(), run.stderr
        assert "\x1b" not in run.stderr
    real, out = tmp_path / "real", tmp_path / "out"
    generate(load_robot("planar2r"), real, backend="numpy")
    out.mkdir()
    (out / "planar2r").symlink_to(real / "planar2r")
    for _ in range(2):
        generate(load_robot("planar2r"), out, backend="numpy")
    assert sorted(p.name for p in out.iterdir()) == ["planar2r"]      # nothing left behind
    assert not (out / "planar2r").is_symlink() and (real / "planar2r" / "manifest.json").is_file()
