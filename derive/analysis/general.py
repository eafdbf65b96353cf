"""Rate, acceleration, static and singularity analysis of any serial arm through its
geometric Jacobian J (6 x n, rows [omega; v], base-frame axes, at the origin of frame n).

    twist             t = J qd
    twist rate        tdot = J qdd + Jdot qd
    statics           tau = J^T w           (w = [n; f] the wrench the end effector exerts
                                             on its environment; -w acts on it)

The inverse problems are solved exactly when J is square and regular, by least squares
otherwise; within WARN_COND of singular they warn (SingularityWarning).
"""

from __future__ import annotations


import numpy as np

from ..errors import warn

# Condition numbers above this draw a SingularityWarning: the package's one near-
# singularity threshold, also of decoupled.py (its blocks J12, J21) and planar.py (as
# the relative distance 1/WARN_COND).
WARN_COND = 1e8


class SingularityWarning(RuntimeWarning):
    """An inverse problem was solved near a singular Jacobian."""


def _solve(A: np.ndarray, b: np.ndarray, what: str) -> np.ndarray:
    cond = np.linalg.cond(A) if A.size else np.inf
    if not np.isfinite(cond) or cond > WARN_COND:
        warn(f"{what}: the Jacobian is near a singularity (condition number "
             f"{cond:.3g}); least-squares solution", SingularityWarning)
    if A.shape[0] == A.shape[1] and np.isfinite(cond) and cond <= WARN_COND:
        return np.linalg.solve(A, b)
    return np.linalg.lstsq(A, b, rcond=None)[0]


def twist_rate(J, Jdot, qd, qdd) -> np.ndarray:
    """tdot = J qdd + Jdot qd, (6,)."""
    return np.asarray(J) @ np.asarray(qdd) + np.asarray(Jdot) @ np.asarray(qd)


def joint_rates(J, twist) -> np.ndarray:
    """qd with J qd = twist (exact, or least squares with a warning)."""
    return _solve(np.asarray(J, float), np.asarray(twist, float), "joint_rates")


def joint_accelerations(J, Jdot, qd, tdot) -> np.ndarray:
    """qdd with J qdd = tdot - Jdot qd."""
    rhs = np.asarray(tdot, float) - np.asarray(Jdot, float) @ np.asarray(qd, float)
    return _solve(np.asarray(J, float), rhs, "joint_accelerations")


def torques(J, wrench) -> np.ndarray:
    """The joint torques that hold `wrench` [n; f] (6,), exerted by the end effector on
    its environment, statically: tau = J^T w, (n,)."""
    return np.asarray(J, float).T @ np.asarray(wrench, float)


def wrench(J, tau) -> np.ndarray:
    """The wrench the end effector exerts on its environment while the joint torques tau
    hold the arm statically: w with J^T w = tau, (6,) (exact when J is square and regular,
    else least squares or minimum norm; a SingularityWarning near a singularity)."""
    return _solve(np.asarray(J, float).T, np.asarray(tau, float), "wrench")


def summary(J) -> dict:
    """rank, singular values, 2-norm condition number and manipulability of J: the
    product of its singular values, sqrt(det(J J^T)) for n >= 6 joints (Yoshikawa) and
    sqrt(det(J^T J)) for fewer."""
    J = np.asarray(J, float)
    sv = np.linalg.svd(J, compute_uv=False)
    tol = sv.max() * max(J.shape) * np.finfo(float).eps if sv.size else 0.0
    return {"rank": int((sv > tol).sum()), "singular_values": sv,
            "condition": float(sv.max() / sv.min()) if sv.min() > 0 else float("inf"),
            "manipulability": float(np.prod(sv))}
