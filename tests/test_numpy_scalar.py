"""The numpy backend's one-state path (Python floats and math): the same numbers as its
batch path (numpy on arrays), which is other code, for every function of every kind."""

from __future__ import annotations

import numpy as np
import pytest

from eomgen import load_robot
from tests.conftest import CASES, as_tuple, call_arguments, rel


@pytest.mark.parametrize("name, symbolic", CASES)
def test_one_state_equals_its_row_of_a_batch(fresh_module, monkeypatch, name, symbolic):
    """Each straight-line function's one-state code (_<f>_1) is what answers a state: a
    ValueError in it would fall back to the array path and compare that with itself."""
    robot = load_robot(name)
    gen = fresh_module(name, "numpy", symbolic)
    answered: list[str] = []

    def spy(fname, real):
        def one_state(*args):
            result = real(*args)         # raises through: the test sees no fallback
            answered.append(fname)
            return result
        return one_state
    scalar = [f for f in gen.__all__ if hasattr(gen, f"_{f}_1")]
    assert "inverse_dynamics" in scalar and "M" in scalar
    for fname in scalar:
        monkeypatch.setattr(gen, f"_{fname}_1", spy(fname, getattr(gen, f"_{fname}_1")))
    for k, fname in enumerate(f for f in gen.__all__ if callable(getattr(gen, f))):
        f = getattr(gen, fname)
        batch_args = call_arguments(robot, gen, f, seed=40 + k, count=3)
        batch = as_tuple(f(*batch_args))
        answered.clear()
        for i in range(3):
            one = as_tuple(f(*[a[i] if a.ndim == 2 else a for a in batch_args]))
            for o, b in zip(one, batch):
                assert o.dtype == np.float64 and o.shape == b.shape[1:], fname
                assert rel(o, b[i]) < 1e-14, fname
        if fname in scalar:
            assert answered == [fname] * 3, fname


def test_the_scalar_path_is_taken_for_one_state_only(fresh_module, monkeypatch):
    gen = fresh_module("planar3r", "numpy")
    calls = []
    real = gen._inverse_dynamics_1
    monkeypatch.setattr(gen, "_inverse_dynamics_1", lambda *a: calls.append(a) or real(*a))
    q = np.array([0.1, 0.2, 0.3])
    gen.inverse_dynamics(q, q, q)
    gen.inverse_dynamics(q[None], q, q)            # a batch axis: the array path
    assert len(calls) == 1 and all(isinstance(x, float) for x in calls[0])


def test_one_singular_state_raises_like_a_batch(fresh_module):
    gen = fresh_module("planar3r", "numpy", symbolic=True)
    q, zero = np.array([0.1, 0.2, 0.3]), np.zeros(len(gen.param_names))
    for args in ((q, q, q, zero), (q[None], q, q, zero)):
        with pytest.raises(np.linalg.LinAlgError, match="singular matrix at 1 of 1 states"):
            gen.forward_dynamics(*args)


def test_inf_and_threads_behave_as_the_batch_path_and_c(fresh_module):
    """math raises on inf where numpy gives NaN: one state with an inf takes the array
    path; threads= is checked as in C (and ignored)."""
    gen = fresh_module("planar3r", "numpy")
    q = np.array([0.1, np.inf, 0.3])         # M depends on q2 (not on q1)
    with pytest.raises(ValueError):
        gen._M_1(*q.tolist())                 # the scalar path cannot take it
    one, batch = gen.M(q), gen.M(q[None])[0]
    assert np.isnan(one).any() and np.array_equal(one, batch, equal_nan=True)
    assert np.array_equal(gen.M(q[1:].tolist() + [0.1], threads=2), gen.M([0.2, 0.3, 0.1]))
    for bad, error in ((0, ValueError), (True, TypeError), (1.5, TypeError)):
        with pytest.raises(error, match="threads must be a positive integer"):
            gen.M([0.1, 0.2, 0.3], threads=bad)
    assert gen.M([0.1, 0.2, 0.3], threads=np.int64(3)).shape == (3, 3)
