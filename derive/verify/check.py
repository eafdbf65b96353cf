"""`eomgen check`: the generated code against independent references.

At seeded random states inside the joint limits, each generated function is compared
with (a) the symbolic expressions it came from, evaluated directly, (b) the plain numpy
reference of eomgen.derive.verify.numeric (CRBA, RNEA, numeric frames) or central finite differences
of it, and (c) Pinocchio when it is installed. Each row of the table is the largest
error of a quantity against a reference over all the states.

The error rule, mixed absolute/relative, at each state:

    error = max|a - b| / max(max|b|, s, TINY)

a the generated value, b the reference (reshaped to a's shape when the sizes agree; a
ValueError when they do not), TINY = 1e-300, and s the natural scale of the quantity at
that state, computed from the numpy reference alone (never from the code under test):
with M_ = max|M|, J_ = max|J|, v = max|qd|, a_ = max|qdd|, t_ = max|tau|,
G_ = max_j |g| sum_{i >= j} m_i r_ij (r_ij the lever |c_i - o_j| of link i's centre of
mass about joint j's axis point, 1 for a prismatic joint), V_ = |g| sum_i m_i |c_i|,
F_ = max(viscous |qd|) + max|coulomb|:

    fk, jacobian             1 (the unit rotation entries and joint axes)
    jacobian_dot             J_ v      (what is differentiated, J, times the step qd)
    M                        M_
    Mdot, coriolis C         M_ v      (M times the step qd)
    dTdq, C qd, T            M_ v^2    (T ~ M qd^2, differentiated along unit steps)
    gravity                  G_
    potential_energy         V_
    friction                 F_
    nonlinear_effects        M_ v^2 + G_ + F_
    inverse_dynamics, Y pi   M_ (a_ + v^2) + G_ + F_
    forward_dynamics         (t_ + M_ v^2 + G_ + F_) / M_
    inverse_dynamics_derivatives   as inverse_dynamics (tau per rad, m or unit qd)
    gravity_derivatives      G_
    forward_dynamics_derivatives, linearize A   forward_dynamics' / max(v, 1)
    Minv, linearize B        none (relative to the reference)

The derivatives (with --derivatives) are compared with central differences of the numpy
reference (tau, g, and qdd = M^-1 (tau - h) by numpy's solve), with numpy's inverse of
the reference M, with their symbolic matrices evaluated and with Pinocchio's
computeRNEADerivatives, computeABADerivatives, computeMinverse and
computeGeneralizedGravityDerivatives (motors as Pinocchio's armature; the viscous
friction's derivative added). Coulomb friction jumps at qd = 0: a velocity within
10 FD_STEP of 0 leaves out entry (k, k) of d tau/d qd and column k of d qdd/d qd.

The same s serves a quantity's exact and finite-difference references. So a quantity
that is exactly zero (Mdot of a one-joint pendulum) passes against the round-off of
central differences (about 1e-16 M_ / FD_STEP = 1e-10 M_, against s = M_ v), while
wherever the reference is at least its natural scale the error is plainly relative to
the reference's own magnitude, and a wrong entry shows. A row passes when its error
is at most TOLERANCE (1e-10, exact references) or FD_TOLERANCE (1e-6, central finite
differences with step FD_STEP along qd or a unit vector); a NaN error fails.

Singular M: the generated forward_dynamics raises numpy.linalg.LinAlgError when a pivot
of Gaussian elimination without pivoting on M is |d_k| <= RCOND max_j |M_jj| (RCOND =
1e-12, numpy and C alike). The reference applies the same test to the numpy CRBA M; the
row "forward_dynamics / M singular (...) at k of N states" (k by the reference; present
when either side finds a singular state) has as its error the number of states where the
module and the reference disagree, tolerance 0 (states whose reference pivot is within a
factor BORDERLINE of the threshold may go either way); forward_dynamics values are
compared at the states where both find M regular.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import sympy as sp

from ..core.evaluate import Evaluator, state_values
from ..core.pivots import RCOND, pivot_ratio   # the generated forward_dynamics' rule
from ..model import Model
from .numeric import NumericRobot

TOLERANCE = 1e-10        # against exact references
FD_TOLERANCE = 1e-6      # against central finite differences
FD_STEP = 1e-6
TINY = 1e-300            # the floor of the error's denominator
BORDERLINE = 10.0        # reference pivots within this factor of RCOND may go either way
SINGULAR_REFERENCE = f"M singular (pivot below {RCOND:g} of its diagonal)"


@dataclass(frozen=True)
class Row:
    """One line of the check table: the largest error of a quantity against a reference."""
    quantity: str
    reference: str
    error: float
    tolerance: float

    @property
    def ok(self) -> bool:
        return bool(self.error <= self.tolerance)


def same_shape(a, b, what: str = "values"):
    """a and b as float arrays, b reshaped to a's shape when only the shapes differ
    (Pinocchio's one-joint Jacobian (6,) against the generated (6, 1)); a ValueError
    when the sizes differ."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        if a.size != b.size:
            raise ValueError(f"{what}: cannot compare shape {a.shape} with shape {b.shape} "
                             f"({a.size} and {b.size} values)")
        b = b.reshape(a.shape)
    return a, b


def relative_error(a, b, scale: float = 0.0) -> float:
    """max|a - b| / max(max|b|, scale, TINY): see the module docstring; inf for NaN."""
    a, b = same_shape(a, b)
    if b.size == 0:
        return 0.0
    diff = float(np.max(np.abs(a - b)))
    if math.isnan(diff):
        return math.inf
    return diff / max(float(np.max(np.abs(b))), float(scale), TINY)


def sample_states(model: Model, count: int, seed: int):
    """(q, qd, qdd, tau) arrays of shape (count, n) from a seeded generator; q inside
    the table's limits (default +-pi for revolute, [0, 1] m for prismatic)."""
    rng = np.random.default_rng(seed)
    lo, hi = [], []
    for link in model.robot.links:
        default = (-np.pi, np.pi) if link.revolute else (0.0, 1.0)
        l, h = link.limits or default
        lo.append(l)
        hi.append(h)
    n = model.robot.n
    q = rng.uniform(lo, hi, size=(count, n))
    qd, qdd, tau = (rng.uniform(-2, 2, size=(count, n)) for _ in range(3))
    return q, qd, qdd, tau


def _fd(f, x, direction, h=FD_STEP):
    return (f(x + h * direction) - f(x - h * direction)) / (2 * h)


class _Scales:
    """The natural scales of the quantities at one state (see the module docstring),
    from the numpy reference."""

    def __init__(self, num: NumericRobot, M, J, x, v, a, t):
        F = num.frames(x)
        c, _ = num._bodies(F)
        g = float(np.linalg.norm(num.g))
        lever = [[float(np.linalg.norm(c[i] - o)) if num.revolute[j] else 1.0
                  for i in range(num.n)] for j, (_, o) in enumerate(num.axes(F))]
        self.M = float(np.max(np.abs(M)))
        self.J = float(np.max(np.abs(J)))
        self.v = float(np.max(np.abs(v)))
        self.a = float(np.max(np.abs(a)))
        self.t = float(np.max(np.abs(t)))
        self.gravity = max(g * sum(num.mass[i] * lever[j][i] for i in range(j, num.n))
                           for j in range(num.n))
        self.potential = g * sum(num.mass[i] * float(np.linalg.norm(c[i])) for i in range(num.n))
        self.friction = float(np.max(np.abs(num.viscous * v)) + np.max(np.abs(num.coulomb)))
        self.Mv = self.M * self.v                     # Mdot, C
        self.Mvv = self.M * self.v ** 2               # dT/dq, C qd, T
        self.Jv = self.J * self.v                     # Jdot
        self.nonlinear = self.Mvv + self.gravity + self.friction
        self.tau = self.M * (self.a + self.v ** 2) + self.gravity + self.friction
        self.qdd = (self.t + self.nonlinear) / self.M if self.M > 0 else 0.0


def compare(model: Model, gen: ModuleType, *, states: int = 10, seed: int = 0,
            params: dict[str, float] | None = None, symbolic_states: int = 2,
            use_pinocchio: bool = True) -> list[Row]:
    """Largest error per (quantity, reference) over the sampled states (module docstring:
    the error rule, and the row on a singular M)."""
    robot = model.robot
    num = NumericRobot(robot, params)
    names = model.param_names
    given = params or {}
    missing = [p for p in names if p not in given]      # symbolic inertia: m1, mx1, ...
    if missing:
        raise ValueError(f"values needed for the model's params: {', '.join(missing)}")
    pvec = np.array([given[p] for p in names]) if names else None
    extra = (pvec,) if pvec is not None else ()
    q, qd, qdd, tau = sample_states(model, states, seed)
    worst: dict[tuple[str, str], Row] = {}

    def record(quantity, reference, got, want, scale, tol=TOLERANCE):
        got, want = same_shape(got, want, f"{quantity} against {reference}")
        err = relative_error(got, want, scale)
        key = (quantity, reference)
        if key not in worst or not err <= worst[key].error:
            worst[key] = Row(quantity, reference, err, tol)

    rng_pb = np.random.default_rng(seed + 1)    # random base parameters (inverse_dynamics_base)
    scales, fd_gen, fd_ref = [], [], []     # per state; None where M is singular
    gen_singular, ref_singular, borderline = [], [], []
    for k in range(states):
        x, v, a, t = q[k], qd[k], qdd[k], tau[k]
        Mx, Jx = num.M(x), num.jacobian(x)
        sc = _Scales(num, Mx, Jx, x, v, a, t)
        scales.append(sc)
        ne = num.rnea(x, v, np.zeros(robot.n))
        record("fk", "numeric frames", gen.fk(x, *extra), num.fk(x), 1.0)
        record("jacobian", "numeric frames", gen.jacobian(x, *extra), Jx, 1.0)
        record("jacobian_dot", "finite differences", gen.jacobian_dot(x, v, *extra),
               _fd(num.jacobian, x, v), sc.Jv, FD_TOLERANCE)
        record("M", "CRBA (numpy)", gen.M(x, *extra), Mx, sc.M)
        record("Mdot", "finite differences", gen.Mdot(x, v, *extra), _fd(num.M, x, v), sc.Mv,
               FD_TOLERANCE)
        dT = [_fd(lambda y: num.kinetic_energy(y, v), x, e) for e in np.eye(robot.n)]
        record("dTdq", "finite differences", gen.dTdq(x, v, *extra), dT, sc.Mvv, FD_TOLERANCE)
        record("gravity", "RNEA (numpy)", gen.gravity(x, *extra), num.gravity(x), sc.gravity)
        record("coriolis", "RNEA (numpy), C qd", gen.coriolis(x, v, *extra) @ v,
               num.rnea(x, v, np.zeros(robot.n), gravity=False, friction=False), sc.Mvv)
        record("friction", "numpy", gen.friction(v, *extra), num.friction(v), sc.friction)
        record("kinetic_energy", "numpy", gen.kinetic_energy(x, v, *extra),
               num.kinetic_energy(x, v), sc.Mvv)
        record("potential_energy", "numpy", gen.potential_energy(x, *extra),
               num.potential_energy(x), sc.potential)
        record("nonlinear_effects", "RNEA (numpy)", gen.nonlinear_effects(x, v, *extra), ne,
               sc.nonlinear)
        record("inverse_dynamics", "RNEA (numpy)", gen.inverse_dynamics(x, v, a, *extra),
               num.rnea(x, v, a), sc.tau)
        if hasattr(gen, "dynamics"):         # folders of earlier releases have none
            M_h, h_h = gen.dynamics(x, v, *extra)
            record("dynamics", "CRBA (numpy), M", M_h, Mx, sc.M)
            record("dynamics", "RNEA (numpy), nonlinear effects", h_h, ne, sc.nonlinear)
        try:
            fd_gen.append(gen.forward_dynamics(x, v, t, *extra))
        except np.linalg.LinAlgError:
            fd_gen.append(None)
        ratio = pivot_ratio(Mx)
        ref = None
        if not ratio <= RCOND:
            try:
                ref = np.linalg.solve(Mx, t - ne)
            except np.linalg.LinAlgError:
                ref = None
        fd_ref.append(ref)
        gen_singular.append(fd_gen[-1] is None)
        ref_singular.append(ref is None)
        borderline.append(RCOND / BORDERLINE < ratio < RCOND * BORDERLINE)
        if fd_gen[-1] is not None and ref is not None:
            record("forward_dynamics", "CRBA + RNEA (numpy)", fd_gen[-1], ref, sc.qdd)
        if hasattr(gen, "inverse_dynamics_derivatives"):
            _derivative_rows(num, gen, x, v, a, t, extra, record, sc, fd_gen[-1] is not None
                             and ref is not None)
        if hasattr(gen, "regressor"):
            record("regressor", "RNEA (numpy): Y pi", gen.regressor(x, v, a, *extra)
                   @ np.array(gen.inertial_parameters), num.rnea(x, v, a), sc.tau)
            record("base_regressor", "RNEA (numpy): Y_b pi_b", gen.base_regressor(x, v, a, *extra)
                   @ np.array(gen.base_parameters), num.rnea(x, v, a), sc.tau)
        if hasattr(gen, "inverse_dynamics_base"):
            record("inverse_dynamics_base", "RNEA (numpy): tau(pi_b)",
                   gen.inverse_dynamics_base(x, v, a, np.array(gen.base_parameters), *extra),
                   num.rnea(x, v, a), sc.tau)
            # any pi_b, not only the table's: against the base regressor (a link-frame
            # Newton-Euler differentiated by each parameter)
            b = len(gen.base_parameters)
            pb = (np.array(gen.base_parameters) * rng_pb.uniform(0.5, 1.5, b)
                  + rng_pb.uniform(-0.1, 0.1, b))     # zeros too become nonzero
            record("inverse_dynamics_base", "base_regressor: Y_b pi_b, random pi_b",
                   gen.inverse_dynamics_base(x, v, a, pb, *extra),
                   gen.base_regressor(x, v, a, *extra) @ pb, sc.tau)
    if any(gen_singular) or any(ref_singular):
        disagree = sum(g != r and not b for g, r, b in zip(gen_singular, ref_singular, borderline))
        reference = f"{SINGULAR_REFERENCE} at {sum(ref_singular)} of {states} states"
        if disagree:
            reference += f"; the module says {sum(gen_singular)}"
        worst[("forward_dynamics", reference)] = Row("forward_dynamics", reference,
                                                     float(disagree), 0.0)
    if use_pinocchio:
        _pinocchio_rows(model, gen, num, q, qd, qdd, tau, extra, params, record, scales, fd_gen,
                        fd_ref)
    for k in range(min(symbolic_states, states)):
        _symbolic_rows(model, gen, q[k], qd[k], qdd[k], extra, params, record, scales[k])
    return list(worst.values())


def _jacobian_fd(f, x, skip=()):
    """(len(f(x)), len(x)) central differences of f at x, column k along x_k; columns in
    `skip` are NaN-free zeros (not compared: Coulomb friction jumps there)."""
    cols = [np.zeros_like(f(x)) if k in skip else _fd(f, x, e) for k, e in enumerate(np.eye(len(x)))]
    return np.stack(cols, axis=-1)


def _derivative_rows(num, gen, x, v, a, t, extra, record, sc, regular):
    """The derivatives of the dynamics against central differences of the numpy
    reference (eomgen.derive.verify.numeric): tau by q and qd, g by q; where M is regular, qdd
    by q, qd and tau and M^-1 by numpy's inverse of the reference M."""
    near_zero = {k for k, vk in enumerate(v) if abs(vk) < 10 * FD_STEP}   # Coulomb jumps
    dq, dqd = gen.inverse_dynamics_derivatives(x, v, a, *extra)
    fd = "finite differences"
    record("inverse_dynamics_derivatives", f"{fd}, dtau/dq", dq,
           _jacobian_fd(lambda y: num.rnea(y, v, a), x), sc.tau, FD_TOLERANCE)
    ref = _jacobian_fd(lambda w: num.rnea(x, w, a), v)
    for k in near_zero:     # Coulomb friction jumps in tau_k only: entry (k, k) not compared
        ref[k, k] = dqd[k, k]
    record("inverse_dynamics_derivatives", f"{fd}, dtau/dqd", dqd, ref, sc.tau, FD_TOLERANCE)
    record("gravity_derivatives", fd, gen.gravity_derivatives(x, *extra),
           _jacobian_fd(num.gravity, x), sc.gravity, FD_TOLERANCE)
    zero = np.zeros(num.n)
    M, h, dh_dq, dh_dqd, dM_dq = gen.dynamics_derivatives(x, v, *extra)
    record("dynamics_derivatives", "numpy CRBA, M", M, num.M(x), sc.M)
    record("dynamics_derivatives", "RNEA (numpy), h", h, num.rnea(x, v, zero), sc.nonlinear)
    record("dynamics_derivatives", f"{fd}, dh/dq", dh_dq,
           _jacobian_fd(lambda y: num.rnea(y, v, zero), x), sc.tau, FD_TOLERANCE)
    ref = _jacobian_fd(lambda w: num.rnea(x, w, zero), v)
    for k in near_zero:
        ref[k, k] = dh_dqd[k, k]
    record("dynamics_derivatives", f"{fd}, dh/dqd", dh_dqd, ref, sc.tau, FD_TOLERANCE)
    record("dynamics_derivatives", f"{fd}, dM/dq", dM_dq,
           np.stack([_jacobian_fd(lambda y: num.M(y)[i], x) for i in range(num.n)]), sc.M,
           FD_TOLERANCE)
    if not regular:
        return

    def qdd(y, w, u):
        return np.linalg.solve(num.M(y), u - num.rnea(y, w, np.zeros(num.n)))
    X, Y, Mi = gen.forward_dynamics_derivatives(x, v, t, *extra)
    refs = (_jacobian_fd(lambda y: qdd(y, v, t), x), _jacobian_fd(lambda w: qdd(x, w, t), v),
            np.linalg.inv(num.M(x)))
    for k in near_zero:
        refs[1][:, k] = Y[:, k]
    scale = sc.qdd / max(sc.v, 1.0)
    record("forward_dynamics_derivatives", f"{fd}, dqdd/dq", X, refs[0], scale, FD_TOLERANCE)
    record("forward_dynamics_derivatives", f"{fd}, dqdd/dqd", Y, refs[1], scale, FD_TOLERANCE)
    record("forward_dynamics_derivatives", "numpy inverse of M (CRBA), Minv", Mi, refs[2], 0.0)
    record("Minv", "numpy inverse of M (CRBA)", gen.Minv(x, *extra), refs[2], 0.0)
    A, B = gen.linearize(x, v, t, *extra)
    n = num.n
    A_ref = np.block([[np.zeros((n, n)), np.eye(n)], [refs[0], refs[1]]])
    B_ref = np.vstack([np.zeros((n, n)), refs[2]])
    record("linearize", f"{fd}, A", A, A_ref, max(scale, 1.0), FD_TOLERANCE)
    record("linearize", "numpy inverse of M (CRBA), B", B, B_ref, 0.0)


def _symbolic_rows(model, gen, x, v, a, extra, params, record, sc):
    values = state_values(model.robot.n, x, v, a)
    values.update({sp.Symbol(k, real=True): val for k, val in (params or {}).items()})
    ev = Evaluator(values, model.program.definitions)
    ref = "symbolic, evaluated"
    record("M", ref, gen.M(x, *extra), ev.matrix(model.forms.M), sc.M)
    record("Mdot", ref, gen.Mdot(x, v, *extra), ev.matrix(model.forms.Mdot), sc.Mv)
    record("dTdq", ref, gen.dTdq(x, v, *extra), ev.matrix(model.forms.dTdq), sc.Mvv)
    record("coriolis", ref, gen.coriolis(x, v, *extra), ev.matrix(model.forms.C), sc.Mv)
    record("jacobian_dot", ref, gen.jacobian_dot(x, v, *extra), ev.matrix(model.forms.jacobian_dot),
           sc.Jv)
    # The generated tau comes from Newton-Euler; these are the Lagrange forms.
    record("inverse_dynamics", "Lagrange form, evaluated", gen.inverse_dynamics(x, v, a, *extra),
           ev.matrix(model.forms.tau)[:, 0], sc.tau)
    record("nonlinear_effects", "Lagrange form, evaluated", gen.nonlinear_effects(x, v, *extra),
           ev.matrix(model.forms.nonlinear_effects)[:, 0], sc.nonlinear)
    if model.derivatives and hasattr(gen, "inverse_dynamics_derivatives"):
        dq, dqd = gen.inverse_dynamics_derivatives(x, v, a, *extra)
        record("inverse_dynamics_derivatives", f"{ref}, dtau/dq", dq, ev.matrix(model.forms.dtau_dq),
               sc.tau)
        record("inverse_dynamics_derivatives", f"{ref}, dtau/dqd", dqd,
               ev.matrix(model.forms.dtau_dqd), sc.tau)
        record("gravity_derivatives", ref, gen.gravity_derivatives(x, *extra),
               ev.matrix(model.forms.dg_dq), sc.gravity)
        _, _, dh_dq, _, dM_dq = gen.dynamics_derivatives(x, v, *extra)
        record("dynamics_derivatives", f"{ref}, dh/dq", dh_dq, ev.matrix(model.forms.dh_dq), sc.tau)
        record("dynamics_derivatives", f"{ref}, dM/dq", dM_dq,
               np.stack([ev.matrix(d) for d in model.forms.dM_dq], axis=-1), sc.M)


def pinocchio_available() -> bool:
    """Whether Pinocchio imports (compare uses it when it does)."""
    try:
        import pinocchio  # noqa: F401
    except ImportError:
        return False
    return True


def _pinocchio_rows(model, gen, num, q, qd, qdd, tau, extra, params, record, scales, fd_gen,
                    fd_ref):
    try:
        import pinocchio as pin
    except ImportError:
        return
    from .pinocchio_model import build
    pm, data, tool = build(model.robot, params)
    ref = "Pinocchio"
    derivatives = hasattr(gen, "inverse_dynamics_derivatives")
    if derivatives:        # a second model with the motors, as Pinocchio's armature
        pmd, _, _ = build(model.robot, params)
        pmd.armature = num.armature
        datad = pmd.createData()
    for k, (x, v, a, t) in enumerate(zip(q, qd, qdd, tau)):
        sc = scales[k]
        pin.forwardKinematics(pm, data, x, v)
        pin.updateFramePlacements(pm, data)
        record("fk", ref, gen.fk(x, *extra), data.oMf[tool].homogeneous, 1.0)
        # one joint: Pinocchio's (6,) against the generated (6, 1), reshaped by record
        J = pin.computeFrameJacobian(pm, data, x, tool, pin.LOCAL_WORLD_ALIGNED)
        record("jacobian", ref, gen.jacobian(x, *extra), np.r_[J[3:], J[:3]], 1.0)
        pin.computeJointJacobiansTimeVariation(pm, data, x, v)
        Jd = pin.getFrameJacobianTimeVariation(pm, data, tool, pin.LOCAL_WORLD_ALIGNED)
        record("jacobian_dot", ref, gen.jacobian_dot(x, v, *extra), np.r_[Jd[3:], Jd[:3]], sc.Jv)
        M = pin.crba(pm, data, x)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(num.armature)
        record("M", ref, gen.M(x, *extra), M, sc.M)
        record("gravity", ref, gen.gravity(x, *extra), pin.computeGeneralizedGravity(pm, data, x),
               sc.gravity)
        cq = pin.rnea(pm, data, x, v, np.zeros(num.n)) - pin.computeGeneralizedGravity(pm, data, x)
        record("coriolis", "Pinocchio, C qd", gen.coriolis(x, v, *extra) @ v, cq, sc.Mvv)
        C = np.array(pin.computeCoriolisMatrix(pm, data, x, v))
        record("coriolis", ref, gen.coriolis(x, v, *extra), C, sc.Mv)
        # Christoffel C: Mdot = C + C^T and dT/dq = Mdot qd - C qd = C^T qd (rotors constant)
        record("Mdot", "Pinocchio, C + C^T", gen.Mdot(x, v, *extra), C + C.T, sc.Mv)
        record("dTdq", "Pinocchio, C^T qd", gen.dTdq(x, v, *extra), C.T @ v, sc.Mvv)
        tau_pin = pin.rnea(pm, data, x, v, a) + num.armature * a + num.friction(v)
        record("inverse_dynamics", ref, gen.inverse_dynamics(x, v, a, *extra), tau_pin, sc.tau)
        regular = fd_gen[k] is not None and fd_ref[k] is not None     # on both sides
        if regular:
            h = pin.rnea(pm, data, x, v, np.zeros(num.n)) + num.friction(v)
            record("forward_dynamics", ref, fd_gen[k], np.linalg.solve(M, t - h), sc.qdd)
        if derivatives:
            _pinocchio_derivative_rows(pin, pmd, datad, num, gen, x, v, a, t, extra, record, sc,
                                       regular)


def _pinocchio_derivative_rows(pin, pm, data, num, gen, x, v, a, t, extra, record, sc, regular):
    """computeRNEADerivatives, computeABADerivatives, computeMinverse and
    computeGeneralizedGravityDerivatives (motors as armature; the viscous friction's
    derivative G^2 B added on the diagonal, the Coulomb friction's is 0)."""
    ref = "Pinocchio"
    D = np.diag(num.viscous)
    dq, dv, _ = pin.computeRNEADerivatives(pm, data, x, v, a)
    got_dq, got_dqd = gen.inverse_dynamics_derivatives(x, v, a, *extra)
    record("inverse_dynamics_derivatives", f"{ref}, dtau/dq", got_dq, dq, sc.tau)
    record("inverse_dynamics_derivatives", f"{ref}, dtau/dqd", got_dqd, dv + D, sc.tau)
    dg = np.array(pin.computeGeneralizedGravityDerivatives(pm, data, x))
    record("gravity_derivatives", ref, gen.gravity_derivatives(x, *extra), dg, sc.gravity)
    zero = np.zeros(num.n)
    hq, hv, _ = pin.computeRNEADerivatives(pm, data, x, v, zero)
    _, _, dh_dq, dh_dqd, dM_dq = gen.dynamics_derivatives(x, v, *extra)
    record("dynamics_derivatives", f"{ref}, dh/dq", dh_dq, np.array(hq), sc.tau)
    record("dynamics_derivatives", f"{ref}, dh/dqd", dh_dqd, np.array(hv) + D, sc.tau)
    # column j of dM/dq: d(M e_j)/dq = d RNEA(q, 0, e_j)/dq - dg/dq
    columns = [np.array(pin.computeRNEADerivatives(pm, data, x, zero, e)[0]) - dg
               for e in np.eye(num.n)]
    record("dynamics_derivatives", f"{ref}, dM/dq", dM_dq, np.stack(columns, axis=1), sc.M)
    if not regular:
        return
    ddq_dq, ddq_dv, Minv = pin.computeABADerivatives(pm, data, x, v, t - num.friction(v))
    Minv = _symmetric(Minv)
    ddq_dv = ddq_dv - Minv @ D
    X, Y, Mi = gen.forward_dynamics_derivatives(x, v, t, *extra)
    scale = sc.qdd / max(sc.v, 1.0)
    record("forward_dynamics_derivatives", f"{ref}, dqdd/dq", X, ddq_dq, scale)
    record("forward_dynamics_derivatives", f"{ref}, dqdd/dqd", Y, ddq_dv, scale)
    record("forward_dynamics_derivatives", f"{ref}, Minv", Mi, Minv, 0.0)
    record("Minv", ref, gen.Minv(x, *extra), _symmetric(pin.computeMinverse(pm, data, x)), 0.0)


def _symmetric(A):
    """A symmetric matrix from its upper triangle: Pinocchio's C++ fills only that of Minv
    (its Python binding completes it in recent releases)."""
    A = np.array(A, dtype=float)
    return np.triu(A) + np.triu(A, 1).T


def format_table(name: str, rows: list[Row]) -> str:
    """The rows as an aligned text table, ending "name: N passed, M failed"."""
    width = max(len(r.quantity) for r in rows)
    rwidth = max(len(r.reference) for r in rows)
    lines = [f"{'quantity':<{width}}  {'reference':<{rwidth}}  {'max error':>9}  {'tolerance':>9}  result"]
    for r in sorted(rows, key=lambda r: (r.quantity, r.reference)):
        lines.append(f"{r.quantity:<{width}}  {r.reference:<{rwidth}}  {r.error:9.1e}  "
                     f"{r.tolerance:9.0e}  {'ok' if r.ok else 'FAIL'}")
    bad = sum(not r.ok for r in rows)
    lines.append(f"{name}: {len(rows) - bad} passed, {bad} failed")
    return "\n".join(lines)
