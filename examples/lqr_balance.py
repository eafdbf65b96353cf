"""LQR regulation of the Puma 560 about a pose, designed on the generated linearisation.

    python examples/lqr_balance.py [--duration 3] [--output lqr_balance.png]

The pose q0 = (0, -0.6, 0.5, 0, 0.5, 0) rad (elbow bent, wrist pitched away from the
q5 = 0 singularity, inside the table's joint limits) is open-loop unstable: gravity tips
the arm away from it. It is held at rest by tau0 = gravity(q0); friction adds nothing at
qd = 0 (our convention), so (q0, 0, tau0) is an equilibrium. `linearize` gives A (12 x 12)
and B (12 x 6) there for x = [q; qd], and SciPy's continuous Riccati solver gives
tau = tau0 - K (x - x0), K = R^-1 B^T P, with Bryson's rule weights: Q = diag(1/(0.1 rad)^2
on q, 1/(1 rad/s)^2 on qd) and R = I / (10 N m)^2.

The model is the Puma 560 table with its Coulomb friction set to 0 (viscous friction and
motor inertia stay). Coulomb friction jumps at qd = 0, where the equilibrium sits, so the
linearisation can only take it as 0 (the design is the same with or without it); in the
plant it would act as an unmodelled disturbance of up to 27 N m at joint 1 and, with no
integral action in K, stop the arm wherever K (x - x0) falls below it: from this start,
joint 1 would still be 0.097 rad off after 3 s.

The closed loop is simulated on the nonlinear forward dynamics (RK4, 1 ms fixed step, the
torque held over each step) from q0 + 0.1 rad on every joint, at rest. Prints the slowest
closed-loop eigenvalue, the largest joint error at the start and at the end, and plots the
errors and torques. Needs scipy and matplotlib (pip install -e ".[examples]").
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
import scipy.linalg
import sympy as sp

from eomgen import compile_model, derive_model, load_robot

Q0 = np.array([0.0, -0.6, 0.5, 0.0, 0.5, 0.0])      # rad
OFFSET = 0.1                                         # rad, on every joint at t = 0
Q_WEIGHTS = np.r_[np.full(6, 1 / 0.1 ** 2), np.full(6, 1 / 1.0 ** 2)]   # 1/rad^2, s^2/rad^2
R_WEIGHT = 1 / 10.0 ** 2                             # 1/(N m)^2, every joint


def puma_without_coulomb(backend: str = "c"):
    """The generated Puma 560 functions, with derivatives, Coulomb friction removed."""
    robot = load_robot("puma560")
    links = tuple(dataclasses.replace(link, coulomb=(sp.S.Zero, sp.S.Zero))
                  for link in robot.links)
    model = derive_model(dataclasses.replace(robot, links=links), derivatives=True)
    return compile_model(model, backend)


def design(puma, q0):
    """tau0 (n,) holding q0 at rest, the gain K (n, 2n) and the eigenvalues (2n,) of A - B K."""
    zero = np.zeros(puma.n)
    tau0 = puma.gravity(q0)              # + friction(0) = 0: the holding torque
    A, B = puma.linearize(q0, zero, tau0)
    R = R_WEIGHT * np.eye(puma.n)
    P = scipy.linalg.solve_continuous_are(A, B, np.diag(Q_WEIGHTS), R)
    K = np.linalg.solve(R, B.T @ P)
    return tau0, K, np.linalg.eigvals(A - B @ K)


def simulate(puma, q0, tau0, K, duration: float, dt: float = 1e-3):
    """Joint errors q - q0 (steps, n) in rad and torques (steps, n) in N m, every dt."""
    steps = int(round(duration / dt))
    x0 = np.r_[q0, np.zeros(puma.n)]
    q, qd = q0 + OFFSET, np.zeros(puma.n)
    errors, torques = np.zeros((steps, puma.n)), np.zeros((steps, puma.n))

    def accel(q, qd, tau):
        return puma.forward_dynamics(q, qd, tau)
    for k in range(steps):
        tau = tau0 - K @ (np.r_[q, qd] - x0)
        errors[k], torques[k] = q - q0, tau
        # RK4 with the torque held over the step (a zero-order hold, as a real controller)
        k1q, k1v = qd, accel(q, qd, tau)
        k2q, k2v = qd + dt / 2 * k1v, accel(q + dt / 2 * k1q, qd + dt / 2 * k1v, tau)
        k3q, k3v = qd + dt / 2 * k2v, accel(q + dt / 2 * k2q, qd + dt / 2 * k2v, tau)
        k4q, k4v = qd + dt * k3v, accel(q + dt * k3q, qd + dt * k3v, tau)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return np.arange(steps) * dt, errors, torques


def plot(t, errors, torques, output):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    styles = ["-", "-", "-", "--", ":", "-."]    # the wrist joints' curves nearly coincide
    for k in range(errors.shape[1]):
        ax1.plot(t, errors[:, k], styles[k], label=f"joint {k + 1}")
        ax2.plot(t, torques[:, k], styles[k], label=f"joint {k + 1}")
    ax1.set_ylabel("joint error q - q0 (rad)")
    ax1.set_title("Puma 560, LQR about q0 from a 0.1 rad offset (nonlinear plant)")
    ax2.set_ylabel("joint torque (N m)")
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):
        ax.legend(ncol=3, fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(output, dpi=100)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--backend", default="c", choices=["c", "numpy", "auto"])
    ap.add_argument("--output", default=str(Path(__file__).with_suffix(".png")))
    args = ap.parse_args(argv)
    puma = puma_without_coulomb(args.backend)
    tau0, K, eigenvalues = design(puma, Q0)
    t, errors, torques = simulate(puma, Q0, tau0, K, args.duration)
    plot(t, errors, torques, args.output)
    slowest = eigenvalues[np.argmax(eigenvalues.real)]
    print(f"slowest closed-loop eigenvalue of A - B K: {slowest.real:.3f} "
          f"{'+-' if slowest.imag else '+'} {abs(slowest.imag):.3f}j 1/s")
    print(f"largest joint error: {np.abs(errors[0]).max():.3g} rad at start, "
          f"{np.abs(errors[-1]).max():.3g} rad after {args.duration:g} s")
    print(args.output)
    return errors, torques, eigenvalues


if __name__ == "__main__":
    main()
