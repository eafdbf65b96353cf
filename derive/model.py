"""The one entry to every formulation: a Robot becomes a Model of symbolic quantities.

`derive_model(robot, method=...)` builds the frames and Jacobians (eomgen.derive.core), the
mass matrix by composite rigid bodies, the Euler-Lagrange terms (eomgen.derive.dynamics.lagrange),
recursive Newton-Euler (eomgen.derive.dynamics.newton_euler) and, as `method` asks, M and tau
by Euler-Lagrange or the natural orthogonal complement (eomgen.derive.dynamics.noc); the
regressor (eomgen.derive.dynamics.regressor) when asked. Every later stage (export, verify,
analysis, present) reads a Model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import sympy as sp

from . import symbols
from .core import inertia
from .core.calculus import Derivative
from .core.evaluate import Evaluator, state_values
from .core.kinematics import Chain, chain, fk, jacobian
from .core.pivots import singular
from .core.program import Program
from .dynamics import lagrange, newton_euler, regroup
from .dynamics.energy import kinetic_energy, mass_matrix, rayleigh
from .tables.robot import Robot

if TYPE_CHECKING:                      # imported where they are derived, on demand
    from .dynamics.noc import NOC
    from .dynamics.regressor import Regressor


@dataclass(frozen=True)
class Forms:
    """The terms as the derivation writes them: expressions in the atoms q, qd, qdd, s, c
    and params and in the intermediates of the model's program (_Ic1_22, ...), which keep
    them small. Export, verification and the presentation compute with these; a user
    reads Model's attributes of the same names, written out.

    fk (4, 4) pose of the tool frame in the world (frame {n} in {0} without a base and a
    tool); jacobian, jacobian_dot (6, n), rows [omega; v], world axes, of its origin;
    M, Mdot, C (n, n) joint space; dTdq, dVdq, friction, tau (n, 1); T, V and Delta
    (Rayleigh's dissipation function, whose gradient by qd is the viscous part of
    friction) scalars.
    rnea_tau, rnea_nonlinear (n, 1): the same tau and tau(qdd = 0) by recursive
    Newton-Euler (eomgen.derive.dynamics.newton_euler) in the joint frames, on the
    regrouped parameters with symbolic inertia (eomgen.derive.dynamics.regroup), motors and
    friction included: fewer operations.
    eom_M, eom_nonlinear, eom_tau: M, tau(qdd = 0) and tau as written by `method`
    (METHODS), which the generated M, nonlinear_effects and inverse_dynamics compute.
    dtau_dq, dtau_dqd (n, n): d eom_tau / d q, d qd; dg_dq: d dVdq / d q; dh_dq: d
    eom_nonlinear / d q; dM_dq: n matrices d eom_M / d q_k (with derivatives=True).
    """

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
    eom_M: sp.Matrix
    eom_nonlinear: sp.Matrix
    eom_tau: sp.Matrix
    dtau_dq: sp.Matrix | None = None
    dtau_dqd: sp.Matrix | None = None
    dg_dq: sp.Matrix | None = None
    dh_dq: sp.Matrix | None = None
    dM_dq: tuple[sp.Matrix, ...] = ()
    Delta: sp.Expr = sp.S.Zero

    @property
    def nonlinear_effects(self) -> sp.Matrix:
        """tau at qdd = 0: Mdot qd - dT/dq + dV/dq + friction, (n, 1)."""
        qd = sp.Matrix(symbols.joint_symbols(self.M.shape[0])[1])
        return self.Mdot * qd - self.dTdq + self.dVdq + self.friction

    @property
    def tau(self) -> sp.Matrix:
        """Inverse dynamics, (n, 1)."""
        qdd = sp.Matrix(symbols.joint_symbols(self.M.shape[0])[2])
        return self.M * qdd + self.nonlinear_effects


class _WrittenOut:
    """Model's attribute for the term of Model.forms of the same name, written out in the
    named atoms (every intermediate replaced by its definition) on first use, then kept."""

    def __set_name__(self, owner, name: str) -> None:
        self.name = name
        self.__doc__ = f"forms.{name}, written out in q, qd, qdd, s, c and the parameters."

    def __get__(self, model, owner=None):
        if model is None:
            return self
        value = model.program.write_out(getattr(model.forms, self.name))
        model.__dict__[self.name] = value       # kept: a frozen dataclass's own dict
        return value


@dataclass(frozen=True)
class Model:
    """Every symbolic quantity of a robot, in the atoms q, qd, qdd, s, c and params.

    The terms (model.M, model.tau, model.jacobian, ... : the names and shapes of Forms)
    are SymPy matrices and expressions written out in those atoms: c2 and s2, not the
    program's intermediates, so that subs, diff, lambdify and printing see what they show.
    They are written out on first use (a 6-joint arm's M in a fraction of a second, its
    derivatives longer, and long to print); model.forms holds them as derived, in the
    intermediates of model.program (model.program.write_out(x) writes any of them out).
    """

    robot: Robot
    chain: Chain
    program: Program
    forms: Forms
    param_symbols: tuple[sp.Symbol, ...] = ()
    method: str = "newton-euler"
    noc: NOC | None = None   # with method "noc": T, Tdot, the dyads, C
    regressor: Regressor | None = None   # when asked for

    fk = _WrittenOut()
    jacobian = _WrittenOut()
    jacobian_dot = _WrittenOut()
    M = _WrittenOut()
    Mdot = _WrittenOut()
    dTdq = _WrittenOut()
    dVdq = _WrittenOut()
    C = _WrittenOut()
    friction = _WrittenOut()
    T = _WrittenOut()
    V = _WrittenOut()
    Delta = _WrittenOut()
    rnea_tau = _WrittenOut()
    rnea_nonlinear = _WrittenOut()
    eom_M = _WrittenOut()
    eom_nonlinear = _WrittenOut()
    eom_tau = _WrittenOut()
    dtau_dq = _WrittenOut()
    dtau_dqd = _WrittenOut()
    dg_dq = _WrittenOut()
    dh_dq = _WrittenOut()
    dM_dq = _WrittenOut()
    nonlinear_effects = _WrittenOut()
    tau = _WrittenOut()

    @property
    def derivatives(self) -> bool:
        """Whether the model has the partial derivatives of the dynamics."""
        return self.forms.dtau_dq is not None

    @property
    def param_names(self) -> tuple[str, ...]:
        """The names of the generated functions' `params`, in order: the table's
        symbols, then (with symbolic inertia) m1, mx1, ..., Izz1, m2, ..."""
        return tuple(s.name for s in self.param_symbols)


METHODS = ("newton-euler", "lagrange", "noc")


def derive_model(robot: Robot, method: str = "newton-euler", *, symbolic_inertia: bool = False,
                 regressor: bool = False, derivatives: bool = False, mass: str = "crba",
                 base_parameters: bool = False, progress=None) -> Model:
    """Derive every quantity of `Model` for `robot`.

    method: how the generated M, nonlinear_effects and inverse_dynamics are written:
      "newton-euler" (the default, fewest operations): CRBA M, recursive Newton-Euler;
      "lagrange": M from the link Jacobians, tau = M qdd + Mdot qd - dT/dq + dV/dq + f;
      "noc": the natural orthogonal complement (eomgen.derive.dynamics.noc), M = T^T MM T,
             tau = M qdd + T^T (MM Tdot + WW MM T) qd - gamma + f.
    All three give the same numbers (tested); the other terms do not depend on it.
    mass: "crba" builds M by composite rigid bodies in the joint frames
    (eomgen.derive.dynamics.regroup; fewest operations), "jacobian" from the base-frame link
    Jacobians (eomgen.derive.dynamics.energy); both are tested equal.
    symbolic_inertia: the ten inertial parameters of each link become symbols
    (eomgen.derive.core.inertia), appended to the table's in `Model.param_symbols`; needs "crba".
    progress: called with a short stage name as each stage ends.
    regressor: also derive the inertial-parameter regressor and the base parameters
    (eomgen.derive.dynamics.regressor), for a numeric table.
    base_parameters: also (implies regressor) the joint torques as a function of the
    base parameters (eomgen.derive.dynamics.regressor.base_inverse_dynamics), for the generated
    inverse_dynamics_base.
    derivatives: also derive d tau/d q, d tau/d qd of eom_tau, d g/d q, d h/d q of
    eom_nonlinear and d M/d q_k of eom_M (eomgen.derive.dynamics.derivatives), for the
    generated *_derivatives, Minv and linearize.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if symbolic_inertia and method != "newton-euler":
        raise ValueError(f"method {method!r}: symbolic inertia needs method 'newton-euler'")
    progress = progress or (lambda stage: None)
    table = robot                   # as given; the Model keeps it (payload and all)
    robot = inertia.with_payload(robot)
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
    # CRBA and Newton-Euler run in the joint frames (eomgen.derive.dynamics.regroup), with symbolic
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
    el = lagrange.terms(robot, ch, program, M, bodies)
    progress("dM/dq")
    progress("Mdot, dT/dq, dV/dq, C")
    J = jacobian(ch)
    Jdot = el.ddt.matrix(J)
    fr = lagrange.friction(robot)
    w = newton_euler.velocities(robot, program)
    motors = sp.Matrix([link.motor_inertia * link.gear_ratio ** 2 * a
                        for link, a in zip(robot.links, qdd)])
    wj = w if jrobot is robot else newton_euler.velocities(jrobot, program, "_wJ")
    rnea_tau = newton_euler.rnea(jrobot, program, wj, qdd, "id", jbodies) + motors + fr
    rnea_nonlinear = newton_euler.rnea(jrobot, program, wj, [0] * n, "h", jbodies) + fr
    progress("Newton-Euler")
    # (M, nonlinear effects, tau, the natural orthogonal complement's steps or None)
    eom: tuple[sp.Matrix, sp.Matrix, sp.Matrix, Any]
    if method == "newton-euler":
        eom = (M, rnea_nonlinear, rnea_tau, None)
    elif method == "lagrange":
        ML, nonlinear, tau = lagrange.lagrange_form(robot, ch, el.dq, el.ddt, el.dVdq, fr)
        eom = (ML, nonlinear, tau, None)
    else:
        eom = _noc_terms(robot, ch, el.ddt, fr)
    progress(f"M and tau by {method}")
    d = None
    if derivatives:
        from .dynamics.derivatives import derivatives as derive_derivatives
        d = derive_derivatives(robot, el.dq, eom[2], el.dVdq, el.C, eom[0], eom[1])
        progress("derivatives of tau and g")
    reg = None
    if regressor or base_parameters:
        from .dynamics.regressor import base_inverse_dynamics, regressor as derive_regressor
        reg = derive_regressor(robot, program, w)
        progress("regressor and base parameters")
        if base_parameters:
            reg = base_inverse_dynamics(robot, program, wj, reg)
            progress("torques on the base parameters")
    forms = Forms(fk=fk(ch), jacobian=J, jacobian_dot=Jdot, M=M, Mdot=el.Mdot, dTdq=el.dTdq,
                  dVdq=el.dVdq, C=el.C, friction=fr, T=kinetic_energy(M, qd), V=el.V,
                  rnea_tau=rnea_tau, rnea_nonlinear=rnea_nonlinear, eom_M=eom[0],
                  eom_nonlinear=eom[1], eom_tau=eom[2],
                  dtau_dq=d and d.dtau_dq, dtau_dqd=d and d.dtau_dqd, dg_dq=d and d.dg_dq,
                  dh_dq=d and d.dh_dq, dM_dq=d.dM_dq if d else (), Delta=rayleigh(robot, qd))
    return Model(robot=table, chain=ch, program=program, forms=forms, param_symbols=params,
                 method=method, noc=eom[3], regressor=reg)


