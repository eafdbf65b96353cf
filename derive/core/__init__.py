"""The symbolic machinery every formulation shares: straight-line programs (program.py),
their derivatives (calculus.py), frames and Jacobians (kinematics.py), inertial
parameters (inertia.py), direct evaluation (evaluate.py) and the singular-M rule
(pivots.py)."""
