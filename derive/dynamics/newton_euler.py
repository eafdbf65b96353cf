"""Recursive Newton-Euler inverse dynamics and the composite-rigid-body M, symbolically.

Everything of link i is expressed in its own frame {i}, about its origin o_i, so each
step uses only the link's local transform ^{i-1}T_i = (R_i, p_i), whose entries are
short in s_i, c_i and mostly zero for DH geometry: that is what makes these the
cheapest forms of tau and M (the base-frame Jacobians of eomgen.derive.dynamics.energy are longer).
eomgen.derive.model runs both on the joint-frame robot of eomgen.derive.dynamics.regroup, where every
joint turns about z through its frame's origin.

Joint i, in frame-{i} axes: unit axis u_i through the point A_i, with r_i = o_i - A_i.
  standard DH: the axis is z_{i-1} through o_{i-1}: u = (0, sin alpha, cos alpha),
               r = (a, d sin alpha, d cos alpha);
  modified DH: the axis is z_i through o_i: u = (0, 0, 1), r = 0.

Outward (gravity enters as the base acceleration vd_0 = -g), with Khalil's
U = [wd x] + [w x]^2, so that wd x p + w x (w x p) = U p for any vector p fixed in the
link (its six products w_j w_k are shared by every such p and by the force):
  w_i  = R^T w_{i-1} + qd u                                  (prismatic: no qd u)
  wd_i = R^T wd_{i-1} + qdd u + (R^T w_{i-1}) x qd u          (prismatic: R^T wd_{i-1})
       = R^T wd_{i-1} + qdd u + w_i x qd u
  a_i  = vd_{i-1} + U_{i-1} pA   the acceleration of A_i, frame-{i-1} axes, named
                                 (pA = p - R r; prismatic: the point o_i, pA = p)
  revolute:  vd_i = R^T a_i + U_i r
  prismatic: vd_i = R^T a_i + 2 w_i x qd u + qdd u
  the link's momentum rate, with h = m c and I about o_i (eomgen.derive.core.inertia, linear in them):
  F_i = m vd_i + U_i h,  N_i = I wd_i + w_i x (I w_i) + h x vd_i
  (numeric tables: F_i = m (vd_i + U_i c), N_i = Ic wd_i + w_i x (Ic w_i) + c x F_i with
  Ic about the centre of mass: the same wrench, fewer operations)
Inward (the wrench that links i..n need, about o_i, frame {i}):
  f_i = F_i + R_{i+1} f_{i+1}          (modified DH: R_{i+1} f_{i+1} named, used twice)
  n_i = N_i + R_{i+1} n_{i+1} + p_{i+1} x (R_{i+1} f_{i+1})
  tau_i = u . (n_i + r x f_i)   (revolute),   u . f_i   (prismatic)
plus motor inertia Jm G^2 qdd and friction.

CRBA: the composite inertia of links i..n about o_i (mass, first moment h, inertia
about o_i) is built inward; M_jj = S_j . (I^c_j S_j) with the joint's unit twist
S_j = [u; u x r] (revolute) or [0; u] (prismatic), and M_ij (i < j) the same wrench
carried inward to frame {i} and paired with S_i.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .. import symbols
from ..core.inertia import Body, carry, skew as _skew
from ..core.kinematics import cross, link_transform
from ..core.program import Program
from ..core.trig import pythagoras
from ..tables.robot import Robot

Z = sp.Matrix([0, 0, 1])


@dataclass(frozen=True)
class Joint:
    """Local data of joint/link i: ^{i-1}R_i (3x3) and ^{i-1}p_i (3x1, frame {i-1}),
    the axis u (3x1) and r = o_i - A (3x1) in frame {i}, and pA = A - o_{i-1} (3x1,
    frame {i-1}): o_{i-1} itself for standard DH, o_i for modified DH. r_parent: for
    standard DH, o_i - o_{i-1} in frame-{i} axes (= r, free of q_i's trigonometry),
    else None (modified DH's p is already free of it)."""

    R: sp.Matrix
    p: sp.Matrix
    u: sp.Matrix
    r: sp.Matrix
    pA: sp.Matrix
    revolute: bool
    r_parent: sp.Matrix | None


def joints(robot: Robot) -> tuple[Joint, ...]:
    """Each joint's local Joint data (frames, axis, offsets), base to tip."""
    q, _, _ = symbols.joint_symbols(robot.n)
    s, c = symbols.trig_atoms(robot.n)
    out = []
    for i, link in enumerate(robot.links):
        fr = link_transform(link, robot.convention, q[i], s[i], c[i])
        if robot.convention == "standard":
            sa, ca = sp.sin(link.alpha), sp.cos(link.alpha)
            d = link.d if link.revolute else q[i] + link.d
            u, r = sp.Matrix([0, sa, ca]), sp.Matrix([link.a, d * sa, d * ca])
            pA = sp.zeros(3, 1)
        else:
            u, r, pA = Z, sp.zeros(3, 1), fr.p
        out.append(Joint(fr.R, fr.p, u, r, pA, link.revolute,
                         r if robot.convention == "standard" else None))
    return tuple(out)


def transport(jt: Joint, n: sp.Matrix, f: sp.Matrix, program: Program | None = None,
              name: str = "") -> tuple[sp.Matrix, sp.Matrix]:
    """A wrench (n about o_i, f; frame {i} axes) as the same wrench about o_{i-1} in
    frame-{i-1} axes; jt is joint i. With a `program`, the rotated force of modified DH
    is named `name` there: the moment's p x (R f) reuses it instead of expanding."""
    if jt.r_parent is not None:       # standard DH: cross in frame {i}, then rotate
        return jt.R * (n + cross(jt.r_parent, f)), jt.R * f
    f_par = jt.R * f
    if program is not None:
        f_par = program.bind_matrix(name, sp.expand(f_par))
    return jt.R * n + cross(jt.p, f_par), f_par


def velocities(robot: Robot, program: Program, name: str = "_w") -> tuple[sp.Matrix, ...]:
    """Angular velocity w_i of each link in frame {i} (3x1), named {name}{i}_{r}."""
    _, qd, _ = symbols.joint_symbols(robot.n)
    w = sp.zeros(3, 1)
    out = []
    for i, jt in enumerate(joints(robot)):
        w = jt.R.T * w + (qd[i] * jt.u if jt.revolute else sp.zeros(3, 1))
        w = program.bind_matrix(f"{name}{i + 1}", w)
        out.append(w)
    return tuple(out)


def rnea(robot: Robot, program: Program, w: tuple[sp.Matrix, ...], qdd, tag: str,
         bodies: tuple[Body, ...], gravity: bool = True) -> sp.Matrix:
    """Joint torques (n, 1) at angular velocities `w` (from `velocities`) and
    accelerations `qdd` (symbols or zeros), for the links' `bodies` (eomgen.derive.core.inertia),
    rigid bodies only (no motors, no friction).

    Intermediates are named _{tag}_wd{i}_{r}, _{tag}_U{i}_{rc}, _{tag}_aA{i}_{r},
    _{tag}_vd{i}_{r}, _{tag}_f{i}_{r}, ..."""
    n = robot.n
    _, qd, _ = symbols.joint_symbols(n)
    js = joints(robot)
    zero = sp.zeros(3, 1)
    wd_prev = zero
    U_prev = sp.zeros(3, 3)
    vd_prev = -sp.Matrix(robot.gravity) if gravity else zero
    F, N = [], []
    for i, jt in enumerate(js):
        Rt = jt.R.T
        # the acceleration of the point A_i of the joint axis, frame-{i-1} axes, is
        # vd_{i-1} + U_{i-1} (A_i - o_{i-1}), with U = [wd x] + [w x]^2 (Khalil's
        # customized Newton-Euler): U is shared with the link's force
        pA = jt.pA if jt.revolute else jt.p
        aA = vd_prev + U_prev * pA
        if any(e != 0 for e in pA):
            aA = program.bind_matrix(f"_{tag}_aA{i + 1}", sp.expand(aA))
        if jt.revolute:
            # (R^T w_{i-1}) x qd u = w_i x qd u, since u x u = 0: reuses w_i
            wd = Rt * wd_prev + qdd[i] * jt.u + cross(w[i], qd[i] * jt.u)
        else:
            wd = Rt * wd_prev
        wd = program.bind_matrix(f"_{tag}_wd{i + 1}", sp.expand(wd))
        W = _skew(w[i])
        U = program.bind_matrix(f"_{tag}_U{i + 1}", sp.expand(_skew(wd) + W * W))
        if jt.revolute:
            vd = Rt * aA + U * jt.r
        else:
            vd = Rt * aA + 2 * cross(w[i], qd[i] * jt.u) + qdd[i] * jt.u
        vd = program.bind_matrix(f"_{tag}_vd{i + 1}", sp.expand(vd))
        b = bodies[i]
        # the link's momentum rate about o_i: force and moment
        if b.c is None:
            # symbolic parameters: I w is named, whose expansion would cost more
            Iw = program.bind_matrix(f"_{tag}_Iw{i + 1}", b.I * w[i])
            F_i = b.m * vd + U * b.h
            F_i = program.bind_matrix(f"_{tag}_F{i + 1}", sp.expand(F_i))
            N_i = b.I * wd + cross(w[i], Iw) + cross(b.h, vd)
        else:   # numeric: about the centre of mass, then moved to o_i (fewer operations)
            F_i = b.m * (vd + U * b.c)
            F_i = program.bind_matrix(f"_{tag}_F{i + 1}", sp.expand(F_i))
            N_i = b.Ic * wd + cross(w[i], b.Ic * w[i]) + cross(b.c, F_i)
        F.append(F_i)
        N.append(program.bind_matrix(f"_{tag}_N{i + 1}", sp.expand(N_i)))
        wd_prev, vd_prev, U_prev = wd, vd, U
    tau = [sp.S.Zero] * n
    f_next, n_next = zero, zero
    for i in reversed(range(n)):
        if i + 1 < n:
            n_par, f_par = transport(js[i + 1], n_next, f_next, program, f"_{tag}_fp{i + 1}")
            f, m = F[i] + f_par, N[i] + n_par
        else:
            f, m = F[i], N[i]
        f = program.bind_matrix(f"_{tag}_f{i + 1}", sp.expand(f))
        m = program.bind_matrix(f"_{tag}_n{i + 1}", sp.expand(m))
        jt = js[i]
        tau[i] = jt.u.dot(m + cross(jt.r, f)) if jt.revolute else jt.u.dot(f)
        f_next, n_next = f, m
    return sp.Matrix(tau)


def crba(robot: Robot, program: Program, bodies: tuple[Body, ...]) -> sp.Matrix:
    """Generalized inertia matrix (n, n) by composite rigid bodies of the links'
    `bodies` (eomgen.derive.core.inertia), motor inertia included; the upper triangle is named
    _M{j}_{k} in `program`."""
    n = robot.n
    js = joints(robot)
    links = robot.links
    # composite spatial inertia of links i..n about o_i, frame {i}: mass, h, I
    comp = [[b.m, b.h, b.I] for b in bodies]
    for i in reversed(range(n - 1)):
        m, h, I = comp[i + 1]
        jt = js[i + 1]
        # links i+1..n rotated into frame {i} and about o_i (parallel-axis theorem)
        moved = carry(Body(m, h, I), jt.R, jt.p, program, f"c{i + 2}", diagonal=False)
        comp[i][0] = program.bind(f"_mc{i + 1}", comp[i][0] + m)
        comp[i][1] = program.bind_matrix(f"_hc{i + 1}", sp.expand(comp[i][1] + moved.h))
        # s² + c² = 1: a link symmetric about its axis leaves I (s² + c²) here
        I_new = sp.expand(comp[i][2] + moved.I).applyfunc(pythagoras)
        comp[i][2] = _bind_symmetric(program, f"_Ic{i + 1}", I_new)

    def unit_twist(jt):
        if jt.revolute:
            return jt.u, cross(jt.u, jt.r)
        return sp.zeros(3, 1), jt.u

    M = sp.zeros(n, n)
    for j in range(n):
        m, h, I = comp[j]
        ws, vs = unit_twist(js[j])
        nn = I * ws + cross(h, vs)           # angular momentum about o_j
        ff = m * vs + cross(ws, h)           # linear momentum
        nn = program.bind_matrix(f"_Sn{j + 1}_{j + 1}", sp.expand(nn))
        ff = program.bind_matrix(f"_Sf{j + 1}_{j + 1}", sp.expand(ff))
        M[j, j] = ws.dot(nn) + vs.dot(ff) + links[j].motor_inertia * links[j].gear_ratio ** 2
        for i in reversed(range(j)):
            nn, ff = transport(js[i + 1], nn, ff)
            ff = program.bind_matrix(f"_Sf{j + 1}_{i + 1}", sp.expand(ff))
            nn = program.bind_matrix(f"_Sn{j + 1}_{i + 1}", sp.expand(nn))
            wi, vi = unit_twist(js[i])
            M[i, j] = wi.dot(nn) + vi.dot(ff)
    for j in range(n):
        for k in range(j, n):
            M[j, k] = program.bind(f"_M{j + 1}_{k + 1}", M[j, k])
        for k in range(j):
            M[j, k] = M[k, j]
    return M


def _bind_symmetric(program: Program, name: str, m: sp.Matrix) -> sp.Matrix:
    out = sp.zeros(3, 3)
    for r in range(3):
        for c in range(r, 3):
            out[r, c] = out[c, r] = program.bind(f"{name}_{r}{c}", m[r, c])
    return out
