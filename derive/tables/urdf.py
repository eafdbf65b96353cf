"""A serial chain from a URDF file as a Robot.

URDF is untrusted XML: the bytes are read as a table file is (a regular file, at most
MAX_URDF_BYTES), a document with a DOCTYPE (hence with entities, external or expanding)
is refused before parsing, elements are counted and capped, and every number goes
through the table's finite, bounded parsing. Errors are TableErrors naming the file, the
element and the attribute.

The chain runs from `base` (default: the root link) to `tip` (default: the only leaf;
several leaves are an error that lists them). Revolute, continuous and prismatic joints
move; each becomes a link of a modified-DH-like chain whose constant transform is the
joint's origin followed by the rotation that takes its axis to z (so the motion is about
or along z, as in every table). Everything rigidly attached to a chain link is part of
its body: fixed joints merge (inertias combined by the parallel-axis theorem, rotated),
and moving joints off the chain (fingers) are locked at 0 or at their `lock` value, with
their subtrees, as Pinocchio's buildReducedModel does. The tip link's frame is the tool
frame. Joint names and limits (position) and <dynamics damping friction> (viscous,
Coulomb) carry over. mimic, floating and planar joints on the chain are refused.
"""

from __future__ import annotations

import hashlib
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from ..errors import TableError, TableWarning, warn
from .robot import (MAX_JOINTS, MAX_MAGNITUDE, NUMBER_PATTERN, Link, Robot, _Builder,
                    read_table_file, reserved_name, xyz_rpy)

MAX_URDF_BYTES = 8 << 20          # 8 MiB: published arms are under 200 kB
MAX_ELEMENTS = 200_000
_NUMBER = re.compile(rf"\s*{NUMBER_PATTERN}\s*\Z", re.ASCII)
MOVING = ("revolute", "continuous", "prismatic")


@dataclass
class _Inertial:
    """A rigid body in some frame: mass, centre of mass (3,), inertia about it (3x3)."""
    m: float
    c: np.ndarray
    I: np.ndarray

    @staticmethod
    def zero() -> "_Inertial":
        return _Inertial(0.0, np.zeros(3), np.zeros((3, 3)))

    def moved(self, T: np.ndarray) -> "_Inertial":
        """The same body in the frame where this one's frame sits at T (4x4)."""
        R = T[:3, :3]
        return _Inertial(self.m, R @ self.c + T[:3, 3], R @ self.I @ R.T)

    def plus(self, other: "_Inertial") -> "_Inertial":
        m = self.m + other.m
        if m <= 0:
            return _Inertial.zero()
        c = (self.m * self.c + other.m * other.c) / m

        def steiner(b):
            d = b.c - c
            return b.I + b.m * (d @ d * np.eye(3) - np.outer(d, d))
        return _Inertial(m, c, steiner(self) + steiner(other))


