"""The formulations of the dynamics: energies and dissipation (energy.py), the
Euler-Lagrange terms (lagrange.py), composite rigid bodies and recursive Newton-Euler
(newton_euler.py) on joint frames and regrouped parameters (regroup.py), the natural
orthogonal complement (noc.py) in the screws vocabulary (screws.py), and the
inertial-parameter regressor (regressor.py). eomgen.derive.model puts them together."""
