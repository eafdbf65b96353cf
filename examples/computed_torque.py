"""Computed-torque tracking on the Puma 560 with the C backend.

    python examples/computed_torque.py [--duration 3] [--output computed_torque.png]

The controller tau = M(q) (qdd_d + Kd e_dot + Kp e) + h(q, qd) (h = nonlinear_effects,
with the friction in it taken at the desired velocity) runs at 1 kHz; the plant is the generated forward dynamics, integrated by RK4 at the same
rate, starting 0.1 rad off the trajectory. Prints the control-loop time per step and the
final tracking error; plots the error. Needs matplotlib for the plot.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import eomgen

REPO = Path(__file__).resolve().parent.parent
KP, KD = 100.0, 20.0                     # critically damped, 10 rad/s


def desired(t):
    w = np.array([0.8, 0.6, 0.9, 1.2, 1.0, 1.4])
    a = np.array([0.5, 0.4, 0.4, 0.6, 0.5, 0.7])
    return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)


def simulate(duration: float, backend: str = "c", dt: float = 1e-3):
    puma = eomgen.load(REPO / "generated" / "puma560", backend=backend)
    steps = int(round(duration / dt))
    q, qd = desired(0.0)[0] + 0.1, desired(0.0)[1].copy()
    errors = np.zeros((steps, 6))
    control_time = 0.0

    def accel(q, qd, tau):
        return puma.forward_dynamics(q, qd, tau)
    for k in range(steps):
        t = k * dt
        qdes, qddes, qdddes = desired(t)
        start = time.perf_counter()
        e, edot = qdes - q, qddes - qd
        # friction is fed forward at the desired velocity: at the measured one its Coulomb
        # part flips sign with every zero crossing of a 1 kHz sampled velocity (chatter)
        tau = (puma.M(q) @ (qdddes + KD * edot + KP * e) + puma.nonlinear_effects(q, qd)
               - puma.friction(qd) + puma.friction(qddes))
        control_time += time.perf_counter() - start
        errors[k] = e
        # RK4 with the torque held over the step (a zero-order hold, as a real controller)
        k1q, k1v = qd, accel(q, qd, tau)
        k2q, k2v = qd + dt / 2 * k1v, accel(q + dt / 2 * k1q, qd + dt / 2 * k1v, tau)
        k3q, k3v = qd + dt / 2 * k2v, accel(q + dt / 2 * k2q, qd + dt / 2 * k2v, tau)
        k4q, k4v = qd + dt * k3v, accel(q + dt * k3q, qd + dt * k3v, tau)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return np.arange(steps) * dt, errors, control_time / steps, puma.backend


def plot(t, errors, output):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for k in range(6):
        ax.semilogy(t, np.maximum(np.abs(errors[:, k]), 1e-16), label=f"joint {k + 1}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("|tracking error| (rad)")
    ax.set_title("Puma 560, computed-torque control from a 0.1 rad offset")
    ax.legend(ncol=3, fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(output, dpi=100)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--backend", default="c", choices=["c", "numpy", "auto"])
    ap.add_argument("--output", default="computed_torque.png")
    args = ap.parse_args(argv)
    t, errors, per_step, backend = simulate(args.duration, args.backend)
    plot(t, errors, args.output)
    print(f"{backend} backend: control law (M, nonlinear_effects, friction x2) "
          f"{per_step * 1e6:.1f} us per 1 kHz step")
    print(f"tracking error: {np.abs(errors[0]).max():.3g} rad at start, "
          f"{np.abs(errors[-1]).max():.3g} rad after {args.duration:g} s")
    print(args.output)
    return errors, per_step


if __name__ == "__main__":
    main()
