"""Identify the Puma 560's base parameters from simulated noisy torques, and predict the
torques of a second trajectory.

    python examples/identification.py [--noise 0.01] [--output identification.png]

Generates the Puma 560 with its regressor into a temporary folder, simulates torques along
a Fourier-series excitation with Gaussian noise (a fraction `noise` of the largest
torque), solves the least-squares problem Y_b pi_b = tau, and plots measured against
predicted torques on a second trajectory. Needs matplotlib for the plot.
"""

from __future__ import annotations

import argparse
import tempfile

import numpy as np

import eomgen
from eomgen import derive_model, generate, load_robot


def trajectory(rng, samples=1000, duration=10.0):
    """Five harmonics of 0.1 Hz on every joint, random amplitudes and phases."""
    t = np.linspace(0, duration, samples)[:, None, None]
    k = np.arange(1, 6)
    amp, ph = rng.uniform(0.2, 0.8, (6, 5)) / k, rng.uniform(0, 2 * np.pi, (6, 5))
    w = 2 * np.pi * 0.1 * k
    s, c = np.sin(w * t + ph), np.cos(w * t + ph)
    return t[:, 0, 0], ((amp * s).sum(-1), (amp * w * c).sum(-1), (-amp * w**2 * s).sum(-1))


def identify(noise: float, seed: int = 0):
    robot = load_robot("puma560")
    with tempfile.TemporaryDirectory() as tmp:
        folder, _ = generate(robot, tmp, model=derive_model(robot, regressor=True),
                             backend="numpy")
        puma = eomgen.load(folder, backend="numpy")
        rng = np.random.default_rng(seed)
        _, (q, qd, qdd) = trajectory(rng)
        tau = puma.inverse_dynamics(q, qd, qdd)
        sigma = noise * np.abs(tau).max()
        measured = tau + rng.normal(scale=sigma, size=tau.shape)
        Yb = puma.base_regressor(q, qd, qdd).reshape(-1, len(puma.base_parameters))
        pi_b = np.linalg.lstsq(Yb, measured.ravel(), rcond=None)[0]
        t2, (q2, qd2, qdd2) = trajectory(rng)
        actual = puma.inverse_dynamics(q2, qd2, qdd2)
        measured2 = actual + rng.normal(scale=sigma, size=actual.shape)
        predicted = puma.base_regressor(q2, qd2, qdd2) @ pi_b
        return t2, measured2, predicted, actual, pi_b, np.array(puma.base_parameters), sigma


def plot(t, measured, predicted, output):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    for k, ax in enumerate(axes.T.ravel()):
        ax.plot(t, measured[:, k], ".", ms=2, color="grey", label="measured")
        ax.plot(t, predicted[:, k], lw=1.5, label="predicted")
        ax.set_ylabel(f"τ{k + 1} (N m)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Puma 560: torques of a second trajectory from identified base parameters")
    fig.tight_layout()
    fig.savefig(output, dpi=100)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--output", default="identification.png")
    args = ap.parse_args(argv)
    t, measured, predicted, actual, pi_b, true_b, sigma = identify(args.noise)
    plot(t, measured, predicted, args.output)
    rms = float(np.sqrt(np.mean((predicted - actual) ** 2)))
    print(f"{len(pi_b)} base parameters; prediction error on the second trajectory: rms "
          f"{rms:.3g} N m (noise sigma {sigma:.3g} N m)")
    print(args.output)
    return rms, sigma


if __name__ == "__main__":
    main()
