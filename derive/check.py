"""`eomgen check`: the generated code against independent references.

At seeded random states inside the joint limits, each generated function is compared
with (a) the symbolic expressions it came from, evaluated directly, (b) the plain numpy
reference of derive.numeric (CRBA, RNEA, numeric frames) or central finite differences
of it, and (c) Pinocchio when it is installed. The error is the largest absolute
difference divided by the largest magnitude of the reference (absolute below 1e-12).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np
import sympy as sp

from .evaluate import Evaluator, state_values
from .lagrange import Model
from .numeric import NumericRobot

TOLERANCE = 1e-10        # against exact references
FD_TOLERANCE = 1e-6      # against central finite differences
FD_STEP = 1e-6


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


def relative_error(a, b) -> float:
    """Largest |a - b| over the largest |b| (absolute when b is about 0)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.max(np.abs(b)) if b.size else 0.0
    diff = np.max(np.abs(a - b)) if b.size else 0.0
    return float(diff / scale) if scale > 1e-12 else float(diff)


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


def compare(model: Model, gen: ModuleType, *, states: int = 10, seed: int = 0,
            params: dict[str, float] | None = None, symbolic_states: int = 2,
            use_pinocchio: bool = True) -> list[Row]:
    """Largest error per (quantity, reference) over the sampled states."""
    robot = model.robot
    num = NumericRobot(robot, params)
    names = model.param_names
    pvec = np.array([params[p] for p in names]) if names else None
    extra = (pvec,) if pvec is not None else ()
    q, qd, qdd, tau = sample_states(model, states, seed)
    worst: dict[tuple[str, str], Row] = {}

    def record(quantity, reference, got, want, tol=TOLERANCE):
        err = relative_error(got, want)
        key = (quantity, reference)
        if key not in worst or err > worst[key].error:
            worst[key] = Row(quantity, reference, err, tol)

    for k in range(states):
        x, v, a, t = q[k], qd[k], qdd[k], tau[k]
        ne = num.rnea(x, v, np.zeros(robot.n))
        record("fk", "numeric frames", gen.fk(x, *extra), num.fk(x))
        record("jacobian", "numeric frames", gen.jacobian(x, *extra), num.jacobian(x))
        record("jacobian_dot", "finite differences", gen.jacobian_dot(x, v, *extra),
               _fd(num.jacobian, x, v), FD_TOLERANCE)
        record("M", "CRBA (numpy)", gen.M(x, *extra), num.M(x))
        record("Mdot", "finite differences", gen.Mdot(x, v, *extra), _fd(num.M, x, v), FD_TOLERANCE)
        dT = [_fd(lambda y: num.kinetic_energy(y, v), x, e) for e in np.eye(robot.n)]
        record("dTdq", "finite differences", gen.dTdq(x, v, *extra), dT, FD_TOLERANCE)
        record("gravity", "RNEA (numpy)", gen.gravity(x, *extra), num.gravity(x))
        record("coriolis", "RNEA (numpy), C qd", gen.coriolis(x, v, *extra) @ v,
               num.rnea(x, v, np.zeros(robot.n), gravity=False, friction=False))
        record("friction", "numpy", gen.friction(v, *extra), num.friction(v))
        record("kinetic_energy", "numpy", gen.kinetic_energy(x, v, *extra), num.kinetic_energy(x, v))
        record("potential_energy", "numpy", gen.potential_energy(x, *extra), num.potential_energy(x))
        record("nonlinear_effects", "RNEA (numpy)", gen.nonlinear_effects(x, v, *extra), ne)
        record("inverse_dynamics", "RNEA (numpy)", gen.inverse_dynamics(x, v, a, *extra),
               num.rnea(x, v, a))
        record("forward_dynamics", "CRBA + RNEA (numpy)", gen.forward_dynamics(x, v, t, *extra),
               np.linalg.solve(num.M(x), t - ne))
        if hasattr(gen, "regressor"):
            record("regressor", "RNEA (numpy): Y pi", gen.regressor(x, v, a, *extra)
                   @ np.array(gen.inertial_parameters), num.rnea(x, v, a))
            record("base_regressor", "RNEA (numpy): Y_b pi_b", gen.base_regressor(x, v, a, *extra)
                   @ np.array(gen.base_parameters), num.rnea(x, v, a))
    if use_pinocchio:
        _pinocchio_rows(model, gen, num, q, qd, qdd, tau, extra, params, record)
    for k in range(min(symbolic_states, states)):
        _symbolic_rows(model, gen, q[k], qd[k], qdd[k], extra, params, record)
    return list(worst.values())


