"""Joint frames and regrouped inertial parameters: the same dynamics, fewer operations.

Two exact rewritings that Newton-Euler (eomgen.derive.dynamics.newton_euler) runs on (Khalil and
Kleinfinger's customized Newton-Euler, with Gautier and Khalil's regrouping):

1. Joint frames. Link j is rigidly attached to its joint frame {J_j}, whose z axis is
   joint j's axis and whose origin lies on it. For modified DH that is frame {j}
   itself. For standard DH, ^{j-1}T_j = Rz(theta_j) Tz(d_j) Tx(a_j) Rx(alpha_j), and
   {J_j} = {j-1} Rz(theta_j) Tz(d_j): then ^{J_j}T_j = Tx(a_j) Rx(alpha_j) is constant
   and ^{J_{j-1}}T_{J_j} = Tx(a_{j-1}) Rx(alpha_{j-1}) Rz(theta_j) Tz(d_j) is the
   modified-DH transform of the row (a_{j-1}, alpha_{j-1}, d_j, theta_j). So a
   standard-DH robot is the modified-DH robot of those rows (`joint_frame_robot`), each
   link's inertia carried from {j} into {J_j} (eomgen.derive.core.inertia.carry,
   `numeric_in_joint_frames`).
   There every joint turns about z through the origin (r = 0, u = z): rigid-body tau
   of the Puma 560 with numeric inertia costs 422 operations there, 450 in the link
   frames (UR5 448 and 478; only the Stanford arm, prismatic, is shorter in its link
   frames: 371 against 390).

2. Regrouping (`regroup`), tip to base, for symbolic parameters. For a revolute joint
   j, the part of link j that a turn about z_{J_j} leaves unchanged and that has no
   inertia about that axis, S_j = (mass m_j, first moment (0, 0, mz_j), inertia
   diag(Iyy_j, Iyy_j, 0) in {J_j}), moves with link j-1 just as well: its spatial
   inertia times the joint's unit twist is zero, so the kinetic energy, the potential
   energy (up to a constant) and all equations of motion are unchanged when S_j is
   taken from link j and added, carried by ^{J_{j-1}}T_{J_j}, to link j-1; the base,
   link 0, simply drops S_1. Link j keeps m = mz = Iyy = 0 and Ixx - Iyy. For a
   prismatic joint the inertia tensor about the origin (a pure rotational inertia:
   zero mass and first moment) moves to link j-1 the same way, since the joint does
   not turn the link. These are Khalil's grouping rules for the general case; the
   special ones (parallel axes near the base) are left to the QR of eomgen.derive.dynamics.regressor.

The regrouped parameters are linear combinations of the ten per link, with
coefficients from the geometry, named in the program as they become final:
_mT{j}: the mass of link j plus what link j+1 moved to it; _mzS{j}, _IyyS{j}: the
moved part; _dIJ{j}_k, _dIS{j}_k: shared diagonal terms of the carries; _mxR{j},
_IxxR{j}, ...: what link j keeps, in {J_j} axes, about its origin. Zeros drop out of
Newton-Euler with the terms they multiply. tau and M are exactly those of the
original parameters (tests: against the link-frame derivation and Pinocchio).
"""

from __future__ import annotations

import dataclasses

import sympy as sp

from ..core.inertia import PARAMETER_NAMES, Body, carry, from_com
from ..core.program import Program
from ..tables.robot import Link, Robot

_ZERO3 = sp.zeros(3, 1)


def _rot_x(alpha) -> sp.Matrix:
    ca, sa = sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])


def _add(a: Body, b: Body) -> Body:
    return Body(a.m + b.m, sp.expand(a.h + b.h), sp.expand(a.I + b.I))


def joint_frame_robot(robot: Robot) -> Robot:
    """The same robot in modified DH whose frames are the joint frames {J_j}; for a
    modified-DH table, `robot` itself. Only for dynamics: its last frame is {J_n}, not
    {n}."""
    if robot.convention == "modified":
        return robot
    links = []
    prev: Link | None = None
    for link in robot.links:
        a, alpha = (prev.a, prev.alpha) if prev is not None else (sp.S.Zero, sp.S.Zero)
        links.append(dataclasses.replace(link, a=a, alpha=alpha))
        prev = link
    return dataclasses.replace(robot, convention="modified", links=tuple(links))


def numeric_in_joint_frames(robot: Robot, bodies: tuple[Body, ...]) -> tuple[Body, ...]:
    """Numeric `bodies` (with centre of mass c and inertia Ic about it) carried from
    each link frame {j} into its joint frame {J_j}: c' = R c + p, Ic' = R Ic R^T with
    ^{J_j}T_j = (R, p) = Tx(a_j) Rx(alpha_j) (standard DH; modified: unchanged)."""
    if robot.convention == "modified":
        return bodies
    out = []
    for b, link in zip(bodies, robot.links):
        R = _rot_x(link.alpha)
        c = sp.expand(R * b.c + sp.Matrix([link.a, 0, 0]))
        Ic = sp.expand(R * b.Ic * R.T)
        out.append(from_com(b.m, c, Ic))
    return tuple(out)


