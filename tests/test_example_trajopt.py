"""examples/trajectory_optimization.py: the optimal torques, replayed on the C backend with
an independent integrator, take the Puma 560 to its goal, and every limit holds.

The optimiser's model is one RK4 step per interval of the CasADi backend's
forward_dynamics; the replay holds each interval's torque and integrates the C backend's
forward_dynamics with SciPy's adaptive DOP853 (rtol = atol = 1e-11), restarted at every
interval (the torque jumps there). What separates the two is RK4's global error, O(dt^4):
measured 5.8e-6 rad and 1.4e-5 rad/s at the goal with N = 50 (dt = 32 ms), 9.9e-5 rad
and 2.3e-4 rad/s with N = 25, 16-17x more (2^4 = 16). Hence the tolerances: 1e-4 rad and
1e-4 rad/s at N = 50, 17x and 7x the measured error, and below what one torque sample
0.1 N m off does (joint 1, interval 10: 4.1e-4 rad and 7.5e-4 rad/s at the goal, checked
by planting it).
"""

from __future__ import annotations

import importlib.util
import shutil

import numpy as np
import pytest

from eomgen import codegen
from eomgen.derive.export import generate
from tests.conftest import REPO

pytest.importorskip("casadi")
pytest.importorskip("scipy")

pytestmark = [pytest.mark.cc, pytest.mark.skipif(
    not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler")]

Q_TOL, QD_TOL = 1e-4, 1e-4      # rad, rad/s: RK4's error at N = 50, with margin (above)
LIMIT_TOL = 1e-6                # IPOPT keeps bounds to ~1e-8 (bound_relax_factor)


def _example():
    spec = importlib.util.spec_from_file_location(
        "example_trajectory_optimization", REPO / "examples" / "trajectory_optimization.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """The example module, the Puma's folder (numpy, C, CasADi), its C module and limits."""
    ex = _example()
    robot = ex.puma_robot()
    folder, _ = generate(robot, tmp_path_factory.mktemp("trajopt"), backend="numpy,c,casadi")
    return ex, folder, codegen.load(folder, backend="c"), ex.position_limits(robot)


@pytest.fixture(scope="module")
def optimal(setup):
    """The example's problem solved at its own size, N = 50."""
    ex, folder, _, limits = setup
    return ex.solve(folder, limits=limits)


def replay(c, traj):
    """The states (N + 1, 2n) at the nodes from traj's start under its torques, each held
    over its interval, by DOP853 on the C backend's forward_dynamics."""
    from scipy.integrate import solve_ivp
    n = c.n
    x = np.r_[traj.q[0], traj.qd[0]]
    states = [x]
    for k, tau in enumerate(traj.tau):
        def rhs(t, x, tau=tau):
            return np.r_[x[n:], c.forward_dynamics(x[:n], x[n:], tau)]
        sol = solve_ivp(rhs, (traj.t[k], traj.t[k + 1]), x, method="DOP853",
                        rtol=1e-11, atol=1e-11)
        assert sol.success
        x = sol.y[:, -1]
        states.append(x)
    return np.array(states)


def goal_errors(ex, c, traj):
    x = replay(c, traj)
    return np.abs(x[-1, :c.n] - ex.Q_GOAL).max(), np.abs(x[-1, c.n:]).max(), x


def test_replayed_torques_reach_the_goal_within_the_limits(setup, optimal):
    ex, _, c, (lower, upper) = setup
    traj = optimal
    assert traj.success and traj.status == "Solve_Succeeded"
    assert traj.violation < LIMIT_TOL
    n = c.n
    assert traj.q.shape == (ex.INTERVALS + 1, n) and traj.tau.shape == (ex.INTERVALS, n)

    q_err, qd_err, x = goal_errors(ex, c, traj)
    assert q_err <= Q_TOL and qd_err <= QD_TOL
    # and along the way: the replay stays on the optimiser's nodes
    assert np.abs(x[:, :n] - traj.q).max() <= Q_TOL
    assert np.abs(x[:, n:] - traj.qd).max() <= QD_TOL

    assert np.all(np.abs(traj.tau) <= ex.TAU_MAX + LIMIT_TOL)
    assert np.all(np.abs(traj.qd) <= ex.QD_MAX + LIMIT_TOL)
    assert np.all((traj.q >= lower - LIMIT_TOL) & (traj.q <= upper + LIMIT_TOL))
    # the start is the start, at rest (an equality constraint, kept to IPOPT's tolerance)
    assert np.abs(traj.q[0] - ex.Q_START).max() < 1e-8 and np.abs(traj.qd[0]).max() < 1e-8
    # the velocity limit of joint 1 is what shapes this motion: it must be active
    assert np.abs(traj.qd[:, 0]).max() > ex.QD_MAX[0] - 1e-6


def test_discretisation_error_falls_as_dt_to_the_fourth(setup, optimal):
    """Halving dt (N = 25 -> 50) divides the replay's miss at the goal by ~16: the
    optimiser's RK4 and the C backend's dynamics agree, only the step differs."""
    ex, folder, c, limits = setup
    coarse = ex.solve(folder, limits=limits, intervals=25)
    assert coarse.success and optimal.success
    e_coarse, e_fine = (max(goal_errors(ex, c, t)[:2]) for t in (coarse, optimal))
    assert e_coarse / e_fine > 10          # 2^4 = 16; 2^3 = 8 would be a lower-order method


def test_main_writes_the_figure(setup, tmp_path):
    pytest.importorskip("matplotlib")
    ex = setup[0]
    out = tmp_path / "trajopt.png"
    traj = ex.main(["--intervals", "10", "--output", str(out)])
    assert traj.success
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 5000
