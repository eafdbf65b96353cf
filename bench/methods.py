"""Benchmark: operation counts of the three formulations for the zoo robots.

    python bench/methods.py

For each robot and method (newton-euler, lagrange, noc; `eomgen generate --method`),
the operations after CSE of the generated M, nonlinear_effects and inverse_dynamics,
and the derivation-plus-lowering time in this process. All three give the same numbers
(tests/test_formulations.py); the default, newton-euler, is the one with the fewest.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from eomgen import load_robot, zoo_names  # noqa: E402
from eomgen.derive.export import lower_model  # noqa: E402
from eomgen.derive.model import METHODS, derive_model  # noqa: E402


def main() -> None:
    print("| robot | method | M | nonlinear_effects | inverse_dynamics | derive + lower |")
    print("|---|---|---:|---:|---:|---:|")
    for name in zoo_names():
        robot = load_robot(name)
        for method in METHODS:
            start = time.perf_counter()
            lowered = lower_model(derive_model(robot, method=method))
            seconds = time.perf_counter() - start
            ops = [lowered[f].ops.total for f in ("M", "nonlinear_effects", "inverse_dynamics")]
            print(f"| {name} | {method} | {ops[0]} | {ops[1]} | {ops[2]} | {seconds:.1f} s |")


if __name__ == "__main__":
    main()