def _noc_terms(robot: Robot, ch: Chain, ddt: Derivative, fr: sp.Matrix):
    """(M, tau(qdd = 0), tau, the NOC) by the natural orthogonal complement
    (eomgen.derive.dynamics.noc)."""
    from .dynamics.noc import natural_orthogonal_complement
    _, _, qdd = symbols.joint_symbols(robot.n)
    noc = natural_orthogonal_complement(ch, ddt)
    nonlinear = noc.Cqd - noc.gamma + fr      # delta = -friction
    return noc.M, nonlinear, noc.M * sp.Matrix(qdd) + nonlinear, noc


def singular_everywhere(model: Model, states: int = 3, seed: int = 0) -> bool:
    """Whether the numeric model's M(q) is singular (eomgen.derive.core.pivots) at `states`
    seeded random q (uniform in [-pi, pi] rad and [0, 1] m): a table whose
    forward_dynamics cannot be used. False for a model with parameters."""
    import numpy as np
    if model.param_symbols:
        return False
    robot = model.robot
    rng = np.random.default_rng(seed)
    zeros = np.zeros(robot.n)
    for _ in range(states):
        q = [rng.uniform(-np.pi, np.pi) if link.revolute else rng.uniform(0.0, 1.0)
             for link in robot.links]
        ev = Evaluator(state_values(robot.n, q, zeros, zeros), model.program.definitions)
        if not singular(ev.matrix(model.forms.eom_M)):
            return False
    return True
