"""The robot description: DH table files, their validation, and the immutable Robot.

A table is TOML (primary) or JSON with the same keys; the schema is docs/inputs.md's.
Every value that may be numeric may instead be a string: an expression in the safe
grammar of `eomgen.derive.tables.expr` (``"pi/2"``) or a symbol name (``"m2"``) that stays symbolic.
Units are SI throughout: m, rad, kg, kg m^2, N m s/rad, N m.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import os
import re
import stat
import sys
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from .. import symbols
from ..errors import TableError, TableWarning, location, one_line, warn
from .expr import NAME_PATTERN, parse_expression

ROBOT_NAME = re.compile(r"[a-z_][a-z0-9_]*\Z")
# A number written as text (a URDF attribute, a command-line value): ASCII digits only,
# no underscores (float() takes both: Bengali four is 4, "1_0" is 10); compile with re.ASCII.
NUMBER_PATTERN = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
# A robot's name is its output folder's, a Python package: run from the folder above it,
# it would shadow a module of that name (a robot "typing" breaks `import numpy` there).
_MODULE_NAMES = frozenset(sys.stdlib_module_names) | frozenset("""
    generated derive codegen numpy sympy mpmath jinja2 markupsafe scipy jax jaxlib casadi
    pinocchio pin eigenpy hppfcl coal roboticstoolbox spatialmath spatialgeometry dask
    distributed zarr numcodecs matplotlib hypothesis pytest setuptools pip pandas yaml
    requests tqdm toolz psutil tornado mypy IPython ipython jupyter test""".split())


def _expanded_terms(e: sp.Basic, cap: int) -> int:
    """An upper bound on the terms of sp.expand(e), or cap + 1 if it is above cap (the
    counts of nested powers grow too fast to compute): a power of a sum by the count of
    multisets, with |exponent| rounded down (expand multiplies out the integer part of a
    fractional power, and a negative power's denominator); the largest over e and every
    subexpression, since a function's argument is expanded on its own."""
    memo: dict[sp.Basic, int] = {}

    def terms(node: sp.Basic) -> int:
        if node in memo:
            return memo[node]
        out = 1
        if node.is_Add:
            out = sum(terms(a) for a in node.args)
        elif node.is_Mul:
            for a in node.args:
                out *= terms(a)
                if out > cap:
                    break
        elif node.is_Pow and node.exp.is_Number and abs(node.exp) >= 1:
            base, k = terms(node.base), int(abs(node.exp))
            out = cap + 1 if base > cap else math.comb(base + k - 1, k)
        for a in node.args:           # a function's argument, an exponent: on their own
            out = max(out, terms(a))
        memo[node] = out = min(out, cap + 1)
        return out
    return terms(e)


def reserved_name(name: str) -> str:
    """Why `name` may not be a robot's name ("" if it may): the names the generated code
    uses (eomgen.derive.symbols.is_reserved), and those of modules its package would shadow."""
    if symbols.is_reserved(name):
        return "is reserved (a name the generated code uses)"
    if name in _MODULE_NAMES:
        return "is the name of a Python module (its output package would shadow it)"
    return ""
MAX_JOINTS = 32
MAX_TABLE_BYTES = 1 << 20         # 1 MiB: a 32-joint table with comments is under 20 kB
MAX_NESTING = 64                  # brackets; a table needs 3 (links, inertia tensor rows)
MAX_TEXT = 2000                   # characters of `source`, `description`, a link's `name`
# Every number of a table is 0 or of a magnitude in this range: SI values of real arms
# lie far inside it, and the derivation's products of a few of them stay finite.
MIN_MAGNITUDE, MAX_MAGNITUDE = 1e-30, 1e30
# Operations in all of a table's expressions with symbols together: each multiplies the
# derivation's work (16 fields of 3-term sums, 32 operations, take 9 s; of 6-term sums,
# 80 operations, 70 s); a single symbol counts as none.
MAX_SYMBOLIC_OPS = 24
# ... counted on their expansion, which may have at most this many terms (estimated
# before SymPy expands anything: (w + x + y + z)**16 would have 969)
MAX_EXPANDED_TERMS = 64
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
# A float angle this close to a multiple of pi/2 is taken as exact, so that
# `alpha = 1.5707963267948966` (math.pi/2 pasted from Python) gives cos(alpha) = 0.
ANGLE_SNAP = 1e-12

_TOP_FIELDS = ("name", "convention", "gravity", "source", "description", "configurations",
               "base", "tool", "payload", "links")
_PLACEMENT_FIELDS = ("xyz", "rpy")
_PAYLOAD_FIELDS = ("mass", "com", "inertia")
_LINK_FIELDS = ("joint", "a", "alpha", "d", "theta", "mass", "com", "inertia",
                "motor_inertia", "gear_ratio", "viscous", "coulomb", "limits", "name")
# The Robotics Toolbox's names of link fields, accepted as aliases (docs/inputs.md). `offset` is the joint variable's offset: theta of a revolute joint, d of a
# prismatic one.
_ALIASES = {"m": "mass", "r": "com", "I": "inertia", "Jm": "motor_inertia", "G": "gear_ratio",
            "B": "viscous", "Tc": "coulomb", "qlim": "limits"}
MAX_CONFIGURATIONS = 32
CONFIGURATION_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_REQUIRED_LINK_FIELDS = ("joint", "a", "alpha", "d")
_JOINTS = {"revolute": "R", "r": "R", "prismatic": "P", "p": "P"}
_CONVENTIONS = ("standard", "modified")


@dataclass(frozen=True)
class Link:
    """One row of the DH table and the inertial data of the link it moves.

    Geometry: `a`, `alpha`, `d`, `theta` as in the table (the joint variable is added
    to `theta` for a revolute joint and to `d` for a prismatic one). Inertia: `mass`,
    `com` (3,) in link frame {i}, `inertia` (6,) Ixx Iyy Izz Ixy Iyz Ixz about the
    centre of mass in frame-{i} axes. Drive: `motor_inertia` Jm, `gear_ratio` G,
    `viscous` B and `coulomb` (Tc+, Tc-), all motor side. All are SymPy expressions.
    """

    joint: str                      # "R" or "P"
    a: sp.Expr
    alpha: sp.Expr
    d: sp.Expr
    theta: sp.Expr
    mass: sp.Expr
    com: tuple[sp.Expr, sp.Expr, sp.Expr]
    inertia: tuple[sp.Expr, ...]
    motor_inertia: sp.Expr
    gear_ratio: sp.Expr
    viscous: sp.Expr
    coulomb: tuple[sp.Expr, sp.Expr]
    limits: tuple[float, float] | None
    name: str | None = None
    # instead of the DH constants (URDF): ^{i-1}T_{J_i} as R (9, row-major) then p (3), the
    # motion about or along z after it, in a modified-DH chain (a, alpha, d, theta are 0)
    origin: tuple[sp.Expr, ...] | None = None

    @property
    def revolute(self) -> bool:
        return self.joint == "R"

    def origin_frame(self) -> tuple[sp.Matrix, sp.Matrix]:
        """(R 3x3, p 3x1) of `origin`; TypeError for a link of DH constants (no origin)."""
        if self.origin is None:
            raise TypeError("origin_frame: the link has DH constants, not an origin")
        return sp.Matrix(3, 3, self.origin[:9]), sp.Matrix(self.origin[9:])

    def inertia_matrix(self) -> sp.Matrix:
        """3x3 inertia tensor about the centre of mass, frame-{i} axes."""
        xx, yy, zz, xy, yz, xz = self.inertia
        return sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


@dataclass(frozen=True)
class Robot:
    """An immutable serial manipulator, as read from a DH table.

    `params` lists the table's symbol names in order of first appearance, reading
    `gravity` first, then link by link in schema order (joint, a, alpha, d, theta, mass,
    com, inertia, motor_inertia, gear_ratio, viscous, coulomb); generated functions take
    their values as the `params` array in that order.
    """

    name: str
    convention: str                 # "standard" or "modified"
    gravity: tuple[sp.Expr, sp.Expr, sp.Expr]
    links: tuple[Link, ...]
    params: tuple[str, ...]
    source: str = ""
    file: str = ""                  # the table's file name (no directories)
    digest: str = ""                # sha256 of the table file's bytes
    # named joint configurations (name, (q_1..q_n)), in table order, e.g. the toolbox's qn
    configurations: tuple[tuple[str, tuple[float, ...]], ...] = ()
    # base: frame {0} in the world, tool: the tool frame in frame {n}, each (xyz, rpy)
    # (URDF's convention: R = Rz(yaw) Ry(pitch) Rx(roll)); `gravity` above is in base-frame
    # axes, `world_gravity` as the table gives it (world axes)
    base: tuple[tuple[sp.Expr, ...], tuple[sp.Expr, ...]] = ((sp.S.Zero,) * 3, (sp.S.Zero,) * 3)
    tool: tuple[tuple[sp.Expr, ...], tuple[sp.Expr, ...]] = ((sp.S.Zero,) * 3, (sp.S.Zero,) * 3)
    world_gravity: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    # a rigid payload carried at the tool frame: (mass, com (3,) and inertia (6,) about it,
    # both in tool-frame axes), or None; the derivation adds it to the last link
    payload: tuple[sp.Expr, tuple[sp.Expr, ...], tuple[sp.Expr, ...]] | None = None

    def base_transform(self) -> sp.Matrix:
        """^W T_0: the base frame {0} in the world, 4x4."""
        return placement(*self.base)

    def tool_transform(self) -> sp.Matrix:
        """^n T_tool: the tool frame in frame {n}, 4x4."""
        return placement(*self.tool)

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def param_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(symbols.param(p) for p in self.params)

    @property
    def joint_types(self) -> str:
        return "".join(link.joint for link in self.links)

    @property
    def joints(self) -> str:
        """"1 joint", "6 joints": the count as text."""
        return f"{self.n} joint" + ("" if self.n == 1 else "s")


def rpy_matrix(roll, pitch, yaw) -> sp.Matrix:
    """Rz(yaw) Ry(pitch) Rx(roll), 3x3: URDF's `rpy` (fixed axes x, y, z in turn)."""
    cr, sr, cp, sp_, cy, sy = (sp.cos(roll), sp.sin(roll), sp.cos(pitch), sp.sin(pitch),
                               sp.cos(yaw), sp.sin(yaw))
    return sp.Matrix([[cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
                      [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
                      [-sp_, cp * sr, cp * cr]])


def placement(xyz, rpy) -> sp.Matrix:
    """The 4x4 transform of translation `xyz` and rotation `rpy` (rpy_matrix)."""
    T = sp.eye(4)
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = sp.Matrix(xyz)
    return T


def xyz_rpy(T: np.ndarray) -> dict[str, list[float]]:
    """A 4x4 transform (numbers) as the table's {xyz, rpy}, the inverse of `placement`:
    R = Rz(yaw) Ry(pitch) Rx(roll)."""
    R = T[:3, :3]
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if np.hypot(R[0, 0], R[1, 0]) < 1e-12:          # pitch = +-pi/2: roll and yaw couple
        roll, yaw = 0.0, np.arctan2(-R[0, 1], R[1, 1])
    else:
        roll, yaw = np.arctan2(R[2, 1], R[2, 2]), np.arctan2(R[1, 0], R[0, 0])
    return {"xyz": [float(x) for x in T[:3, 3]], "rpy": [float(roll), float(pitch), float(yaw)]}


def zoo_names() -> list[str]:
    """Names of the bundled robots."""
    root = resources.files(__name__.rpartition(".")[0]) / "robots"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def zoo_path(name: str) -> Path:
    """The bundled table file of zoo robot `name`."""
    return Path(str(resources.files(__name__.rpartition(".")[0]) / "robots" / f"{name}.toml"))


def robot_from_dict(data: dict[str, Any] | None = None, /, **fields: Any) -> Robot:
    """A Robot from a table given as a dict (the keys of a TOML table) or as keyword
    arguments, e.g. ``robot_from_dict(name="arm", links=[{"joint": "R", "a": 1, ...}])``.

    The table goes through the same validation as a file: it is written as JSON (its
    sha256 is the robot's digest, its file name "<dict>") and parsed as one."""
    if data is not None and not isinstance(data, dict):
        raise TableError(f"expected a dict of table fields, got {type(data).__name__}",
                         file="<dict>")
    table = {**(data or {}), **fields}
    try:
        raw = json.dumps(table, sort_keys=True, allow_nan=True, default=_plain).encode()
    except (TypeError, ValueError) as exc:
        raise TableError(f"not a table of numbers, strings, lists and dicts: {exc}",
                         file="<dict>") from None
    return parse_table(raw, "<dict>", suffix=".json")


def _plain(value: Any) -> Any:
    """numpy's scalars and arrays as the numbers and lists of a table."""
    if hasattr(value, "tolist") and type(value).__module__ == "numpy":
        return value.tolist()
    raise TypeError(f"{type(value).__name__} {value!r}")


def read_table_file(path: Path, display: str, limit: int = MAX_TABLE_BYTES) -> bytes:
    """The bytes of a regular file of at most `limit` bytes, or a TableError.

    Opened without blocking (a FIFO is not waited on) and checked with fstat on the open
    descriptor, so what is read is what was checked; devices, FIFOs, sockets and folders
    are refused, and at most MAX_TABLE_BYTES + 1 bytes are ever read."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise TableError(not_found(path, display)) from None
    except OSError as exc:
        raise TableError(f"cannot open: {exc.strerror}", file=display) from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise TableError("expected a table file, found a folder", file=display)
        if not stat.S_ISREG(info.st_mode):
            raise TableError("expected a regular table file, found a device, FIFO or socket",
                             file=display)
        if info.st_size > limit:
            raise TableError(f"{info.st_size} bytes; a table may have at most "
                             f"{limit} bytes", file=display)
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, limit + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise TableError(f"cannot read: {exc.strerror}", file=display) from None
    finally:
        os.close(fd)
    if size > limit:          # the file grew while it was read
        raise TableError(f"more than {limit} bytes; a table may have at most "
                         f"{limit} bytes", file=display)
    return b"".join(chunks)


def parse_table(raw: bytes, filename: str, *, suffix: str, display: str | None = None,
                bundled: bool = False) -> Robot:
    """Parse the bytes of a table; `suffix` (".toml" or ".json") picks the format.
    `bundled`: a zoo table, whose known deviations (docs/inputs.md) draw no warnings."""
    display = display or filename
    data = _decode(raw, suffix, display)
    return _Builder(display, bundled).robot(data, filename, hashlib.sha256(raw).hexdigest())


def _decode(raw: bytes, suffix: str, display: str) -> dict[str, Any]:
    if suffix not in (".toml", ".json"):
        raise TableError(f"unknown table format {suffix or '(no extension)'!r}: "
                         "expected .toml or .json (a table) or .urdf", file=display)
    try:
        text = raw.decode("utf-8-sig")          # a byte-order mark is allowed, not needed
    except UnicodeDecodeError:
        raise TableError("not UTF-8 text", file=display) from None
    depth = _nesting(text)
    if depth > MAX_NESTING:
        raise TableError(f"arrays or tables nested {depth} deep; at most {MAX_NESTING} "
                         "levels are expected", file=display)
    if suffix == ".toml":
        try:
            return tomllib.loads(text, parse_float=_Float.parse)
        except tomllib.TOMLDecodeError as exc:
            raise TableError(f"invalid TOML: {exc}{_quote_hint(text, str(exc))}",
                             file=display) from None
        except (ValueError, RecursionError) as exc:    # e.g. an integer of 5000 digits
            raise TableError(f"invalid TOML: {_first_line(exc)}", file=display) from None
    try:
        data = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_unique_keys,
                          parse_float=_Float.parse)
    except json.JSONDecodeError as exc:
        raise TableError(f"invalid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})",
                         file=display) from None
    except (ValueError, RecursionError) as exc:
        raise TableError(f"invalid JSON: {_first_line(exc)}", file=display) from None
    if not isinstance(data, dict):
        raise TableError("expected a JSON object at the top level", file=display)
    return data


class _Float(float):
    """A float read from a table, with the text it was written as (to tell 1e-400, which
    underflows to 0, from 0.0)."""

    text: str

    @classmethod
    def parse(cls, text: str) -> "_Float":
        out = cls(text)
        out.text = text
        return out


def _nonzero_digits(text: str) -> bool:
    """Whether a float literal's mantissa has a nonzero digit."""
    mantissa = re.split(r"[eE]", text)[0]
    return any(ch in "123456789" for ch in mantissa)


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number a table may hold")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object; a key given twice is an error (as in TOML), not the last value."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"key {key!r} given twice")
        out[key] = value
    return out


def _nesting(text: str) -> int:
    """How deep brackets nest outside strings and comments. TOML's multi-line strings
    are read as runs of ordinary ones; where that miscounts, the parsers' own recursion
    limit still refuses deep nesting (a TableError too)."""
    depth = deepest = 0
    quote = None                     # the quote character of the string we are in
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1               # an escaped character
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":              # a TOML comment, to the end of the line
            end = text.find("\n", i)
            i = n if end < 0 else end
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
        i += 1
    return deepest


def not_found(path: Path, display: str) -> str:
    """The message for a source that does not exist: "no such file" for what is written
    as a path (a folder or a suffix), else the zoo's names with the nearest one."""
    zoo = zoo_names()
    if len(path.parts) > 1 or path.suffix:
        return f"{display}: no such file"
    return (f"no such table file or zoo robot {display!r}"
            f"{_hint(str(path), tuple(zoo))} (zoo: {', '.join(zoo)})")


def _quote_hint(text: str, message: str) -> str:
    """A hint for TOML's "Invalid value" at an unquoted expression (alpha = pi/2): the
    table's expressions are strings."""
    at = re.search(r"Invalid value \(at line (\d+), column (\d+)\)", message)
    if not at:
        return ""
    line = text.splitlines()[int(at.group(1)) - 1] if int(at.group(1)) <= len(text.splitlines()) else ""
    key, eq, value = line.partition("=")
    value = value.split("#")[0].strip()
    if not eq or not re.match(r"[-+(]*[A-Za-z_]", value):
        return ""
    return (f"; an expression or symbol is a quoted string: "
            f"{one_line(key.strip(), 40)} = \"{one_line(value, 40)}\"")


def _first_line(exc: BaseException) -> str:
    return (str(exc).splitlines() or [type(exc).__name__])[0]


def _hint(key: str, allowed: tuple[str, ...]) -> str:
    """" (did you mean 'mass'?)" for the nearest allowed name, or "". (difflib is
    quadratic: a megabyte key would take seconds; no field is that long.)"""
    near = difflib.get_close_matches(key, allowed, n=1) if len(key) <= 64 else []
    return f" (did you mean '{near[0]}'?)" if near else ""


def _unknown(key: str, allowed: tuple[str, ...]) -> str:
    return f"unknown field{_hint(key, allowed)}; expected one of: {', '.join(allowed)}"


def scale_estimate(n: int) -> tuple[float, float, float]:
    """(seconds to derive, seconds to build the C, operations) of an n-joint chain,
    extrapolated from bench/derive.py's synthetic chains on a 2-core machine: `eomgen
    generate` 53.7 s at 20 joints (16.9 s at 12: growing as n^2.26 between them), the C
    build by gcc -O2 63 s at 20 joints (14 s at 12: n^2.94), 55 898 operations at 12
    joints growing as n^2.47."""
    return 53.7 * (n / 20) ** 2.26, 63.0 * (n / 20) ** 2.94, 55898 * (n / 12) ** 2.47


class _Builder:
    """Turns decoded table data into a Robot, keeping track of where it is."""

    def __init__(self, display: str, bundled: bool = False):
        self.file = display
        self.bundled = bundled
        self.link: int | None = None
        self.params: list[str] = []
        self.symbolic_ops = 0

    def error(self, field: str | None, message: str) -> TableError:
        return TableError(message, file=self.file, link=self.link, field=field)

    def check_inertia(self, v: list[float], field: str = "inertia") -> None:
        """A physical inertia tensor is positive semidefinite (an error otherwise) and its
        principal moments satisfy the triangle inequality I1 + I2 >= I3 (a warning
        only: the Robotics Toolbox's own Puma 560, links 1 and 3, and Stanford arm, link
        5, violate it; the zoo keeps their values without the warning)."""
        import numpy as np
        xx, yy, zz, xy, yz, xz = v
        eig = np.linalg.eigvalsh(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
        scale = max(abs(x) for x in v) or 1.0
        if eig[0] < -1e-9 * scale:
            raise self.error(field, "expected a positive semidefinite inertia tensor; its "
                                        f"principal moments are {', '.join(f'{e:.6g}' for e in eig)}")
        if eig[0] + eig[1] < eig[2] - 1e-9 * scale and not self.bundled:
            warn(f"{location(self.file, self.link, field)}: principal moments {eig[0]:.6g} + "
                 f"{eig[1]:.6g} < {eig[2]:.6g} violate the triangle inequality "
                 "(no rigid body has them); kept as given", TableWarning)

    def robot(self, data: dict[str, Any], filename: str, digest: str) -> Robot:
        for key in data:
            if key not in _TOP_FIELDS:
                raise self.error(key, _unknown(key, _TOP_FIELDS))
        name = data.get("name")
        if name is None:
            raise self.error("name", "missing; expected a robot name like 'puma560'")
        if not isinstance(name, str) or not ROBOT_NAME.match(name) or len(name) > 64:
            raise self.error("name", f"expected a C identifier in lower case "
                                     f"([a-z_][a-z0-9_]*, at most 64 characters), got {name!r}")
        why = reserved_name(name)
        if why:
            raise self.error("name", f"{name!r} {why}; choose another robot name")
        convention = data.get("convention", "standard")
        if convention not in _CONVENTIONS:
            raise self.error("convention", f"expected 'standard' or 'modified', got {convention!r}")
        source = self.text(data.get("source", ""), "source")
        self.text(data.get("description", ""), "description")
        gravity = self.vector(data.get("gravity", list(DEFAULT_GRAVITY)), "gravity", 3)
        links = data.get("links")
        if links is None:
            raise self.error("links", "missing; expected a list of [[links]] tables")
        if not isinstance(links, list) or not all(isinstance(x, dict) for x in links):
            raise self.error("links", "expected a list of tables ([[links]] in TOML)")
        if not links:
            raise self.error("links", "empty; expected at least one link")
        if len(links) > MAX_JOINTS:
            derive, build, ops = scale_estimate(len(links))
            raise self.error("links", f"{len(links)} links; at most {MAX_JOINTS} are supported "
                                      f"(deriving {len(links)} joints would take about "
                                      f"{derive / 60:.0f} min here and generate about "
                                      f"{ops / 1e6:.1f} million operations, whose C build "
                                      f"would take about {build / 60:.0f} min more)")
        parsed = []
        for i, row in enumerate(links, start=1):
            self.link = i
            parsed.append(self.link_row(row))
        self.link = None
        configurations = self.configurations(data.get("configurations", {}), len(parsed))
        base = self.placement(data.get("base", {}), "base")
        tool = self.placement(data.get("tool", {}), "tool")
        payload = self.payload(data.get("payload"))
        for p in self.params:          # the generated C's names: <name>_M, <NAME>_N, ...
            if p.startswith((f"{name}_", f"{name.upper()}_")):
                raise self.error("name", f"symbol {p!r} has the prefix of the generated C's "
                                         f"names for robot {name!r} ({name}_..., "
                                         f"{name.upper()}_...); rename the symbol")
        # the dynamics run in base-frame axes: g_0 = R_base^T g_world
        g0 = tuple(rpy_matrix(*base[1]).T * sp.Matrix(gravity)) if any(base[1]) else gravity
        return Robot(name=name, convention=convention, gravity=tuple(g0),
                     links=tuple(parsed), params=tuple(self.params), source=source,
                     file=filename, digest=digest, configurations=configurations,
                     base=base, tool=tool, world_gravity=gravity, payload=payload)

    def placement(self, value: Any, field: str):
        """`base` / `tool`: {xyz = [x, y, z] (m), rpy = [roll, pitch, yaw] (rad)}, numbers
        (or expressions without symbols); each defaults to zeros."""
        if not isinstance(value, dict):
            raise self.error(field, "expected a table {xyz = [x, y, z], rpy = [roll, pitch, yaw]}")
        for key in value:
            if key not in _PLACEMENT_FIELDS:
                raise self.error(f"{field}.{key}", _unknown(key, _PLACEMENT_FIELDS))
        xyz = self.vector(value.get("xyz", [0.0] * 3), f"{field}.xyz", 3)
        rpy = tuple(self.scalar(v, f"{field}.rpy", angle=True) for v in
                    self._list(value.get("rpy", [0.0] * 3), f"{field}.rpy", 3))
        for label, values in (("xyz", xyz), ("rpy", rpy)):
            if not all(v.is_number for v in values):
                raise self.error(f"{field}.{label}", "expected numbers (a placement cannot be "
                                                     "symbolic)")
        return xyz, rpy

    def payload(self, value: Any):
        """`payload`: {mass (kg), com (m) and inertia (kg m^2, about the com) in tool-frame
        axes}, numbers."""
        if value is None:
            return None
        if not isinstance(value, dict):
            raise self.error("payload", "expected a table {mass, com, inertia}")
        for key in value:
            if key not in _PAYLOAD_FIELDS:
                raise self.error(f"payload.{key}", _unknown(key, _PAYLOAD_FIELDS))
        mass = self.scalar(value.get("mass", 0.0), "payload.mass")
        com = self.vector(value.get("com", [0.0] * 3), "payload.com", 3)
        inertia = self.inertia(value.get("inertia", [0.0] * 6), "payload.inertia")
        if not all(v.is_number for v in (mass, *com, *inertia)):
            raise self.error("payload", "expected numbers (a payload cannot be symbolic)")
        if mass < 0:
            raise self.error("payload.mass", f"expected a mass >= 0 kg, got {float(mass)}")
        self.check_inertia([float(v) for v in inertia], "payload.inertia")
        return mass, com, inertia

    def _list(self, value: Any, field: str, length: int) -> list:
        if not isinstance(value, list) or len(value) != length:
            got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
            raise self.error(field, f"expected a list of {length} numbers, got {got}")
        return value

    def configurations(self, value: Any, n: int) -> tuple[tuple[str, tuple[float, ...]], ...]:
        """`[configurations]`: names (identifiers of at most 32 characters) to n joint
        values each (numbers, or expressions without symbols)."""
        field = "configurations"
        if not isinstance(value, dict):
            raise self.error(field, "expected a table of name = [q1, ..., qn]")
        if len(value) > MAX_CONFIGURATIONS:
            raise self.error(field, f"{len(value)} configurations; at most "
                                    f"{MAX_CONFIGURATIONS} are supported")
        out = []
        for name, q in value.items():
            where = f"configurations.{name[:40]}"
            if not CONFIGURATION_NAME.match(name) or len(name) > 32:
                raise self.error(field, f"expected identifiers of at most 32 characters as "
                                        f"names, got {name[:40]!r}")
            values = self.vector(q, where, n)
            if not all(v.is_number for v in values):
                raise self.error(where, "expected numbers (a configuration cannot be symbolic)")
            out.append((name, tuple(float(v) for v in values)))
        return tuple(out)

    def canonical(self, row: dict[str, Any]) -> dict[str, Any]:
        """`row` with the toolbox's field names (_ALIASES, `offset`) as ours; a field
        given under both names is an error."""
        out = dict(row)
        revolute = str(row.get("joint", "")).lower() in ("revolute", "r")
        aliases = {**_ALIASES, "offset": "theta" if revolute else "d"}
        for alias, field in aliases.items():
            if alias not in row:
                continue
            if field in row:
                raise self.error(alias, f"{field!r} and its alias {alias!r} are both given; "
                                        "give one")
            out[field] = out.pop(alias)
        return out

    def link_row(self, row: dict[str, Any]) -> Link:
        for key in row:
            if key not in _LINK_FIELDS and key not in _ALIASES and key != "offset":
                aliases = (*_ALIASES, "offset")
                hint = _hint(key, _LINK_FIELDS + aliases)
                raise self.error(key, f"unknown field{hint}; expected one of: "
                                      f"{', '.join(_LINK_FIELDS)} (or the Robotics Toolbox's "
                                      f"{', '.join(aliases)})")
        row = self.canonical(row)
        for key in _REQUIRED_LINK_FIELDS:
            if key not in row:
                raise self.error(key, "missing")
        joint = row["joint"]
        if not isinstance(joint, str) or joint.lower() not in _JOINTS:
            raise self.error("joint", f"expected 'revolute' or 'prismatic' (or 'R' / 'P'), got {joint!r}")
        # Parse in schema order, so that params list symbols in a documented order.
        a = self.scalar(row["a"], "a")
        alpha = self.scalar(row["alpha"], "alpha", angle=True)
        d = self.scalar(row["d"], "d")
        theta = self.scalar(row.get("theta", 0.0), "theta", angle=True)
        mass = self.scalar(row.get("mass", 0.0), "mass")
        if mass.is_number and mass < 0:
            raise self.error("mass", f"expected a mass >= 0 kg, got {float(mass)}")
        com = self.vector(row.get("com", [0.0] * 3), "com", 3)
        inertia = self.inertia(row.get("inertia", [0.0] * 6))
        for label, value in zip(("Ixx", "Iyy", "Izz"), inertia[:3]):
            if value.is_number and value < 0:
                raise self.error("inertia", f"expected a moment {label} >= 0, got {float(value)}")
        if all(v.is_number for v in inertia):
            self.check_inertia([float(v) for v in inertia])
        motor_inertia = self.scalar(row.get("motor_inertia", 0.0), "motor_inertia")
        gear_ratio = self.scalar(row.get("gear_ratio", 1.0), "gear_ratio")
        viscous = self.scalar(row.get("viscous", 0.0), "viscous")
        coulomb = row.get("coulomb", 0.0)
        if isinstance(coulomb, list):
            tc = self.vector(coulomb, "coulomb", 2)
        else:
            c = self.scalar(coulomb, "coulomb")
            tc = (c, -c)
        limits = self.limits(row.get("limits"))
        name = row.get("name")
        if name is not None:
            self.text(name, "name")
        return Link(joint=_JOINTS[joint.lower()], a=a, alpha=alpha, d=d, theta=theta,
                    mass=mass, com=com, inertia=inertia, motor_inertia=motor_inertia,
                    gear_ratio=gear_ratio, viscous=viscous, coulomb=tc, limits=limits,
                    name=name)

    def text(self, value: Any, field: str) -> str:
        """Free text (where the numbers come from, a label): a string of at most MAX_TEXT
        characters. It reaches generated files only through eomgen.codegen.text."""
        if not isinstance(value, str):
            raise self.error(field, f"expected a string, got {type(value).__name__}")
        if len(value) > MAX_TEXT:
            raise self.error(field, f"{len(value)} characters; expected at most {MAX_TEXT}")
        return value

    def symbol(self, field: str):
        def make(name: str) -> sp.Symbol:
            if not NAME_PATTERN.match(name) or len(name) > 64:
                raise self.error(field, f"invalid symbol name {name!r}")
            if symbols.is_reserved(name):
                raise self.error(field, f"symbol name {name!r} is reserved "
                                        "(joint variables, sin/cos atoms and code names)")
            if name not in self.params:
                self.params.append(name)
            return symbols.param(name)
        return make

    def scalar(self, value: Any, field: str, *, angle: bool = False) -> sp.Expr:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise self.error(field, f"expected a number or an expression string, "
                                    f"got {type(value).__name__} {value!r}")
        if isinstance(value, str):
            try:
                e = parse_expression(value, self.symbol(field))
            except TableError as exc:
                raise exc.located(file=self.file, link=self.link, field=field) from None
            if not e.free_symbols:
                if e.has(sp.zoo, sp.nan, sp.oo, -sp.oo) or not e.is_real:
                    raise self.error(field, f"expression {value!r} is not a finite real number")
                self.magnitude(float(e), field)
                # exact only as a rational multiple of pi (an angle: cos(pi/2) is exactly
                # 0); any other number is its float64 value, which no expansion in the
                # derivation can blow up (a power of a sum of roots would)
                if not (e / sp.pi).is_Rational:
                    e = sp.Float(float(e))
            else:
                for number in e.atoms(sp.Number):
                    self.magnitude(float(number), field)
                terms = _expanded_terms(e, MAX_EXPANDED_TERMS)
                if terms > MAX_EXPANDED_TERMS:
                    raise self.error(field, f"expression {value!r} expands into more than "
                                            f"{MAX_EXPANDED_TERMS} terms; make a combination "
                                            "one symbol instead")
                # the derivation multiplies expressions out: they cost what their
                # expansion has
                self.symbolic_ops += int(max(sp.count_ops(e), sp.count_ops(sp.expand(e))))
                if self.symbolic_ops > MAX_SYMBOLIC_OPS:
                    raise self.error(field, f"the table's expressions with symbols have more than "
                                            f"{MAX_SYMBOLIC_OPS} operations together (each "
                                            "multiplies the derivation's work); make a "
                                            "combination one symbol instead")
            return e
        if isinstance(value, int):      # before isfinite: a 400-digit int has no float
            if abs(value) > 10**12:
                raise self.error(field, f"expected an integer of magnitude at most 1e12, "
                                        f"got one of {len(str(abs(value)))} digits")
            return sp.Integer(value)
        if not math.isfinite(value):
            raise self.error(field, f"expected a finite number, got {value}")
        text = getattr(value, "text", "")     # a _Float's literal
        if value == 0 and _nonzero_digits(text):
            raise self.error(field, f"the number {text} underflows to 0 in float64")
        self.magnitude(value, field)
        if value.is_integer() and abs(value) <= 2 ** 53:     # an exact integer of float64
            return sp.Integer(int(value))
        if angle:
            k = round(value / (math.pi / 2))
            if abs(value - k * math.pi / 2) <= ANGLE_SNAP:
                return k * sp.pi / 2
        return sp.Float(value)

    def magnitude(self, value: float, field: str) -> None:
        """A table's number is 0 or of a magnitude in [MIN_MAGNITUDE, MAX_MAGNITUDE]."""
        if value != 0 and not MIN_MAGNITUDE <= abs(value) <= MAX_MAGNITUDE:
            raise self.error(field, f"expected 0 or a number of magnitude from "
                                    f"{MIN_MAGNITUDE:g} to {MAX_MAGNITUDE:g}, got {value:.6g}")

    def vector(self, value: Any, field: str, length: int) -> tuple[sp.Expr, ...]:
        if not isinstance(value, list) or len(value) != length:
            got = (f"{len(value)} {'entry' if len(value) == 1 else 'entries'}"
                   if isinstance(value, list) else type(value).__name__)
            raise self.error(field, f"expected a list of {length} numbers, got {got}")
        return tuple(self.scalar(v, field) for v in value)

    def inertia(self, value: Any, field: str = "inertia") -> tuple[sp.Expr, ...]:
        """[Ixx, Iyy, Izz, Ixy, Iyz, Ixz], or the diagonal [Ixx, Iyy, Izz], or the tensor
        [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]] (symmetric), as the 6-vector."""
        if isinstance(value, list) and len(value) == 3 and all(isinstance(r, list) for r in value):
            rows = [self.vector(r, field, 3) for r in value]
            for i, j in ((0, 1), (0, 2), (1, 2)):
                if sp.expand(rows[i][j] - rows[j][i]) != 0:
                    raise self.error(field, f"expected a symmetric tensor; entry ({i + 1}, "
                                                f"{j + 1}) differs from ({j + 1}, {i + 1})")
            return (rows[0][0], rows[1][1], rows[2][2], rows[0][1], rows[1][2], rows[0][2])
        if isinstance(value, list) and len(value) == 3:
            return self.vector(value, field, 3) + (sp.Integer(0),) * 3
        if not isinstance(value, list) or len(value) != 6:
            got = f"{len(value)} entries" if isinstance(value, list) else type(value).__name__
            raise self.error(field, f"expected [Ixx, Iyy, Izz, Ixy, Iyz, Ixz], the diagonal "
                                        f"[Ixx, Iyy, Izz] or a 3x3 tensor, got {got}")
        return self.vector(value, field, 6)

    def limits(self, value: Any) -> tuple[float, float] | None:
        if value is None:
            return None
        lo, hi = self.vector(value, "limits", 2)
        if not (lo.is_number and hi.is_number):
            raise self.error("limits", "expected two numbers (limits cannot be symbolic)")
        if not lo < hi:
            raise self.error("limits", f"expected [lower, upper] with lower < upper, got "
                                       f"[{float(lo)}, {float(hi)}]")
        return (float(lo), float(hi))
