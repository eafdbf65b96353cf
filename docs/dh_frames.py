"""Draw docs/dh_frames.png: the standard Denavit-Hartenberg parameters of one link.

    python docs/dh_frames.py          (needs matplotlib)

Frame {i} follows from frame {i-1} by Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i): joint i
turns about (or slides along) z_{i-1}; x_i is the common normal of z_{i-1} and z_i.
"""

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def main():
    a, alpha, d, theta = 1.2, np.radians(60), 0.8, np.radians(45)
    o0, R0 = np.zeros(3), np.eye(3)
    p_d = o0 + d * R0[:, 2]                       # after Tz(d)
    R_theta = R0 @ rz(theta)
    o1 = p_d + a * R_theta[:, 0]                  # after Tx(a)
    R1 = R_theta @ rx(alpha)
    fig = plt.figure(figsize=(6.5, 5.5))
    ax = fig.add_subplot(projection="3d")

    def arrow(o, v, color, label, lw=2.5):
        ax.quiver(*o, *v, color=color, lw=lw, arrow_length_ratio=0.12)
        ax.text(*(o + 1.12 * v), label, color=color, fontsize=12)
    arrow(o0, 0.9 * R0[:, 0], "tab:red", "$x_{i-1}$")
    arrow(o0, 1.6 * R0[:, 2], "tab:blue", "$z_{i-1}$ (joint $i$)")
    arrow(o1, 0.8 * R1[:, 0], "tab:red", "$x_i$")
    arrow(o1, 0.9 * R1[:, 2], "tab:blue", "$z_i$")
    ax.plot(*zip(o0, p_d), color="k", lw=1.5, ls="--")
    ax.text(*(0.5 * (o0 + p_d) + [0.08, 0, 0]), "$d_i$", fontsize=13)
    ax.plot(*zip(p_d, o1), color="k", lw=1.5, ls="--")
    ax.text(*(0.5 * (p_d + o1) + [0, 0, 0.08]), "$a_i$", fontsize=13)
    ts = np.linspace(0, theta, 30)                # theta: x_{i-1} to x_i about z_{i-1}
    arc = np.array([p_d + 0.45 * (np.cos(t) * R0[:, 0] + np.sin(t) * R0[:, 1]) for t in ts])
    ax.plot(*arc.T, color="tab:green", lw=2)
    ax.plot(*zip(p_d, p_d + 0.5 * R0[:, 0]), color="tab:green", lw=1, ls=":")
    ax.text(*(arc[len(arc) // 2] + [0.05, 0.05, 0.05]), r"$\theta_i$", color="tab:green", fontsize=13)
    ts = np.linspace(0, alpha, 30)                # alpha: z_{i-1} to z_i about x_i
    ax.plot(*zip(o1, o1 + 0.5 * R0[:, 2]), color="tab:purple", lw=1, ls=":")
    arc = np.array([o1 + 0.45 * (R_theta @ rx(t))[:, 2] for t in ts])
    ax.plot(*arc.T, color="tab:purple", lw=2)
    ax.text(*(arc[len(arc) // 2] + [0.05, 0.05, 0.05]), r"$\alpha_i$", color="tab:purple", fontsize=13)
    ax.text(*(o0 - [0.15, 0.15, 0.15]), "$o_{i-1}$", fontsize=11)
    ax.text(*(o1 - [0.1, 0.1, 0.2]), "$o_i$", fontsize=11)
    ax.set_xlim(-0.2, 1.4)
    ax.set_ylim(-0.2, 1.4)
    ax.set_zlim(0, 1.6)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-60)
    ax.set_axis_off()
    ax.set_title("standard DH: $^{i-1}T_i = R_z(\\theta_i)\\,T_z(d_i)\\,T_x(a_i)\\,R_x(\\alpha_i)$",
                 fontsize=12)
    out = Path(__file__).with_name("dh_frames.png")
    fig.savefig(out, dpi=110, bbox_inches="tight")
    print(out)


if __name__ == "__main__":
    main()
