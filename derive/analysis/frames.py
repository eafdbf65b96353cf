"""Numeric kinematics for the analyses, evaluated from the symbolic chain.

The analyses (planar, decoupled, general, `eomgen analyze`, the report's drawings) need
frames, joint axes and the geometric Jacobian at given joint values. They evaluate the
symbolic kinematics of eomgen.derive.core.kinematics, the same the generated code comes from,
and never eomgen.derive.verify's numpy reference, which stays independent of what it checks.

Shapes: q (n,); frames 4x4 in the base frame {0}, i = 0..n; axes (e_j, o_j) (3,) each,
base axes; Jacobian 6 x n, rows [omega; v], of frame {n}'s origin (a table's base and tool
are not applied: the analyses are of the arm in its base frame).
"""

from __future__ import annotations

import numpy as np

from .. import symbols
from ..core.evaluate import Evaluator, state_values
from ..core.kinematics import chain, point_jacobian
from ..dynamics.lagrange import time_derivative
from ..tables.robot import Robot


class Kinematics:
    """A robot's frames, joint axes and Jacobian as numbers (`params`: name -> value
    for the table's symbols)."""

    def __init__(self, robot: Robot, params: dict[str, float] | None = None):
        params = params or {}
        missing = [p for p in robot.params if p not in params]
        if missing:
            raise ValueError(f"values needed for the table's symbols: {', '.join(missing)}")
        self.robot = robot
        self.n = robot.n
        self.revolute = np.array([link.revolute for link in robot.links])
        self.params = {symbols.param(k): float(v) for k, v in params.items()}
        self.chain = chain(robot)
        # the arm's own: frame {n} in the base frame (the table's base and tool move the
        # generated fk and jacobian, not the structure analysed here)
        self._jacobian = point_jacobian(self.chain, self.n, self.chain.frames[-1].p)
        self._jacobian_dot = None
        ev = Evaluator(self.params)
        # (a, alpha, d, theta) per link, as numbers
        # (a, alpha, d, theta) per link; NaN for a link without DH constants (URDF), which
        # no analysis of DH structure (planar, decoupled) then recognises
        self.geometry = np.array([[ev(link.a), ev(link.alpha), ev(link.d), ev(link.theta)]
                                  if link.origin is None else [np.nan] * 4
                                  for link in robot.links])

    def _at(self, q) -> Evaluator:
        zeros = np.zeros(self.n)
        values = state_values(self.n, np.asarray(q, dtype=float), zeros, zeros)
        return Evaluator({**values, **self.params}, self.chain.program.definitions)

    def frames(self, q) -> list[np.ndarray]:
        """^0T_i for i = 0..n, each 4x4."""
        ev = self._at(q)
        return [ev.matrix(f.transform()) for f in self.chain.frames]

    def axes(self, q) -> list[tuple[np.ndarray, np.ndarray]]:
        """(e_j, o_j) of each joint axis, base frame: its direction and a point on it."""
        ev = self._at(q)
        return [(ev.matrix(e)[:, 0], ev.matrix(o)[:, 0]) for e, o in self.chain.axes]

    def fk(self, q) -> np.ndarray:
        """Pose of frame {n} in the base frame, 4x4."""
        return self._at(q).matrix(self.chain.frames[-1].transform())

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian of frame {n}'s origin, 6 x n, rows [omega; v], base axes."""
        return self._at(q).matrix(self._jacobian)

    def jacobian_dot(self, q, qd) -> np.ndarray:
        """Its time derivative along the motion with joint rates qd, 6 x n, rows [omega; v],
        base axes."""
        if self._jacobian_dot is None:      # derived on first use: most analyses need none
            self._jacobian_dot = time_derivative(self.robot, self.chain.program).matrix(
                self._jacobian)
        zeros = np.zeros(self.n)
        values = state_values(self.n, np.asarray(q, float), np.asarray(qd, float), zeros)
        return Evaluator({**values, **self.params},
                         self.chain.program.definitions).matrix(self._jacobian_dot)
