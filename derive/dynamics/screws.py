"""The multibody vocabulary of the lecture, as SymPy matrices.

For body B_i with mass m_i, centre of mass c_i and angular velocity omega_i, all in
base-frame axes:

    twist             t_i = [omega_i; cdot_i]                        (6x1)
    inertia dyad      M_i = diag(I_i, m_i 1)   I_i about c_i         (6x6)
    angular-velocity  W_i = diag(Omega_i, O)   Omega_i = [omega_i x] (6x6)
    dyad
    momentum screw    mu_i = M_i t_i                                  (6x1)
    wrench            w = [n; f] acting on the body: moment about c_i,  (6x1)
                      force

and the body's Newton-Euler equations in compact form

    M_i tdot_i = -W_i M_i t_i + w_i^W + w_i^C

(w^W working: actuators, gravity, dissipation; w^C constraint, non-working). The
power of a wrench on a twist is t^T w = omega . n + cdot . f.
"""

from __future__ import annotations

import sympy as sp

from ..core.inertia import skew as cross_matrix

__all__ = ["cross_matrix", "twist", "wrench", "inertia_dyad", "angular_velocity_dyad",
           "momentum", "newton_euler_residual", "power"]


def twist(omega: sp.Matrix, cdot: sp.Matrix) -> sp.Matrix:
    """[omega; cdot], 6x1."""
    return sp.Matrix.vstack(sp.Matrix(omega), sp.Matrix(cdot))


def wrench(n: sp.Matrix, f: sp.Matrix) -> sp.Matrix:
    """[n; f], 6x1: moment about the mass centre, then force."""
    return sp.Matrix.vstack(sp.Matrix(n), sp.Matrix(f))


def inertia_dyad(I: sp.Matrix, m: sp.Expr) -> sp.Matrix:
    """diag(I, m 1), 6x6; I is the inertia about the mass centre in base-frame axes."""
    return sp.diag(sp.Matrix(I), m * sp.eye(3))


def angular_velocity_dyad(omega: sp.Matrix) -> sp.Matrix:
    """diag(Omega, O), 6x6, with Omega the cross-product matrix of omega."""
    return sp.diag(cross_matrix(sp.Matrix(omega)), sp.zeros(3, 3))


def momentum(M: sp.Matrix, t: sp.Matrix) -> sp.Matrix:
    """The momentum screw mu = M t = [I omega; m cdot], 6x1."""
    return M * t


def newton_euler_residual(M: sp.Matrix, W: sp.Matrix, t: sp.Matrix, tdot: sp.Matrix,
                          w_working: sp.Matrix, w_constraint: sp.Matrix) -> sp.Matrix:
    """M tdot + W M t - w^W - w^C, 6x1: zero along the body's true motion."""
    return M * tdot + W * M * t - w_working - w_constraint


def power(t: sp.Matrix, w: sp.Matrix) -> sp.Expr:
    """t^T w: the power of wrench w on twist t."""
    return (t.T * w)[0, 0]
