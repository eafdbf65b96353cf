"""The Euler-Lagrange terms of a serial manipulator.

    tau = M(q) qdd + Mdot qd - dT/dq + dV/dq + tau_friction
        = M(q) qdd + C(q, qd) qd + g(q) + tau_friction

Derivatives are taken with the memoized chain-rule operator of derive.calculus on the
shared graph of M, never on expanded expressions and never with `simplify`:
  dM/dq_k  once per joint; Mdot = d/dt M in forward mode along the motion (the same
  value as sum_k qd_k dM/dq_k, in fewer operations); (dT/dq)_k = 1/2 qd^T dM/dq_k qd;
  C_kj = sum_i Gamma_ijk qd_i with the Christoffel symbols
  Gamma_ijk = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k),
so that Mdot - 2C is skew-symmetric and C qd = Mdot qd - dT/dq.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import inertia, newton_euler, regroup, symbols
from .calculus import Derivative
from .energy import kinetic_energy, mass_matrix, potential_energy
from .kinematics import Chain, chain, fk, jacobian
from .program import Program
from .robot import Robot


@dataclass(frozen=True)
class Model:
    """Every symbolic quantity of a robot, in the atoms q, qd, qdd, s, c and params.

    fk (4, 4) pose of frame {n} in {0}; jacobian, jacobian_dot (6, n), rows [omega; v],
    base axes; M, Mdot, C (n, n) joint space; dTdq, dVdq, friction, tau (n, 1); T, V scalars.
    rnea_tau, rnea_nonlinear (n, 1): the same tau and tau(qdd = 0) by recursive
    Newton-Euler (derive.newton_euler) in the joint frames, on the regrouped parameters
    with symbolic inertia (derive.regroup), motors and friction included: fewer
    operations.
    eom_M, eom_nonlinear, eom_tau: M, tau(qdd = 0) and tau as written by `method`
    (METHODS), which the generated M, nonlinear_effects and inverse_dynamics compute.
    """

    robot: Robot
    chain: Chain
    program: Program
    fk: sp.Matrix
    jacobian: sp.Matrix
    jacobian_dot: sp.Matrix
    M: sp.Matrix
    Mdot: sp.Matrix
    dTdq: sp.Matrix
    dVdq: sp.Matrix
    C: sp.Matrix
    friction: sp.Matrix
    T: sp.Expr
    V: sp.Expr
    rnea_tau: sp.Matrix
    rnea_nonlinear: sp.Matrix
    param_symbols: tuple[sp.Symbol, ...] = ()
    method: str = "newton-euler"
    eom_M: sp.Matrix | None = None
    eom_nonlinear: sp.Matrix | None = None
    eom_tau: sp.Matrix | None = None
    noc: object = None   # derive.noc.NOC with method "noc": T, Tdot, the dyads, C
    regressor: object = None   # derive.regressor.Regressor when asked for

    @property
    def param_names(self) -> tuple[str, ...]:
        """The names of the generated functions' `params`, in order: the table's
        symbols, then (with symbolic inertia) m1, mx1, ..., Izz1, m2, ..."""
        return tuple(s.name for s in self.param_symbols)

    @property
    def nonlinear_effects(self) -> sp.Matrix:
        """tau at qdd = 0: Mdot qd - dT/dq + dV/dq + friction, (n, 1)."""
        qd = sp.Matrix(symbols.joint_symbols(self.robot.n)[1])
        return self.Mdot * qd - self.dTdq + self.dVdq + self.friction

    @property
    def tau(self) -> sp.Matrix:
        """Inverse dynamics, (n, 1)."""
        qdd = sp.Matrix(symbols.joint_symbols(self.robot.n)[2])
        return self.M * qdd + self.nonlinear_effects


def partials(robot: Robot, program: Program) -> list[Derivative]:
    """d/dq_k for each joint, acting on expressions in the trigonometric atoms and the
    intermediates of `program` (derivatives named <symbol>_q<k>)."""
    q, _, _ = symbols.joint_symbols(robot.n)
    s, c = symbols.trig_atoms(robot.n)
    return [Derivative({s[k]: c[k], c[k]: -s[k]} if link.revolute else {q[k]: sp.S.One},
                       program, f"q{k + 1}")
            for k, link in enumerate(robot.links)]


def time_derivative(robot: Robot, program: Program) -> Derivative:
    """d/dt along the motion, acting on expressions in q (prismatic), s, c and the
    intermediates of `program` (derivatives named <symbol>_t)."""
    q, qd, _ = symbols.joint_symbols(robot.n)
    s, c = symbols.trig_atoms(robot.n)
    rules = {}
    for k, link in enumerate(robot.links):
        if link.revolute:
            rules[s[k]] = c[k] * qd[k]
            rules[c[k]] = -s[k] * qd[k]
        else:
            rules[q[k]] = qd[k]
    return Derivative(rules, program, "t")


def friction(robot: Robot) -> sp.Matrix:
    """Joint friction torque, (n, 1): G^2 B qd + |G| Tc(sign qd), Tc = Tc+ for qd > 0,
    Tc- for qd < 0, 0 at rest (the Robotics Toolbox's model, referred to the joint)."""
    _, qd, _ = symbols.joint_symbols(robot.n)
    out = []
    for v, link in zip(qd, robot.links):
        G = link.gear_ratio
        tp, tn = link.coulomb
        f = G ** 2 * link.viscous * v
        if tp != 0 or tn != 0:    # |G| inside the branches: no multiplication at run time
            g = sp.Abs(G)
            f += sp.Piecewise((g * tp, v > 0), (g * tn, v < 0), (0, True))
        out.append(f)
    return sp.Matrix(out)


METHODS = ("newton-euler", "lagrange", "noc")


def euler_lagrange(robot: Robot, mass: str = "crba", symbolic_inertia: bool = False,
                   progress=None, method: str = "newton-euler", regressor: bool = False) -> Model:
    """Derive every quantity of `Model` for `robot`.

    mass: "crba" builds M by composite rigid bodies in the joint frames (derive.regroup;
    fewest operations),
    "jacobian" from the base-frame link Jacobians (derive.energy); both are tested equal.
    symbolic_inertia: the ten inertial parameters of each link become symbols
    (derive.inertia), appended to the table's in `Model.param_symbols`; needs "crba".
    progress: called with a short stage name as each stage ends.
    method: how the generated M, nonlinear_effects and inverse_dynamics are written:
      "newton-euler" (the default, fewest operations): CRBA M, recursive Newton-Euler;
      "lagrange": M from the link Jacobians, tau = M qdd + Mdot qd - dT/dq + dV/dq + f;
      "noc": the natural orthogonal complement (derive.noc), M = T^T MM T,
             tau = M qdd + T^T (MM Tdot + WW MM T) qd - gamma + f.
    All three give the same numbers (tested); the other terms do not depend on it.
    regressor: also derive the inertial-parameter regressor and the base parameters
    (derive.regressor), for a numeric table.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if symbolic_inertia and method != "newton-euler":
        raise ValueError(f"method {method!r}: symbolic inertia needs method 'newton-euler'")
    progress = progress or (lambda stage: None)
    n = robot.n
    _, qd, qdd = symbols.joint_symbols(n)
    program = Program()
    ch = chain(robot, program)
    params = robot.param_symbols
    if symbolic_inertia:
        bodies, extra = inertia.symbolic(robot)
        params = params + extra
    else:
        bodies = inertia.numeric(robot)
    progress("frames")
    # CRBA and Newton-Euler run in the joint frames (derive.regroup), with symbolic
    # inertia on the regrouped parameters: the same M and tau in fewer operations
    jrobot = regroup.joint_frame_robot(robot)
    if symbolic_inertia:
        jbodies = regroup.regroup(robot, bodies, program)
    else:
        jbodies = regroup.numeric_in_joint_frames(robot, bodies)
    if mass == "crba":
        M = newton_euler.crba(jrobot, program, jbodies)
    elif mass == "jacobian" and not symbolic_inertia:
        M = mass_matrix(ch)
    else:
        raise ValueError(f"mass: expected 'crba' or 'jacobian' (numeric inertia only), got {mass!r}")
    progress("M")
    dq = partials(robot, program)
    dM = [d.matrix(M) for d in dq]
    ddt = time_derivative(robot, program)
    Mdot = ddt.matrix(M)   # forward mode along the motion: cheaper than sum_k qd_k dM/dq_k
    v = sp.Matrix(qd)
    dTdq = sp.Matrix([(v.T * dM[k] * v)[0, 0] / 2 for k in range(n)])
    progress("dM/dq")
    V = potential_energy(ch, bodies)
    dVdq = sp.Matrix([d(V) for d in dq])
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sp.Add(*[(dM[i][k, j] + dM[j][k, i] - dM[k][i, j]) * qd[i]
                               for i in range(n)]) / 2
    progress("Mdot, dT/dq, dV/dq, C")
    J = jacobian(ch)
    Jdot = ddt.matrix(J)
    fr = friction(robot)
    w = newton_euler.velocities(robot, program)
    motors = sp.Matrix([link.motor_inertia * link.gear_ratio ** 2 * a
                        for link, a in zip(robot.links, qdd)])
    wj = w if jrobot is robot else newton_euler.velocities(jrobot, program, "_wJ")
    rnea_tau = newton_euler.rnea(jrobot, program, wj, qdd, "id", jbodies) + motors + fr
    rnea_nonlinear = newton_euler.rnea(jrobot, program, wj, [0] * n, "h", jbodies) + fr
    progress("Newton-Euler")
    if method == "newton-euler":
        eom = (M, rnea_nonlinear, rnea_tau, None)
    elif method == "lagrange":
        eom = (*_lagrange_terms(robot, ch, dq, ddt, dVdq, fr), None)
    else:
        eom = _noc_terms(robot, ch, ddt, fr)
    progress(f"M and tau by {method}")
    reg = None
    if regressor:
        from .regressor import regressor as derive_regressor
        reg = derive_regressor(robot, program, w)
        progress("regressor and base parameters")
    return Model(robot=robot, chain=ch, program=program, fk=fk(ch), jacobian=J, jacobian_dot=Jdot, M=M,
                 Mdot=Mdot, dTdq=dTdq, dVdq=dVdq, C=C, friction=fr,
                 T=kinetic_energy(M, qd), V=V, rnea_tau=rnea_tau, rnea_nonlinear=rnea_nonlinear,
                 param_symbols=params, method=method, eom_M=eom[0], eom_nonlinear=eom[1],
                 eom_tau=eom[2], noc=eom[3], regressor=reg)


def _lagrange_terms(robot: Robot, ch: Chain, dq: list[Derivative], ddt: Derivative,
                    dVdq: sp.Matrix, fr: sp.Matrix):
    """(M, tau(qdd = 0), tau) in the Lagrange form with M from the link Jacobians."""
    n = robot.n
    _, qd, qdd = symbols.joint_symbols(n)
    v = sp.Matrix(qd)
    ML = mass_matrix(ch, name="_ML")
    dTdq = sp.Matrix([(v.T * d.matrix(ML) * v)[0, 0] / 2 for d in dq])
    nonlinear = ddt.matrix(ML) * v - dTdq + dVdq + fr
    return ML, nonlinear, ML * sp.Matrix(qdd) + nonlinear


def _noc_terms(robot: Robot, ch: Chain, ddt: Derivative, fr: sp.Matrix):
    """(M, tau(qdd = 0), tau, the NOC) by the natural orthogonal complement (derive.noc)."""
    from .noc import natural_orthogonal_complement
    _, _, qdd = symbols.joint_symbols(robot.n)
    noc = natural_orthogonal_complement(ch, ddt)
    nonlinear = noc.Cqd - noc.gamma + fr      # delta = -friction
    return noc.M, nonlinear, noc.M * sp.Matrix(qdd) + nonlinear, noc
