"""A minimum-effort point-to-point motion of the Puma 560 with CasADi and IPOPT, on the
generated CasADi backend.

    python examples/trajectory_optimization.py [--duration 1.6] [--intervals 50]
                                               [--output trajectory_optimization.png]

The arm moves from rest at Q_START to rest at Q_GOAL in a fixed time T, minimising the
effort sum_k |tau_k|^2 dt (not the time: T is given). Direct multiple shooting in
casadi.Opti: the state x = [q; qd] at N + 1 nodes and the torque at N intervals are the
variables, the torque is held over each interval, and each interval's end must equal one
RK4 step of the generated `forward_dynamics` from its start (a casadi.Function, so CasADi
differentiates it and IPOPT gets exact Jacobians and Hessians). Every node stays within:

    position  the table's joint limits (Corke's Puma560 model, from Wang & Chen 1991)
    velocity  1.92, 1.51, 2.40, 5.34, 5.09, 5.74 rad/s: Corke, "Visual Control of
              Robots" (1996), Table 2.21, the load-referenced speeds at which the motors
              saturate (quoted second-hand; not checked against the book here)
    torque    97.6, 186.4, 89.4, 24.2, 20.1, 21.3 N m: Armstrong, Khatib and Burdick,
              ICRA 1986, Table 7, maximum joint torques (quoted second-hand, likewise)

The limits are imposed at the nodes only. In 1.6 s the motion rides joint 1's velocity
limit from 0.64 s to 1.06 s; the torques stay below 42 % of theirs. The model is
the Puma 560 table with its Coulomb friction set to 0 (viscous friction and motor inertia
stay): Coulomb friction jumps at qd = 0, where the motion starts and ends, and IPOPT needs
smooth constraints (examples/lqr_balance.py drops it for the same reason).

Generates the module (numpy and CasADi) into a temporary folder, prints IPOPT's status,
iterations, wall time, the objective and the largest constraint violation, and plots q,
qd and tau with their limits. Needs casadi (IPOPT ships in its wheel) and matplotlib.
tests/test_example_trajopt.py replays the torques on the C backend with SciPy's DOP853.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import sympy as sp

import eomgen
from eomgen import generate, load_robot

Q_START = np.array([-1.2, 0.4, -1.4, -0.6, 0.7, -0.5])    # rad
Q_GOAL = np.array([1.0, 1.3, -2.6, 0.6, -0.5, 1.2])       # rad
QD_MAX = np.array([1.92, 1.51, 2.40, 5.34, 5.09, 5.74])   # rad/s, Corke 1996, Table 2.21
TAU_MAX = np.array([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])  # N m, Armstrong et al. 1986
DURATION = 1.6                                             # s
INTERVALS = 50


class Trajectory(NamedTuple):
    """The optimal motion: t (N + 1,) s; q (N + 1, n) rad and qd (N + 1, n) rad/s at the
    nodes; tau (N, n) N m, held over [t_k, t_k+1); IPOPT's status and statistics."""
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    status: str
    success: bool
    iterations: int
    seconds: float
    objective: float
    violation: float


def puma_robot():
    """The Puma 560 table without Coulomb friction (see the module docstring)."""
    robot = load_robot("puma560")
    links = tuple(dataclasses.replace(link, coulomb=(sp.S.Zero, sp.S.Zero))
                  for link in robot.links)
    return dataclasses.replace(robot, links=links)


def position_limits(robot):
    """(lower, upper) joint limits, each (n,), rad, from the table."""
    return tuple(np.array(side) for side in zip(*(link.limits for link in robot.links)))


def rk4_step(puma, dt: float):
    """One RK4 step x_k+1 = F(x_k, tau_k) of x = [q; qd] (2n x 1), tau held, as a
    casadi.Function of SX (the generated functions inline into it)."""
    import casadi
    n = puma.n
    x, u = casadi.SX.sym("x", 2 * n), casadi.SX.sym("tau", n)

    def f(x):
        return casadi.vertcat(x[n:], puma.forward_dynamics(x[:n], x[n:], u))
    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    return casadi.Function("rk4", [x, u], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
                           ["x", "tau"], ["x_next"])