def _symbolic_rows(model, gen, x, v, a, extra, params, record):
    values = state_values(model.robot.n, x, v, a)
    values.update({sp.Symbol(k, real=True): val for k, val in (params or {}).items()})
    ev = Evaluator(values, model.program.definitions)
    ref = "symbolic, evaluated"
    record("M", ref, gen.M(x, *extra), ev.matrix(model.M))
    record("Mdot", ref, gen.Mdot(x, v, *extra), ev.matrix(model.Mdot))
    record("coriolis", ref, gen.coriolis(x, v, *extra), ev.matrix(model.C))
    record("jacobian_dot", ref, gen.jacobian_dot(x, v, *extra), ev.matrix(model.jacobian_dot))
    # The generated tau comes from Newton-Euler; these are the Lagrange forms.
    record("inverse_dynamics", "Lagrange form, evaluated", gen.inverse_dynamics(x, v, a, *extra),
           ev.matrix(model.tau)[:, 0])
    record("nonlinear_effects", "Lagrange form, evaluated", gen.nonlinear_effects(x, v, *extra),
           ev.matrix(model.nonlinear_effects)[:, 0])


def _pinocchio_rows(model, gen, num, q, qd, qdd, tau, extra, params, record):
    try:
        import pinocchio as pin
    except ImportError:
        return
    from .pinocchio_model import build
    pm, data, tool = build(model.robot, params)
    ref = "Pinocchio"
    for x, v, a, t in zip(q, qd, qdd, tau):
        pin.forwardKinematics(pm, data, x, v)
        pin.updateFramePlacements(pm, data)
        record("fk", ref, gen.fk(x, *extra), data.oMf[tool].homogeneous)
        J = pin.computeFrameJacobian(pm, data, x, tool, pin.LOCAL_WORLD_ALIGNED)
        record("jacobian", ref, gen.jacobian(x, *extra), np.r_[J[3:], J[:3]])
        pin.computeJointJacobiansTimeVariation(pm, data, x, v)
        Jd = pin.getFrameJacobianTimeVariation(pm, data, tool, pin.LOCAL_WORLD_ALIGNED)
        record("jacobian_dot", ref, gen.jacobian_dot(x, v, *extra), np.r_[Jd[3:], Jd[:3]])
        M = pin.crba(pm, data, x)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(num.armature)
        record("M", ref, gen.M(x, *extra), M)
        record("gravity", ref, gen.gravity(x, *extra), pin.computeGeneralizedGravity(pm, data, x))
        cq = pin.rnea(pm, data, x, v, np.zeros(num.n)) - pin.computeGeneralizedGravity(pm, data, x)
        record("coriolis", "Pinocchio, C qd", gen.coriolis(x, v, *extra) @ v, cq)
        record("coriolis", ref, gen.coriolis(x, v, *extra), pin.computeCoriolisMatrix(pm, data, x, v))
        tau_pin = pin.rnea(pm, data, x, v, a) + num.armature * a + num.friction(v)
        record("inverse_dynamics", ref, gen.inverse_dynamics(x, v, a, *extra), tau_pin)
        h = pin.rnea(pm, data, x, v, np.zeros(num.n)) + num.friction(v)
        record("forward_dynamics", ref, gen.forward_dynamics(x, v, t, *extra),
               np.linalg.solve(M, t - h))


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
