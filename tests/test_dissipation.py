"""Dissipation in the derivation: viscous friction is dDelta/dqd of Rayleigh's function,
Coulomb friction a generalized force, and the lecture's steps (`eomgen show --steps`)
end in d/dt(dT/dqd) - dT/dq + dV/dq + dDelta/dqd + tau_C = tau. Expected values are
written out by hand here (the drives' closed form, the planar 3R arm's energies) or come
from finite differences of freshly generated code."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from eomgen import load_robot
from eomgen.derive import symbols as S
from eomgen.derive.core.evaluate import Evaluator, state_values
from eomgen.derive.export import generate, load
from eomgen.derive.model import derive_model
from eomgen.derive.verify.numeric import NumericRobot
from tests.conftest import REPO, rel

DATA = REPO / "tests" / "data"
FRICTION3R = DATA / "planar3r_friction.toml"
# the drives of planar3r_friction.toml: gear ratio G, viscous B, Coulomb (Tc+, Tc-)
DRIVES = [(2.0, 0.25, (0.3, -0.2)), (-3.0, 0.1, (0.0, 0.0)), (1.0, 0.5, (0.4, -0.4))]


def _hand_friction(v):
    """G^2 B qd + |G| Tc(sign qd), joint by joint, written out for the table above."""
    out = []
    for (G, B, (tp, tn)), x in zip(DRIVES, v):
        out.append(G * G * B * x + abs(G) * (tp if x > 0 else tn if x < 0 else 0.0))
    return np.array(out)


def _numbers(model, expr, q, qd, qdd=None):
    n = model.robot.n
    values = state_values(n, q, qd, np.zeros(n) if qdd is None else qdd)
    ev = Evaluator(values, model.program.definitions)
    return np.array(ev.matrix(sp.Matrix(expr)), float).ravel()


def test_friction_is_the_gradient_of_rayleigh_plus_coulomb():
    """model.friction = dDelta/dqd + Coulomb against the drives' closed form, at rates
    of both signs and at rest (joint by joint, so one wrong branch shows)."""
    model = derive_model(load_robot(FRICTION3R))
    _, qd, _ = S.joint_symbols(3)
    D = sp.diag(*[G * G * B for G, B, _ in DRIVES])
    v = sp.Matrix(qd)
    assert sp.expand(model.Delta - (v.T * D * v)[0, 0] / 2) == 0
    for rates in ([0.7, -1.3, 0.0], [-0.4, 0.0, 2.5], [0.0, 0.9, -0.6]):
        got = _numbers(model, model.friction, np.zeros(3), np.array(rates))
        assert rel(got, _hand_friction(rates)) < 1e-14, rates


@pytest.mark.parametrize("table", ["friction2r.toml", "planar3r_friction.toml"])
def test_power_balance_of_fresh_code(tmp_path, table):
    """Along any motion, tau . qd = dE/dt + 2 Delta + qd . tau_C, with tau from freshly
    generated inverse_dynamics, E = T + V from its energies differentiated by central
    differences, Delta the model's (checked against the plain numpy reference's
    1/2 qd . G^2 B qd) and the Coulomb power from that reference."""
    robot = load_robot(DATA / table)
    model = derive_model(robot)
    folder, _ = generate(robot, tmp_path, model=model, backend=[])
    gen = load(folder, backend="numpy")
    num = NumericRobot(robot)
    rng = np.random.default_rng(71)
    for _ in range(4):
        q, v, a = rng.uniform(-1.5, 1.5, (3, robot.n))
        v[rng.integers(robot.n)] *= -1               # rates of both signs
        h = 1e-6

        def energy(t):
            y, yd = q + v * t + a * t * t / 2, v + a * t
            return gen.kinetic_energy(y, yd) + gen.potential_energy(y)
        dE = (energy(h) - energy(-h)) / (2 * h)
        viscous = num.viscous * v                    # G^2 B qd
        coulomb = num.friction(v) - viscous
        Pi = float(gen.inverse_dynamics(q, v, a) @ v)
        Delta = _numbers(model, [model.Delta], q, v)[0]        # the model's own Delta
        assert Delta == pytest.approx(0.5 * v @ viscous, rel=1e-13)
        assert abs(Pi - (dE + 2 * Delta + v @ coulomb)) < 1e-7 * max(1.0, abs(Pi))


def _hand_3r(q, qd, qdd):
    """The planar 3R arm of planar3r_friction.toml by hand: 1 m, 1 kg rods with the mass
    centre at mid-length and inertia 1/12 about it; gravity 9.81 along -y."""
    c = []
    for i in range(3):
        phis = [sum(q[:k + 1]) for k in range(i + 1)]
        x = sum(sp.cos(p) for p in phis[:-1]) + sp.cos(phis[-1]) / 2
        y = sum(sp.sin(p) for p in phis[:-1]) + sp.sin(phis[-1]) / 2
        c.append((x, y))
    rate = lambda e: sum(sp.diff(e, qj) * vj for qj, vj in zip(q, qd))  # noqa: E731
    T = sum((rate(x) ** 2 + rate(y) ** 2) / 2 + sp.Rational(1, 24) * sum(qd[:i + 1]) ** 2
            for i, (x, y) in enumerate(c))
    V = sp.Float(9.81) * sum(y for _, y in c)
    Delta = sum(G * G * B * v ** 2 for (G, B, _), v in zip(DRIVES, qd)) / 2
    p = sp.Matrix([sp.diff(T, v) for v in qd])
    M = p.jacobian(qd)
    ddt_p = sp.Matrix([rate(e) + sum(sp.diff(e, v) * a for v, a in zip(qd, qdd)) for e in p])
    dTdq = sp.Matrix([sp.diff(T, x) for x in q])
    dVdq = sp.Matrix([sp.diff(V, x) for x in q])
    dDelta = sp.Matrix([sp.diff(Delta, v) for v in qd])
    return {"T": T, "M": M, "V": V, "L": T - V, "p": p, "ddt_p": ddt_p, "dTdq": dTdq,
            "dVdq": dVdq, "Delta": Delta, "dDelta": dDelta}


@pytest.mark.slow
def test_steps_of_the_planar_3r_arm_with_friction():
    """`eomgen show --steps` for the 3R arm with drives, each step against the closed form
    above at seeded states; the last step is also the numpy reference's RNEA."""
    from eomgen.derive.present.steps import steps
    robot = load_robot(FRICTION3R)
    model = derive_model(robot)
    q, qd, qdd = S.joint_symbols(3)
    hand = _hand_3r(q, qd, qdd)
    got = dict(steps(model))
    titles = list(got)
    key = {"T": "4)", "M": "   generalized inertia matrix", "V": "5)", "L": "6) Lagrangian",
           "p": "7) generalized momentum", "ddt_p": "9) d/dt", "dTdq": "10)", "dVdq": "11)",
           "Delta": "12) dissipation function", "dDelta": "13)"}
    num = NumericRobot(robot)
    rng = np.random.default_rng(72)
    for _ in range(3):
        x, v, a = rng.uniform(-1.5, 1.5, (3, 3))
        v[1] = -abs(v[1])
        at = {**dict(zip(q, x)), **dict(zip(qd, v)), **dict(zip(qdd, a))}
        value = lambda e: np.array(  # noqa: E731
            sp.Matrix(e if isinstance(e, sp.MatrixBase) else [e]).subs(at), float)
        for name, prefix in key.items():
            (title,) = [t for t in titles if t.startswith(prefix)]
            assert rel(value(got[title]), value(hand[name])) < 1e-12, title
        (coulomb,) = [t for t in titles if "Coulomb friction" in t]
        assert rel(value(got[coulomb]).ravel(), _hand_friction(v) - np.array(
            [G * G * B * y for (G, B, _), y in zip(DRIVES, v)])) < 1e-14
        (eom,) = [t for t in titles if t.startswith("15) equations of motion")]
        assert "∂Δ/∂q̇ + τ_C = τ" in eom
        want = value(hand["ddt_p"] - hand["dTdq"] + hand["dVdq"] + hand["dDelta"]).ravel() \
            + value(got[coulomb]).ravel()
        assert rel(value(got[eom]).ravel(), want) < 1e-12
        assert rel(want, num.rnea(x, v, a)) < 1e-12