def _rpy(r, p, y) -> np.ndarray:
    cr, sr, cp, sp_, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
                     [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
                     [-sp_, cp * sr, cp * cr]])


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking z to the unit vector `axis` (the identity for z itself; a half
    turn about x for -z)."""
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, axis), float(z @ axis)
    if np.linalg.norm(v) < 1e-15:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


class _Reader:
    def __init__(self, display: str):
        self.file = display
        self.numbers = _Builder(display)

    def error(self, where: str, message: str) -> TableError:
        return TableError(message, file=self.file, field=where)

    def floats(self, element, attribute: str, count: int, where: str, default=None):
        text = element.get(attribute) if element is not None else None
        if text is None:
            if default is None:
                raise self.error(f"{where} {attribute}", "missing")
            return np.array(default, dtype=float)
        parts = text.split()
        if len(parts) != count or not all(_NUMBER.match(p) for p in parts):
            raise self.error(f"{where} {attribute}",
                             f"expected {count} number{'s' if count > 1 else ''}, got {text[:60]!r}")
        values = []
        for p in parts:
            v = float(p)
            if not math.isfinite(v):
                raise self.error(f"{where} {attribute}", f"expected finite numbers, got {p[:60]!r}")
            try:
                self.numbers.magnitude(v, attribute)
            except TableError as exc:
                raise self.error(f"{where} {attribute}", exc.message.split(": ", 1)[-1]) from None
            values.append(v)
        return np.array(values)

    def origin(self, element, where: str) -> np.ndarray:
        o = element.find("origin") if element is not None else None
        T = np.eye(4)
        T[:3, 3] = self.floats(o, "xyz", 3, f"{where} <origin>", [0, 0, 0])
        T[:3, :3] = _rpy(*self.floats(o, "rpy", 3, f"{where} <origin>", [0, 0, 0]))
        return T

    def axis(self, joint, name: str) -> np.ndarray:
        """A moving joint's unit axis (URDF's default: x)."""
        axis = self.floats(joint.find("axis"), "xyz", 3, f"<joint {name}> <axis>", [1, 0, 0])
        norm = np.linalg.norm(axis)
        if norm < 1e-12:
            raise self.error(f"<joint {name}> <axis> xyz", "expected a nonzero axis")
        return axis / norm

    def inertial(self, link) -> _Inertial:
        name = link.get("name")
        el = link.find("inertial")
        if el is None:
            return _Inertial.zero()
        where = f"<link {name}> <inertial>"
        mass = self.floats(el.find("mass"), "value", 1, f"{where} <mass>", [0.0])[0]
        if mass < 0:
            raise self.error(f"{where} <mass> value", f"expected a mass >= 0 kg, got {mass}")
        T = self.origin(el, where)
        i = el.find("inertia")
        names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        xx, xy, xz, yy, yz, zz = (self.floats(i, k, 1, f"{where} <inertia>", [0.0])[0] for k in names)
        I = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        if np.linalg.eigvalsh(I)[0] < -1e-9 * (np.abs(I).max() or 1):
            raise self.error(f"{where} <inertia>", "expected a positive semidefinite inertia tensor")
        return _Inertial(mass, np.zeros(3), I).moved(T)


def load_urdf(path: str | Path, *, base: str | None = None, tip: str | None = None,
              lock: dict[str, float] | None = None, name: str | None = None) -> Robot:
    """The serial chain of the URDF file `path` from link `base` to link `tip`, with the
    joints off the chain locked (at `lock[joint]`, default 0); see the module docstring."""
    path = Path(path)
    raw = read_table_file(path, str(path), MAX_URDF_BYTES)
    return parse_urdf(raw, str(path), base=base, tip=tip, lock=lock, name=name)


def parse_urdf(raw: bytes, display: str, *, base=None, tip=None, lock=None, name=None) -> Robot:
    rd = _Reader(display)
    if len(raw) > MAX_URDF_BYTES:
        raise TableError(f"{len(raw)} bytes; a URDF may have at most {MAX_URDF_BYTES}", file=display)
    # UTF-8 only (another encoding would hide a declaration from the check below)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise TableError("not UTF-8 text", file=display) from None
    declared = re.match(r"\s*<\?xml[^>]*encoding\s*=\s*[\"']([^\"']*)", text)
    if declared and declared.group(1).lower().replace("_", "-") not in ("utf-8", "utf8"):
        raise TableError(f"declares the encoding {declared.group(1)[:40]!r}; expected UTF-8",
                         file=display)
    if re.search(r"<!\s*(DOCTYPE|ENTITY)", text, re.IGNORECASE):
        raise TableError("a DOCTYPE or ENTITY declaration; URDF needs none (refused: entities "
                         "can expand or load other files)", file=display)
    if text.count("<") > MAX_ELEMENTS:
        raise TableError(f"more than {MAX_ELEMENTS} elements", file=display)
    try:
        root = ET.fromstring(raw)
    except (ET.ParseError, LookupError, ValueError) as exc:
        raise TableError(f"not well-formed XML: {str(exc)[:200]}", file=display) from None
    if root.tag != "robot":
        raise rd.error(f"<{root.tag[:40]}>", "expected a <robot> root element")
    links: dict[str, ET.Element] = {}
    for link in root.findall("link"):
        lname = link.get("name")
        if not lname:
            raise rd.error("<link> name", "missing")
        if lname in links:
            raise rd.error(f"<link {lname}>", "defined twice")
        links[lname] = link
    joints: dict[str, ET.Element] = {}
    children: dict[str, list[str]] = {}         # link: the joints below it
    parent_link: dict[str, str] = {}            # joint: the links it joins
    child_link: dict[str, str] = {}
    parented: set[str] = set()
    for joint in root.findall("joint"):
        jname = joint.get("name")
        if not jname:
            raise rd.error("<joint> name", "missing")
        kind = joint.get("type")
        parent = joint.find("parent")
        child = joint.find("child")
        up = parent.get("link") if parent is not None else None
        down = child.get("link") if child is not None else None
        where = f"<joint {jname}>"
        if up is None or down is None or up not in links or down not in links:
            raise rd.error(f"{where} <parent>/<child>", "expected links defined in the file")
        if kind not in (*MOVING, "fixed", "floating", "planar"):
            raise rd.error(f"{where} type", f"expected revolute, continuous, prismatic or fixed, got {kind!r}")
        if down in parented:
            raise rd.error(where, f"link {down[:80]!r} has two parents")
        if jname in joints:
            raise rd.error(where, "defined twice")
        parented.add(down)
        joints[jname] = joint
        parent_link[jname], child_link[jname] = up, down
        children.setdefault(up, []).append(jname)
    child_of = {lk: jn for jn, lk in child_link.items()}
    roots = [lk for lk in links if lk not in child_of]
    if len(roots) != 1:
        raise rd.error("<robot>", f"expected one root link, found {len(roots)}: {', '.join(roots[:8])}")
    base = base or roots[0]
    if base not in links:
        raise rd.error("--base", f"no link {base!r}")
    # the leaves below base
    below, stack, seen = [], [base], {base}
    while stack:
        lk = stack.pop()
        below.append(lk)
        for jn in children.get(lk, []):
            below_j = child_link[jn]
            if below_j in seen:
                raise rd.error("<robot>", f"link {below_j[:80]!r} is reached twice (a cycle)")
            seen.add(below_j)
            stack.append(below_j)
    if base == roots[0] and len(below) != len(links):
        lost = sorted(set(links) - set(below))
        raise rd.error("<robot>", f"links not connected to the root {base!r} (a cycle?): "
                                  + ", ".join(lost[:8]))
    leaves = [lk for lk in below if lk not in children]
    # the chain's end: the user's --tip, or the one leaf (then a fault is the robot's)
    tip_field = "--tip" if tip is not None else "<robot>"
    if tip is None:
        if len(leaves) == 1:
            tip = leaves[0]
        else:
            raise rd.error("--tip", "the chain has several leaves; choose one: " + ", ".join(sorted(leaves)[:12]))
    if tip not in below:
        raise rd.error("--tip", f"no link {tip[:80]!r} below {base[:80]!r}")
    # above a --base that is not the root: fixed joints only, which place it in the world
    world_T, lk = np.eye(4), base
    while lk in child_of:
        jn = child_of[lk]
        if joints[jn].get("type") != "fixed":
            raise rd.error("--base", f"the joint {jn[:80]!r} between the root and {base[:80]!r} "
                                     "moves; the base must be fixed to the root")
        world_T = rd.origin(joints[jn], f"<joint {jn}>") @ world_T
        lk = parent_link[jn]
    # chain: joints from base to tip
    chain, lk = [], tip
    while lk != base:
        jn = child_of[lk]
        chain.append(jn)
        lk = parent_link[jn]
    chain.reverse()
    moving = [jn for jn in chain if joints[jn].get("type") in MOVING]
    for jn in chain:
        kind = joints[jn].get("type")
        if kind in ("floating", "planar"):
            raise rd.error(f"<joint {jn}> type", f"a {kind} joint on the chain is not supported")
        if joints[jn].find("mimic") is not None:
            raise rd.error(f"<joint {jn}> <mimic>", "a mimic joint on the chain is not supported")
    if not moving:
        raise rd.error(tip_field, f"no moving joint (revolute, continuous or prismatic) "
                                  f"between {base[:80]!r} and {tip[:80]!r}")
    if len(moving) > MAX_JOINTS:
        raise rd.error(tip_field, f"{len(moving)} moving joints; at most {MAX_JOINTS} are supported")
    lock = dict(lock or {})
    for jn in lock:
        if jn not in joints:
            raise rd.error("--lock", f"no joint {jn[:80]!r}")
        if joints[jn].get("type") not in MOVING:
            raise rd.error("--lock", f"{jn[:80]!r} is a {joints[jn].get('type')} joint; only "
                                     "moving joints can be locked")
        if jn in moving:
            raise rd.error("--lock", f"{jn!r} is on the chain; only joints off it can be locked")
    on_chain = set(chain)

    def joint_transform(jn: str, value: float) -> np.ndarray:
        """parent link frame -> child link frame of joint jn at position `value`."""
        j = joints[jn]
        T = rd.origin(j, f"<joint {jn}>")
        if j.get("type") in MOVING:
            axis = rd.axis(j, jn)
            M = np.eye(4)
            if j.get("type") == "prismatic":
                M[:3, 3] = axis * value
            else:
                K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
                M[:3, :3] = np.eye(3) + np.sin(value) * K + (1 - np.cos(value)) * K @ K
            T = T @ M
        return T

    def rigid_body(top: str) -> _Inertial:
        """top's inertia plus everything rigidly attached below it (fixed joints, locked
        joints off the chain), in top's frame; stops at chain joints. Iterative: a deep
        subtree must not exhaust Python's recursion."""
        order, stack, placed = [], [top], {}
        while stack:                                  # depth first, parents before children
            lk = stack.pop()
            order.append(lk)
            for jn in children.get(lk, []):
                if jn in on_chain:
                    continue
                j = joints[jn]
                if j.get("type") in ("floating", "planar"):
                    raise rd.error(f"<joint {jn}> type", f"a {j.get('type')} joint below the chain "
                                                         "is not supported")
                below_j = child_link[jn]
                placed[below_j] = (lk, joint_transform(jn, float(lock.get(jn, 0.0))))
                stack.append(below_j)
        body = {lk: rd.inertial(links[lk]) for lk in order}
        for lk in reversed(order[1:]):                # children into parents, leaves first
            parent, T = placed[lk]
            body[parent] = body[parent].plus(body[lk].moved(T))
        return body[top]

    # Walk the chain. Our frame {i} is joint i's child link frame turned so that z is the
    # axis: {i} = {i-1} C_i Motion_z(q_i), C_i = (child link frame of i-1 in {i-1}) x
    # (fixed origins since) x origin_i x R_axis_i. `link_T`: the current URDF link frame in
    # our current frame; `segments[i]`: (T, link) of the URDF links that move with {i}.
    rows = []
    link_T = np.eye(4)
    segments = [[(np.eye(4), base)]]
    for jn in chain:
        j = joints[jn]
        childl = child_link[jn]
        origin = rd.origin(j, f"<joint {jn}>")
        if j.get("type") == "fixed":
            link_T = link_T @ origin
            segments[-1].append((link_T.copy(), childl))
            continue
        Ra = np.eye(4)
        Ra[:3, :3] = _z_to(rd.axis(j, jn))
        C = link_T @ origin @ Ra
        limit = j.find("limit")
        limits = None
        if j.get("type") != "continuous" and limit is not None and limit.get("lower") is not None:
            lo = rd.floats(limit, "lower", 1, f"<joint {jn}> <limit>")[0]
            hi = rd.floats(limit, "upper", 1, f"<joint {jn}> <limit>")[0]
            if lo < hi:
                limits = (float(lo), float(hi))
            else:
                warn(f"{display}: <joint {jn}> <limit>: lower {lo:g} is not below "
                     f"upper {hi:g}; the joint is taken as unlimited",
                     TableWarning)
        dyn = j.find("dynamics")
        damping = rd.floats(dyn, "damping", 1, f"<joint {jn}> <dynamics>", [0.0])[0]
        friction = rd.floats(dyn, "friction", 1, f"<joint {jn}> <dynamics>", [0.0])[0]
        if damping < 0 or friction < 0:
            raise rd.error(f"<joint {jn}> <dynamics>", "expected damping and friction >= 0")
        rows.append((jn, j.get("type"), C, limits, damping, friction))
        link_T = Ra.T.copy()                 # the child link frame in our frame {i}
        segments.append([(link_T.copy(), childl)])
    # bodies per our frame {i}: every chain link of segment i, in frame {i}
    out_links = []
    for i, (jn, kind, C, limits, damping, friction) in enumerate(rows, start=1):
        body = _Inertial.zero()
        for T, lk in segments[i]:
            body = body.plus(rigid_body(lk).moved(T))
        # each input was in range; what they add up to (a locked finger far out) may not be
        for v in (body.m, *body.c, *body.I.reshape(-1)):
            if not math.isfinite(v) or abs(v) > MAX_MAGNITUDE:
                raise rd.error(f"<joint {jn}>", f"the inertia of what moves with it (its links, "
                                                f"what is fixed or locked to them) is out of "
                                                f"range ({v:.6g}; at most {MAX_MAGNITUDE:g})")
        out_links.append(Link(
            joint="P" if kind == "prismatic" else "R", a=_ZERO, alpha=_ZERO, d=_ZERO,
            theta=_ZERO, mass=_num(body.m), com=tuple(_num(x) for x in body.c),
            inertia=tuple(_num(body.I[r, c]) for r, c in ((0, 0), (1, 1), (2, 2), (0, 1),
                                                          (1, 2), (0, 2))),
            motor_inertia=_ZERO, gear_ratio=sp.Integer(1), viscous=_num(damping),
            coulomb=(_num(friction), _num(-friction)), limits=limits, name=jn,
            origin=tuple(_num(x) for x in (*C[:3, :3].reshape(-1), *C[:3, 3]))))
    # the base link and what is fixed to it do not move: no body of the chain
    tool = xyz_rpy(segments[-1][-1][0])          # the tip link's frame in frame {n}
    world_gravity = (_ZERO, _ZERO, sp.Float(-9.81))
    placed = xyz_rpy(world_T)
    base_placement = (tuple(_num(x) for x in placed["xyz"]), tuple(_num(x) for x in placed["rpy"]))
    gravity = tuple(_num(x) for x in world_T[:3, :3].T @ np.array([0.0, 0.0, -9.81]))
    given = name is not None
    name = name or _name(root.get("name") or Path(display).stem)
    why = reserved_name(name)
    if why:
        raise rd.error("<robot> name", f"{name!r} ({'given' if given else 'from the URDF'}) "
                                       f"{why}; " + ("choose another" if given else
                                                     "rename the robot in the file"))
    return Robot(name=name,
                 convention="modified", gravity=gravity, links=tuple(out_links), params=(),
                 source=f"URDF {Path(display).name}: {base} to {tip}",
                 file=Path(display).name, digest=hashlib.sha256(raw).hexdigest(),
                 tool=(tuple(_num(x) for x in tool["xyz"]), tuple(_num(x) for x in tool["rpy"])),
                 base=base_placement, world_gravity=world_gravity)


_ZERO = sp.Integer(0)


def _num(x: float) -> sp.Expr:
    """A float as a SymPy number; round-off below 1e-15 as an exact 0 (cos(pi/2) is
    6e-17), so that zeros stay out of the generated code."""
    return sp.Float(float(x)) if abs(x) > 1e-15 else _ZERO


def _name(text: str) -> str:
    out = re.sub(r"[^a-z0-9_]", "_", re.sub(r"[\s-]+", "_", str(text).lower())).strip("_")[:64]
    return out if out and re.match(r"[a-z_]", out) else "urdf_" + out
