"""When M is singular: the rule the generated forward_dynamics applies, numpy and C alike.

LDL^T without pivoting of the symmetric M from its lower triangle (stable for a positive
definite M); M is singular when a pivot |d_k| is at most RCOND times M's largest
diagonal entry. A NaN pivot is not singular: NaN propagates.
"""

from __future__ import annotations

import math

import numpy as np

# A pivot of M (Gaussian elimination without pivoting, i.e. LDL^T) at most this fraction
# of M's largest diagonal entry makes M singular: the generated forward_dynamics uses the
# same rule in numpy and C.
RCOND = 1e-12


def pivot_ratio(M) -> float:
    """min_k |d_k| / max_j |M_jj| over the pivots d_k of LDL^T without pivoting of M's
    lower triangle, stopping at the first pivot at or below RCOND (0 when the diagonal
    is all zero; NaN when its diagonal holds NaN). M is singular when this is <= RCOND."""
    A = np.array(M, dtype=float)
    big = float(np.max(np.abs(np.diag(A))))
    if math.isnan(big):
        return math.nan
    if not big > 0:
        return 0.0
    worst = math.inf
    for k in range(A.shape[0]):
        d = A[k, k]
        worst = min(worst, abs(float(d)) / big)
        if worst <= RCOND:
            break
        # as the generated code: the multipliers by the reciprocal pivot, the lower
        # triangle updated from the column (the upper is not read)
        column = A[k + 1:, k].copy()
        A[k + 1:, k + 1:] -= np.outer(column * (1.0 / d), column)
    return worst


def singular(M: np.ndarray) -> bool:
    """Whether the symmetric matrix M (n, n) is singular by the RCOND rule."""
    return pivot_ratio(M) <= RCOND
