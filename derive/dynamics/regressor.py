"""The inertial-parameter regressor and the base parameters, for identification.

The joint torques are linear in the parameters: tau = Y(q, qd, qdd) pi. Per link i, pi
holds the ten barycentric parameters of eomgen.derive.core.inertia about the origin of frame {i},
in frame-{i} axes, in the order

    m_i, mx_i, my_i, mz_i, Ixx_i, Ixy_i, Ixz_i, Iyy_i, Iyz_i, Izz_i

(mx = m c_x etc.; Ixx..Izz the inertia tensor about o_i, I_c - m [c x]^2), then, when
the table has them, per link the motor inertia Jm_i (column G_i^2 qdd_i), viscous
friction B_i (column G_i^2 qd_i) and Coulomb friction Tcp_i, Tcn_i (columns |G_i| for
qd_i > 0 and for qd_i < 0). Y is the derivative of the symbolic-inertia Newton-Euler
tau by each parameter, taken over the straight-line program (forward mode).

Base parameters (Gautier's numerical method, as SymPyBotics): Y is evaluated at seeded
random states and stacked into W; a QR decomposition of W marks column k dependent when
|R_kk| is below a tolerance relative to the largest. The independent columns form the
base regressor Y_b; the others are combinations W_d = W_b beta, so that
Y pi = Y_b pi_b with pi_b = pi_independent + beta pi_dependent. b is the numerical rank
of W.

Torques on the base parameters (`base_inverse_dynamics`): since Y pi depends on pi only
through pi_b, tau(q, qd, qdd, pi_b) is Newton-Euler on the parameters pi_independent = pi_b
and pi_dependent = 0. Run on the regrouped parameters in the joint frames (Khalil and
Kleinfinger's customized Newton-Euler, eomgen.derive.dynamics.regroup), every term of a zero
parameter drops out: 639 operations for the Puma 560 with its motors and friction, against
1087 for Y_b alone and 658 for tau on the 60 parameters of --symbolic-inertia.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .. import symbols
from ..core import inertia
from ..core.calculus import Derivative
from ..core.evaluate import Evaluator, state_values
from ..core.program import Program
from ..errors import TableError
from ..tables.robot import Robot
from . import newton_euler, regroup

RANK_TOL = 1e-8          # |R_kk| / max |R_jj| below this: a dependent column
STATES = 24              # random states stacked for the rank


@dataclass(frozen=True)
class Regressor:
    """Y (n x p) with its parameters' names and table values; the base set: indices of
    the independent columns, names of the combinations and their values."""

    Y: sp.Matrix
    names: tuple[str, ...]
    values: tuple[float, ...]
    base_index: tuple[int, ...]
    base_names: tuple[str, ...]
    base_values: tuple[float, ...]
    # with base_inverse_dynamics: tau (n x 1) in the symbols of the base parameters
    tau_base: sp.Matrix | None = None
    base_symbols: tuple[sp.Symbol, ...] = ()

    @property
    def Yb(self) -> sp.Matrix:
        return self.Y[:, list(self.base_index)]


def _drive_columns(robot: Robot):
    """(name, value, column (n x 1)) of the motor and friction parameters the table has."""
    n = robot.n
    _, qd, qdd = symbols.joint_symbols(n)
    links = robot.links
    out = []

    def col(i, e):
        c = sp.zeros(n, 1)
        c[i] = e
        return c
    if any(link.motor_inertia != 0 for link in links):
        out += [(f"Jm{i + 1}", link.motor_inertia, col(i, link.gear_ratio ** 2 * qdd[i]))
                for i, link in enumerate(links)]
    if any(link.viscous != 0 for link in links):
        out += [(f"B{i + 1}", link.viscous, col(i, link.gear_ratio ** 2 * qd[i]))
                for i, link in enumerate(links)]
    if any(link.coulomb != (0, 0) for link in links):
        for i, link in enumerate(links):
            g = sp.Abs(link.gear_ratio)
            out.append((f"Tcp{i + 1}", link.coulomb[0],
                        col(i, sp.Piecewise((g, qd[i] > 0), (0, True)))))
            out.append((f"Tcn{i + 1}", link.coulomb[1],
                        col(i, sp.Piecewise((g, qd[i] < 0), (0, True)))))
    return out


def regressor(robot: Robot, program: Program, w) -> Regressor:
    """The regressor of `robot` (numeric table), its intermediates in `program`; `w`
    are the link angular velocities (newton_euler.velocities) of that program."""
    if robot.params:
        raise TableError(f"{robot.file}: --regressor needs a numeric table; it has symbols "
                         f"({', '.join(robot.params)})")
    _, _, qdd = symbols.joint_symbols(robot.n)
    bodies, syms = inertia.symbolic(robot)
    tau = newton_euler.rnea(robot, program, w, qdd, "rg", bodies)
    columns = []
    for k, s in enumerate(syms):
        d = Derivative({s: sp.S.One}, program, f"y{k + 1}")
        columns.append(d.matrix(tau))
    names = list(inertia.parameter_names(robot))
    table = inertia.values(robot)
    values = [table[p] for p in names]
    for name, value, column in _drive_columns(robot):
        names.append(name)
        values.append(float(value))
        columns.append(column)
    Y = sp.Matrix.hstack(*columns)
    index, base_names, base_values = _base(robot, program, Y, names, np.array(values))
    return Regressor(Y, tuple(names), tuple(values), index, base_names, base_values)


def _states(robot: Robot, count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.array([rng.uniform(*(link.limits or ((-np.pi, np.pi) if link.revolute else (0, 1))))
                      for link in robot.links], float)
        yield q, rng.uniform(-2, 2, robot.n), rng.uniform(-2, 2, robot.n)


def stacked(robot: Robot, program: Program, Y: sp.Matrix, count: int = STATES, seed: int = 0):
    """Y evaluated at `count` seeded random states, stacked: (count n) x p."""
    rows = []
    for q, qd, qdd in _states(robot, count, seed):
        values = state_values(robot.n, q, qd, qdd)
        rows.append(np.array(Evaluator(values, program.definitions).matrix(Y), float))
    return np.vstack(rows)


def _priority(name: str) -> int:
    kind = name.rstrip("0123456789")
    if kind.startswith("I"):
        return 0
    return {"mx": 1, "my": 1, "mz": 1, "m": 2}.get(kind, 3)


def _base(robot, program, Y, names, values):
    W = stacked(robot, program, Y)
    # unit columns first: motor columns carry G^2 (10^4 for the Puma), which would
    # otherwise decide the tolerance; all-zero columns (parameters with no effect) are
    # dependent outright
    norms = np.linalg.norm(W, axis=0)
    used = norms > RANK_TOL * norms.max()
    # QR keeps the earliest independent columns: inertia tensors first, then first
    # moments, then masses, then motors and friction, so that, as in the classical
    # regrouping, masses and first moments are the ones folded into others
    order = sorted(np.flatnonzero(used), key=lambda k: (_priority(names[k]), k))
    Wn = W[:, order] / norms[order]
    _, R = np.linalg.qr(Wn)
    diag = np.abs(np.diag(R))
    independent = np.zeros(W.shape[1], bool)
    independent[np.array(order)[diag > RANK_TOL]] = True
    index = tuple(int(k) for k in np.flatnonzero(independent))
    dependent = np.flatnonzero(~independent)
    if len(dependent):
        Wb, Wd = W[:, index] / norms[list(index)], W[:, dependent]
        scaled = np.linalg.lstsq(Wb, Wd / np.where(norms[dependent] > 0, norms[dependent], 1),
                                 rcond=None)[0]
        scaled[np.abs(scaled) < 1e-8] = 0.0          # round-off, not a dependency
        beta = scaled / norms[list(index)][:, None] * np.where(norms[dependent] > 0,
                                                                norms[dependent], 0)[None, :]
    else:
        beta = np.zeros((len(index), 0))
    base_names, base_values = [], []
    for row, k in enumerate(index):
        terms = [names[k]]
        for col, j in enumerate(dependent):
            b = beta[row, col]
            if b != 0.0:
                coef = f"{b:.6g}"
                if coef == "1":
                    terms.append(f"+ {names[j]}")
                elif coef == "-1":
                    terms.append(f"- {names[j]}")
                else:
                    terms.append(f"{'-' if b < 0 else '+'} {abs(b):.6g}*{names[j]}")
        base_names.append(" ".join(terms))
        base_values.append(float(values[k] + beta[row] @ values[dependent]))
    return index, tuple(base_names), tuple(base_values)


def base_inverse_dynamics(robot: Robot, program: Program, wj, reg: Regressor) -> Regressor:
    """`reg` with tau_base: the joint torques (n x 1) as a function of the base
    parameters, symbols _pb1, ..., _pbb (reg.base_symbols, in the order of
    reg.base_names), by Newton-Euler on the regrouped parameters in the joint frames of
    `robot` (`wj`: their angular velocities, newton_euler.velocities of
    regroup.joint_frame_robot(robot) in `program`), motors and friction from their
    regressor columns. Equals reg.Yb @ pi_b for every pi_b."""
    n = robot.n
    _, _, qdd = symbols.joint_symbols(n)
    base = tuple(sp.Symbol(f"_pb{k + 1}", real=True) for k in range(len(reg.base_index)))
    by_column = dict(zip(reg.base_index, base))
    rigid = 10 * n
    raw = [by_column.get(k, sp.S.Zero) for k in range(rigid)]
    bodies = []
    for i in range(n):
        m, hx, hy, hz, xx, xy, xz, yy, yz, zz = raw[10 * i: 10 * i + 10]
        bodies.append(inertia.Body(m, sp.Matrix([hx, hy, hz]),
                                   sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])))
    jrobot = regroup.joint_frame_robot(robot)
    jbodies = regroup.regroup(robot, tuple(bodies), program, prefix="b")
    tau = newton_euler.rnea(jrobot, program, wj, qdd, "bp", jbodies)
    for k, (_, _, column) in enumerate(_drive_columns(robot), rigid):
        if k in by_column:
            tau += by_column[k] * column
    return dataclasses.replace(reg, tau_base=tau, base_symbols=base)
