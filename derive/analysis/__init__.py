"""The lecture's rate, acceleration, static and singularity analyses, numerically: any
arm through its Jacobian (general.py, re-exported here), the planar 3R arm (planar.py),
decoupled 6R arms (decoupled.py), on numeric kinematics evaluated from the symbolic
chain (frames.py)."""

from .general import (SingularityWarning, joint_accelerations, joint_rates, summary,
                      torques, twist_rate, wrench)

__all__ = ["SingularityWarning", "joint_accelerations", "joint_rates", "summary", "torques",
           "twist_rate", "wrench"]
