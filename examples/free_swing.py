"""Free swing of the planar 3R arm: integrate the generated forward dynamics with SciPy
and check that the total energy T + V is conserved (no friction, no torque).

    python examples/free_swing.py [--duration 10] [--output free_swing.png]

Needs scipy and matplotlib (pip install -e ".[examples]"). Prints the largest relative
energy drift |E(t) - E(0)| / |E(0)|; with rtol = atol = 1e-12 it stays below 1e-8.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import eomgen

REPO = Path(__file__).resolve().parent.parent


def simulate(duration: float, q0=(0.5, -0.3, 0.8)):
    arm = eomgen.load(REPO / "generated" / "planar3r", backend="numpy")
    zero = np.zeros(arm.n)

    def rhs(t, x):
        q, qd = x[: arm.n], x[arm.n:]
        return np.r_[qd, arm.forward_dynamics(q, qd, zero)]

    sol = solve_ivp(rhs, (0, duration), np.r_[q0, zero], method="DOP853", rtol=1e-12,
                    atol=1e-12, dense_output=True)
    t = np.linspace(0, duration, 500)
    x = sol.sol(t).T
    q, qd = x[:, : arm.n], x[:, arm.n:]
    energy = arm.kinetic_energy(q, qd) + arm.potential_energy(q)
    drift = np.abs(energy - energy[0]) / abs(energy[0])
    return t, q, drift


def plot(t, q, drift, output):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for k in range(q.shape[1]):
        ax1.plot(t, q[:, k], label=f"θ{k + 1}")
    ax1.set_ylabel("joint angle (rad)")
    ax1.set_title("planar 3R, free swing from rest")
    ax1.legend()
    ax2.semilogy(t[1:], np.maximum(drift[1:], 1e-17))
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("|E(t) - E(0)| / |E(0)|")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(output, dpi=100)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--output", default="free_swing.png")
    args = ap.parse_args(argv)
    t, q, drift = simulate(args.duration)
    plot(t, q, drift, args.output)
    print(f"largest relative energy drift over {args.duration:g} s: {drift.max():.3g}")
    print(args.output)
    return drift.max()


if __name__ == "__main__":
    main()