def solve(puma, q_start=Q_START, q_goal=Q_GOAL, *, limits, duration: float = DURATION,
          intervals: int = INTERVALS, qd_max=QD_MAX, tau_max=TAU_MAX) -> Trajectory:
    """The minimum-effort rest-to-rest motion from q_start to q_goal (n,) in `duration` s.

    `puma` is the CasADi module (eomgen.load(folder, backend="casadi")) or its folder;
    `limits` the (lower, upper) joint positions, each (n,)."""
    import casadi
    if isinstance(puma, (str, Path)):
        puma = eomgen.load(puma, backend="casadi")
    n, N, dt = puma.n, intervals, duration / intervals
    lower, upper = (np.asarray(side, float) for side in limits)
    qd_max, tau_max = np.asarray(qd_max, float), np.asarray(tau_max, float)

    opti = casadi.Opti()
    X = opti.variable(2 * n, N + 1)
    U = opti.variable(n, N)
    # the N steps as one mapped call: one expression graph, not N copies of it
    opti.subject_to(X[:, 1:] == rk4_step(puma, dt).map(N)(X[:, :-1], U))
    opti.subject_to(X[:, 0] == np.r_[q_start, np.zeros(n)])
    opti.subject_to(X[:, N] == np.r_[q_goal, np.zeros(n)])
    opti.subject_to(opti.bounded(np.tile(lower[:, None], N + 1), X[:n, :],
                                 np.tile(upper[:, None], N + 1)))
    opti.subject_to(opti.bounded(-np.tile(qd_max[:, None], N + 1), X[n:, :],
                                 np.tile(qd_max[:, None], N + 1)))
    opti.subject_to(opti.bounded(-np.tile(tau_max[:, None], N), U, np.tile(tau_max[:, None], N)))
    opti.minimize(dt * casadi.sumsqr(U))

    # Initial guess: the rest-to-rest cubic and the torque that would hold it up
    s = np.linspace(0, 1, N + 1)[:, None]
    q0 = q_start + (q_goal - q_start) * (3 * s**2 - 2 * s**3)
    qd0 = (q_goal - q_start) * (6 * s - 6 * s**2) / duration
    opti.set_initial(X, np.c_[q0, qd0].T)
    opti.set_initial(U, np.array(puma.gravity.map(N)(q0[:-1].T)))

    # error_on_fail False: a failed solve returns, and its status is reported
    opti.solver("ipopt", {"print_time": False, "error_on_fail": False},
                {"print_level": 0, "sb": "yes"})
    start = time.perf_counter()
    sol = opti.solve()
    seconds = time.perf_counter() - start
    stats = sol.stats()
    g, lbg, ubg = (np.atleast_1d(sol.value(e)) for e in (opti.g, opti.lbg, opti.ubg))
    violation = float(np.max(np.r_[0.0, lbg - g, g - ubg]))
    x, tau = sol.value(X).T, np.atleast_2d(sol.value(U).T)
    return Trajectory(t=np.linspace(0, duration, N + 1), q=x[:, :n], qd=x[:, n:], tau=tau,
                      status=stats["return_status"], success=bool(stats["success"]),
                      iterations=int(stats["iter_count"]), seconds=seconds,
                      objective=float(sol.value(opti.f)), violation=violation)


def plot(traj: Trajectory, limits, output, qd_max=QD_MAX, tau_max=TAU_MAX):
    """q, qd and tau (rows) of each joint (columns), each panel scaled to its limits."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = traj.q.shape[1]
    t, tau_t = traj.t, np.r_[traj.tau, traj.tau[-1:]]      # tau is held over each interval
    rows = [(traj.q, limits, "q (rad)"), (traj.qd, (-qd_max, qd_max), "qd (rad/s)"),
            (tau_t, (-tau_max, tau_max), "tau (N m)")]
    fig, axes = plt.subplots(3, n, figsize=(2.2 * n, 6.5), sharex=True)
    for r, (y, (lo, hi), label) in enumerate(rows):
        for k in range(n):
            ax = axes[r, k]
            if r == 2:
                ax.step(t, y[:, k], where="post", color=f"C{r}")
            else:
                ax.plot(t, y[:, k], ".-", ms=2.5, lw=1, color=f"C{r}")
            ax.axhline(lo[k], color="k", ls="--", lw=0.8)
            ax.axhline(hi[k], color="k", ls="--", lw=0.8)
            pad = 0.08 * (hi[k] - lo[k])
            ax.set_ylim(lo[k] - pad, hi[k] + pad)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=8)
            if r == 0:
                ax.set_title(f"joint {k + 1}", fontsize=10)
            if k == 0:
                ax.set_ylabel(label)
            if r == 2:
                ax.set_xlabel("time (s)")
    fig.suptitle(f"Puma 560, minimum-effort rest-to-rest motion in {t[-1]:g} s, "
                 f"{len(t) - 1} RK4 intervals (dashed: limits)")
    fig.tight_layout()
    fig.savefig(output, dpi=100)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=DURATION, help="T, s")
    ap.add_argument("--intervals", type=int, default=INTERVALS, help="N")
    ap.add_argument("--output", default=str(Path(__file__).with_suffix(".png")))
    args = ap.parse_args(argv)
    robot = puma_robot()
    limits = position_limits(robot)
    with tempfile.TemporaryDirectory() as tmp:
        folder, _ = generate(robot, tmp, backend="numpy,casadi")
        puma = eomgen.load(folder, backend="casadi")
    traj = solve(puma, limits=limits, duration=args.duration, intervals=args.intervals)
    plot(traj, limits, args.output)
    print(f"IPOPT: {traj.status} after {traj.iterations} iterations, {traj.seconds:.2f} s")
    print(f"objective sum |tau|^2 dt = {traj.objective:.6g} N^2 m^2 s, "
          f"largest constraint violation {traj.violation:.2g}")
    print(f"peak |qd| / limit {np.max(np.abs(traj.qd) / QD_MAX):.3f}, "
          f"peak |tau| / limit {np.max(np.abs(traj.tau) / TAU_MAX):.3f}")
    print(args.output)
    return traj


if __name__ == "__main__":
    main()
