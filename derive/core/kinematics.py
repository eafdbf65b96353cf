"""Link frames, forward kinematics and geometric Jacobians of a DH chain.

Frames are expressed in the base frame {0}, as polynomials in the trigonometric
atoms s_i = sin(q_i), c_i = cos(q_i) of the revolute joints (eomgen.derive.symbols). `fk` and
`jacobian` refer to the tool frame in the world: the table's `base` places {0} in the
world and its `tool` the tool frame in {n} (both the identity by default).

Standard DH:  ^{i-1}T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); joint i moves about
              or along z_{i-1}, through the origin of frame {i-1}.
Modified DH:  ^{i-1}T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i); joint i
              moves about or along z_i, through the origin of frame {i}.
Revolute: theta_i = q_i + theta; prismatic: d_i = q_i + d.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .. import symbols
from ..tables.robot import Link, Robot
from .program import Program


@dataclass(frozen=True)
class Frame:
    """Orientation R (3x3) and origin p (3x1) of a frame, in base-frame axes."""

    R: sp.Matrix
    p: sp.Matrix

    def transform(self) -> sp.Matrix:
        """The homogeneous transform ^0T, 4x4."""
        return sp.Matrix(sp.BlockMatrix([[self.R, self.p],
                                         [sp.zeros(1, 3), sp.ones(1, 1)]]))


@dataclass(frozen=True)
class Chain:
    """The kinematics of a robot: frames {0}..{n}, the joint axes, the mass centres.

    axes[j] = (e_j, o_j): unit vector (3x1) and a point (3x1) of joint j's axis,
    base-frame axes, j = 0..n-1. coms[i] = centre of mass of link i+1 (3x1, base frame).
    Entries are symbols of `program` (e.g. _R3_01, _p3_2, _pc3_0) or small expressions.
    """

    robot: Robot
    frames: tuple[Frame, ...]
    axes: tuple[tuple[sp.Matrix, sp.Matrix], ...]
    coms: tuple[sp.Matrix, ...]
    program: Program

    @property
    def n(self) -> int:
        return self.robot.n


def _cos_sin(angle: sp.Expr, s: sp.Expr | None, c: sp.Expr | None) -> tuple[sp.Expr, sp.Expr]:
    """cos and sin of (q + angle), or of angle when the joint does not rotate."""
    ca, sa = sp.cos(angle), sp.sin(angle)
    if s is None:
        return ca, sa
    return sp.expand(c * ca - s * sa), sp.expand(s * ca + c * sa)


def link_transform(link: Link, convention: str, q: sp.Symbol,
                   s: sp.Symbol, c: sp.Symbol) -> Frame:
    """^{i-1}T_i of one link as a Frame in frame-{i-1} axes."""
    if link.origin is not None:         # a constant transform, then the motion about/along z
        R0, p0 = link.origin_frame()
        if link.revolute:
            return Frame(R0 * sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]]), p0)
        return Frame(R0, p0 + R0[:, 2] * q)
    if link.revolute:
        ct, st = _cos_sin(link.theta, s, c)
        d = link.d
    else:
        ct, st = _cos_sin(link.theta, None, None)
        d = q + link.d
    ca, sa = sp.cos(link.alpha), sp.sin(link.alpha)
    a = link.a
    if convention == "standard":
        R = sp.Matrix([[ct, -st * ca, st * sa],
                       [st, ct * ca, -ct * sa],
                       [0, sa, ca]])
        p = sp.Matrix([a * ct, a * st, d])
    else:
        R = sp.Matrix([[ct, -st, 0],
                       [st * ca, ct * ca, -sa],
                       [st * sa, ct * sa, ca]])
        p = sp.Matrix([a, -sa * d, ca * d])
    return Frame(R, p)


def chain(robot: Robot, program: Program | None = None) -> Chain:
    """Frames {0}..{n} in the base frame, joint axes and mass centres, each entry
    named in `program` (a new one unless given)."""
    program = program if program is not None else Program()
    n = robot.n
    q, _, _ = symbols.joint_symbols(n)
    s, c = symbols.trig_atoms(n)
    frames = [Frame(sp.eye(3), sp.zeros(3, 1))]
    for i, link in enumerate(robot.links):
        local = link_transform(link, robot.convention, q[i], s[i], c[i])
        prev = frames[-1]
        frames.append(Frame(program.bind_matrix(f"_R{i + 1}", prev.R * local.R),
                            program.bind_matrix(f"_p{i + 1}", prev.p + prev.R * local.p)))
    # Standard: joint j turns about z_{j-1}; modified: about z_j (frames index 0..n).
    offset = 0 if robot.convention == "standard" else 1
    axes = tuple((frames[j + offset].R[:, 2], frames[j + offset].p) for j in range(n))
    coms = tuple(program.bind_matrix(f"_pc{i}", frames[i].p + frames[i].R
                                     * sp.Matrix(robot.links[i - 1].com))
                 for i in range(1, n + 1))
    return Chain(robot, tuple(frames), axes, coms, program)


def cross(u: sp.Matrix, v: sp.Matrix) -> sp.Matrix:
    """u x v for 3x1 SymPy matrices."""
    return sp.Matrix([u[1] * v[2] - u[2] * v[1],
                      u[2] * v[0] - u[0] * v[2],
                      u[0] * v[1] - u[1] * v[0]])


def point_jacobian(ch: Chain, link: int, x: sp.Matrix) -> sp.Matrix:
    """Geometric Jacobian, 6 x n, rows [omega; v], base-frame axes, of the point x
    (3x1, base frame) carried by link `link` (1-based; joints 1..link move it).

    Column j: [e_j; e_j x (x - o_j)] for a revolute joint, [0; e_j] for a prismatic
    one, zero for joints beyond the link.
    """
    J = sp.zeros(6, ch.n)
    for j in range(link):
        e, o = ch.axes[j]
        if ch.robot.links[j].revolute:
            J[0:3, j] = e
            J[3:6, j] = cross(e, x - o)
        else:
            J[3:6, j] = e
    return J


def _identity(placement) -> bool:
    return all(v == 0 for part in placement for v in part)


def tool_frame(ch: Chain) -> Frame:
    """The tool frame (frame {n} when the table has no `tool`), in the base frame {0}."""
    last = ch.frames[-1]
    if _identity(ch.robot.tool):
        return last
    T = ch.robot.tool_transform()
    return Frame(last.R * T[:3, :3], last.p + last.R * T[:3, 3])


def fk(ch: Chain) -> sp.Matrix:
    """Pose of the tool frame in the world, 4x4: ^W T_0 ^0 T_n ^n T_tool (base and tool
    from the table; frame {n} in frame {0} without them)."""
    pose = tool_frame(ch).transform()
    return pose if _identity(ch.robot.base) else ch.robot.base_transform() * pose


def jacobian(ch: Chain) -> sp.Matrix:
    """Geometric Jacobian of the tool frame's origin (frame {n}'s without a tool), 6 x n,
    rows [omega; v], in world axes (the base frame's without a base)."""
    J = point_jacobian(ch, ch.n, tool_frame(ch).p)
    if _identity(ch.robot.base):
        return J
    R = ch.robot.base_transform()[:3, :3]
    return sp.Matrix.vstack(R * J[:3, :], R * J[3:, :])


def com_position(ch: Chain, i: int) -> sp.Matrix:
    """Centre of mass of link i (1-based), 3x1, base frame."""
    return ch.coms[i - 1]
