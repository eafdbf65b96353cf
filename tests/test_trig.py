"""eomgen.derive.core.trig.pythagoras: s_i² + c_i² = 1 in sums, and what it saves in the code."""

from __future__ import annotations

import sympy as sp

from eomgen import load_robot
from eomgen.derive.core.trig import pythagoras
from eomgen.derive.export import module_spec
from eomgen.derive.model import derive_model
from eomgen.codegen.lower import lower

s1, c1, s2, c2, a, b = sp.symbols("s1 c1 s2 c2 a b", real=True)
x = sp.Symbol("x", real=True)


def test_pairs_of_the_same_factor_and_joint():
    assert pythagoras(0.5 * s1**2 + 0.5 * c1**2 + a) == a + 0.5
    assert pythagoras(a * b * s1**2 + a * b * c1**2 - b) == a * b - b
    assert pythagoras(a * (s1**2 + c1**2) + 1) == a + 1          # a sum inside a product
    assert pythagoras(s1**2 * c1**2 + s1**2 + c1**2) == s1**2 * c1**2 + 1
    assert pythagoras(s1**2 + c1**2 + s1**2 * a + c1**2 * a) == a + 1
    # what one round leaves pairs again: (s1² + c1²)(s2² + c2²) a expanded is a
    assert pythagoras(a * s1**2 * s2**2 + a * c1**2 * s2**2 + a * s1**2 * c2**2
                      + a * c1**2 * c2**2) == a
    # a term that could pair under two joints pairs once
    assert pythagoras(s1**2 * s2**2 + c1**2 * s2**2 + s1**2 * c2**2) == s2**2 + s1**2 * c2**2 \
        or pythagoras(s1**2 * s2**2 + c1**2 * s2**2 + s1**2 * c2**2) == s1**2 + c1**2 * s2**2


def test_untouched_trees_are_returned_as_they_are():
    e = sp.Mul(2, sp.Add(a, b), evaluate=False)      # no square: not even re-evaluated
    assert pythagoras(e) is e
    e = sp.Add(a * s1**2, sp.Mul(2, sp.Add(a, b), evaluate=False), evaluate=False)
    assert pythagoras(e) is e


def test_everything_else_unchanged():
    for e in [s1**2 + c2**2,                 # different joints
              2 * s1**2 + 3 * c1**2,         # different factors
              a * s1**2 + b * c1**2,
              s1**2 - c1**2,
              s1 + c1, s1**4 + c1**4,
              sp.sin(x)**2 + sp.cos(x)**2,   # functions: the derivations never make them
              a + b]:
        assert pythagoras(e) == e


def test_exact_at_random_angles():
    import random
    rng = random.Random(5)
    e = (0.3 * s1**2 * s2 + 0.3 * c1**2 * s2 + a * c2**2 + a * s2**2 * b
         + (b * s1**2 + b * c1**2) * c2)
    for _ in range(20):
        t1, t2, va, vb = (rng.uniform(-3, 3) for _ in range(4))
        values = {s1: sp.sin(t1), c1: sp.cos(t1), s2: sp.sin(t2), c2: sp.cos(t2), a: va, b: vb}
        assert abs(float(e.subs(values)) - float(pythagoras(e).subs(values))) < 1e-12


def test_puma_wrist_needs_no_sixth_angle():
    """The Puma 560's last link is symmetric about its axis (Ixx = Iyy), so M does not
    depend on q6: with the identity, its code computes neither sin q6 nor cos q6."""
    model = derive_model(load_robot("puma560"))
    spec = {f.name: f for f in module_spec(model).functions}
    text = str([e for _, e in lower(spec["M"]).temporaries]
               + list(lower(spec["M"]).spec.entries))
    assert "s6" not in text and "c6" not in text
    assert lower(spec["M"]).ops.functions == 8         # sin and cos of q2..q5


def test_coriolis_reads_named_half_velocities_from_four_joints():
    """C's entries read q̇_i / 2 named once (from derive.dynamics.lagrange.HALVED_FROM
    joints): the Puma 560's coriolis needs no halving per entry, and C q̇ is still
    Ṁ q̇ − ∂T/∂q (the numbers are checked against Pinocchio elsewhere)."""
    from eomgen.derive.core.program import Program
    from eomgen.derive.dynamics.lagrange import HALVED_FROM
    program = Program()
    half = sp.Symbol("qd1", real=True) / 2
    assert program.bind("_x", half) == half                  # too small to name...
    assert program.bind("_h", half, always=True) == sp.Symbol("_h", real=True)   # ...unless asked
    assert program.bind("_a", a, always=True) == a           # an atom never
    model = derive_model(load_robot("puma560"))
    assert model.robot.n >= HALVED_FROM
    names = {str(s) for s in model.forms.C.free_symbols}        # as derived, not written out
    assert {f"_hqd{i}" for i in range(1, 7)} <= names