def _rot_z(theta) -> sp.Matrix:
    ct, st = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[ct, -st, 0], [st, ct, 0], [0, 0, 1]])


def regroup(robot: Robot, bodies: tuple[Body, ...], program: Program,
            prefix: str = "") -> tuple[Body, ...]:
    """The regrouped parameters of `robot`'s links (`bodies`: link frames, about o_j),
    each in its joint frame {J_j} (axes of `joint_frame_robot(robot)`), named in
    `program` (`bind`; `prefix` after each name's kind, so that two regroupings of
    different bodies can share a program: _mT{prefix}{j}, ...).

    Tip to base, as Khalil's recursive formulas: link j's body plus what link j+1 moved
    to it (both in frame {j}, named _mT{j}, ...), carried into {J_j}, is split into the
    part that stays (named _mR{j}, ...) and the part S_j that moves to link j-1, carried
    into frame {j-1}."""
    out: dict[int, Body] = {}            # by link index, filled tip to base
    received: Body | None = None         # what link j+1 moves to link j
    for j in reversed(range(robot.n)):
        link = robot.links[j]
        b = bodies[j] if received is None else _add(bodies[j], received)
        b = Body(program.bind(f"_mT{prefix}{j + 1}", b.m), b.h, b.I)
        if robot.convention == "standard":      # ^{J_j}T_j = Tx(a_j) Rx(alpha_j)
            b = carry(b, _rot_x(link.alpha), sp.Matrix([link.a, 0, 0]), program,
                      f"J{prefix}{j + 1}", products=False)
        if link.revolute:
            yy = b.I[1, 1]
            kept = Body(sp.S.Zero, sp.Matrix([b.h[0], b.h[1], 0]),
                        sp.expand(b.I - sp.diag(yy, yy, 0)))
            yy = program.bind(f"_IyyS{prefix}{j + 1}", yy)
            moved = Body(b.m, sp.Matrix([0, 0, program.bind(f"_mzS{prefix}{j + 1}", b.h[2])]),
                         sp.diag(yy, yy, 0))
        else:
            kept = Body(b.m, b.h, sp.zeros(3, 3))
            moved = Body(sp.S.Zero, _ZERO3, b.I)
        out[j] = bind(program, (kept,), "R" + prefix, first=j + 1)[0]
        if j == 0:
            break                     # the base does not move: S_1 has no effect
        # ^{j-1}T_{J_j}: S_j is symmetric about z_{J_j} (revolute), so Rz(theta_j)
        # leaves it as it is; a pure rotational inertia (prismatic) ignores translation
        if link.origin is not None:      # ^{j-1}T_{J_j}: the origin, the motion after it
            R, p = link.origin_frame()
            if not link.revolute:
                p = _ZERO3
        elif robot.convention == "standard":
            R, p = sp.eye(3), sp.Matrix([0, 0, link.d])
        else:
            R, p = _rot_x(link.alpha), sp.Matrix([link.a, 0, 0])
            if link.revolute:
                p = p + R * sp.Matrix([0, 0, link.d])
        if not link.revolute and link.origin is None:
            R, p = R * _rot_z(link.theta), _ZERO3
        received = carry(moved, R, p, program, f"S{prefix}{j + 1}", products=False)
    return tuple(out[j] for j in range(robot.n))


def bind(program: Program, bodies: tuple[Body, ...], tag: str = "R",
         first: int = 1) -> tuple[Body, ...]:
    """Bodies whose nonzero parameters are program symbols named _m{tag}{j},
    _mx{tag}{j}, ..., _Izz{tag}{j} (PARAMETER_NAMES), standing for their combinations."""
    out = []
    for j, b in enumerate(bodies, first):
        def name(p):
            return f"_{p}{tag}{j}"
        entries = (b.m, *b.h, b.I[0, 0], b.I[0, 1], b.I[0, 2], b.I[1, 1], b.I[1, 2], b.I[2, 2])
        v = {p: program.bind(name(p), e) for p, e in zip(PARAMETER_NAMES, entries)}
        out.append(Body(v["m"], sp.Matrix([v["mx"], v["my"], v["mz"]]),
                        sp.Matrix([[v["Ixx"], v["Ixy"], v["Ixz"]],
                                   [v["Ixy"], v["Iyy"], v["Iyz"]],
                                   [v["Ixz"], v["Iyz"], v["Izz"]]])))
    return tuple(out)
