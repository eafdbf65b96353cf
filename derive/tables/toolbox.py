"""A Robotics Toolbox for Python `DHRobot` as a Robot.

The toolbox's links are read into a table (our field names; the schema is
docs/inputs.md's) and that table is validated as any other (as JSON, by `parse_table`).
The toolbox is not imported here; the object is read through its attributes only (a, alpha, d, theta,
offset, sigma, mdh, m, r, I, Jm, G, B, Tc, qlim, name, base, tool, gravity, configs).
"""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np

from ..errors import TableError
from .robot import Robot, parse_table, xyz_rpy


def robot_from_toolbox(robot: Any, *, name: str | None = None) -> Robot:
    """The Robot of a toolbox `DHRobot` (standard or modified DH, e.g.
    `roboticstoolbox.models.DH.Puma560()`), with its masses, centres of mass, inertias,
    motor inertia, gear ratios, friction, joint limits, gravity and named configurations
    (`robot.configs`: qz, qr, ...). `name` (default: the toolbox's name in lower case,
    without spaces and dashes, other characters as underscores: puma560) names the Robot.

    Its `base` and `tool` become the table's (as xyz and rpy). Raises TableError (file
    "<toolbox NAME>") for what eomgen cannot represent: a flipped joint, symbolic values."""
    label = f"<toolbox {getattr(robot, 'name', type(robot).__name__)}>"

    def fail(field: str, message: str, link: int | None = None) -> TableError:
        return TableError(message, file=label, link=link, field=field)

    placements = {}
    for field in ("base", "tool"):
        T = getattr(robot, field, None)
        if T is not None and not np.allclose(_matrix(T), np.eye(4), rtol=0, atol=1e-15):
            placements[field] = xyz_rpy(_matrix(T))
    links = []
    for i, link in enumerate(robot.links, start=1):
        if getattr(link, "isflip", False) or getattr(link, "flip", False):
            raise fail("flip", "a flipped joint (q -> -q) is not supported", i)
        revolute = bool(link.isrevolute)
        try:
            row = _row(link, revolute)
        except (TypeError, ValueError) as exc:
            raise fail("links", f"expected numbers (not symbols): {exc}", i) from None
        links.append(row)
    n = len(links)
    try:
        configs = {k: _vector(v) for k, v in (getattr(robot, "configs", None) or {}).items()
                   if np.size(v) == n}
        gravity = _vector(robot.gravity)
    except (TypeError, ValueError) as exc:
        raise fail("configs", f"expected numbers (not symbols): {exc}") from None
    table = {"name": name or _name(getattr(robot, "name", "robot")),
             "convention": "modified" if robot.mdh else "standard",
             "gravity": gravity, "source": _source(robot), "configurations": configs,
             **placements, "links": links}
    # validated as a table file would be, under the toolbox's name
    return parse_table(json.dumps(table, sort_keys=True).encode(), label, suffix=".json")


def _row(link: Any, revolute: bool) -> dict[str, Any]:
    """One link as a table row, in our field names."""
    row = {"joint": "revolute" if revolute else "prismatic",
           "a": _number(link.a), "alpha": _number(link.alpha),
           "d": _number(link.d if revolute else link.offset),
           "theta": _number(link.offset if revolute else link.theta),
           "mass": _number(link.m), "com": _vector(link.r),
           "inertia": _inertia(link.I), "motor_inertia": _number(link.Jm),
           "gear_ratio": _number(link.G), "viscous": _number(link.B),
           "coulomb": _vector(link.Tc)}
    if link.qlim is not None and np.all(np.isfinite(np.asarray(link.qlim, float))):
        row["limits"] = _vector(link.qlim)
    if getattr(link, "name", None):
        row["name"] = str(link.name)
    return row


def _matrix(T: Any) -> np.ndarray:
    return np.asarray(getattr(T, "A", T), dtype=float)


def _number(x: Any) -> float:
    """A float (a symbolic value raises TypeError, reported as not a number)."""
    return float(np.asarray(x, dtype=float))


def _vector(x: Any) -> list[float]:
    """The entries of a vector (its length is checked as the table's)."""
    return [float(e) for e in np.asarray(x, dtype=float).reshape(-1)]


def _inertia(I: Any) -> list[float]:
    """The toolbox's 3x3 inertia about the centre of mass as [Ixx Iyy Izz Ixy Iyz Ixz]."""
    m = np.asarray(I, dtype=float).reshape(3, 3)
    return [float(m[0, 0]), float(m[1, 1]), float(m[2, 2]), float(m[0, 1]), float(m[1, 2]),
            float(m[0, 2])]


def _name(text: str) -> str:
    name = re.sub(r"[\s-]+", "", str(text).lower())          # "Puma 560" -> puma560
    name = re.sub(r"[^a-z0-9_]", "_", name).strip("_")[:64] or "robot"
    return name if re.match(r"[a-z_]", name) else "r" + name


def _source(robot: Any) -> str:
    parts = [f"Robotics Toolbox for Python, {type(robot).__name__} ({robot.name})"]
    for field in ("manufacturer", "comment"):
        value = getattr(robot, field, None)
        if value:
            parts.append(str(value))
    return "; ".join(parts)[:2000]
