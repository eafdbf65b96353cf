"""Benchmark: derivation time, memory and operation counts against the number of joints,
and against SymPy's own LagrangesMethod on the first 3 and 4 joints of the Puma 560.

    python bench/derive.py [--max-joints 12] [--plot bench/derive.png] [--no-sympy]

Each `eomgen generate` (derivation and emission of numpy and C source; no compiling)
runs in its own process, whose wall time and peak memory (ru_maxrss) are reported. The
chains for 2..12 joints are seeded synthetic tables (standard DH, alternating twists,
every geometric parameter, mass, centre of mass and principal moment nonzero: solid
boxes). The growth exponent is the slope of log(time) and log(ops) against log(n) by
least squares over n >= 4. The plot needs
matplotlib (the `bench` extra).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


def chain_table(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    links = []
    for i in range(n):
        a = round(float(rng.uniform(0.1, 0.5)), 3)
        alpha = ["pi/2", "-pi/2", "0"][i % 3]
        d = round(float(rng.uniform(0.05, 0.3)), 3)
        mass = round(float(rng.uniform(1, 5)), 2)
        com = [round(float(x), 3) for x in rng.uniform(-0.1, 0.1, 3)]
        # a solid box of random sides: physical principal moments (triangle inequality)
        x, y, z = rng.uniform(0.1, 0.4, 3) ** 2
        inertia = [round(mass * (y + z) / 12, 4), round(mass * (x + z) / 12, 4),
                   round(mass * (x + y) / 12, 4), 0.0, 0.0, 0.0]
        links.append({"joint": "revolute", "a": a, "alpha": alpha, "d": d, "mass": mass,
                      "com": com, "inertia": inertia})
    return {"name": f"chain{n}", "convention": "standard", "gravity": [0, 0, -9.81],
            "links": links}


def timed_generate(table: Path | str, outdir: Path, *extra: str) -> tuple[float, float, dict]:
    """(seconds, peak MB, manifest) of one `eomgen generate` in a fresh process."""
    cmd = [sys.executable, "-m", "eomgen", "generate", str(table), "-o", str(outdir), "-q", *extra]
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"{' '.join(cmd)} failed")
    if isinstance(table, str):                  # a zoo name
        name = table
    else:
        name = json.loads(table.read_text())["name"] if table.suffix == ".json" else table.stem
    manifest = json.loads((outdir / name / "manifest.json").read_text())
    return seconds, usage.ru_maxrss / 1024, manifest


def slope(xs, ys) -> float:
    lx, ly = np.log(xs), np.log(ys)
    return float(np.polyfit(lx, ly, 1)[0])


def lagranges_method(robot, n: int):
    """SymPy's mechanics on the first n (revolute, standard DH) links of `robot`, numeric
    parameters, rigid bodies only: (seconds to form the equations, ops of M, ops of the
    equations, both by sympy.count_ops before any CSE)."""
    import sympy as sp
    import sympy.physics.mechanics as me
    start = time.perf_counter()
    q = me.dynamicsymbols(f"q1:{n + 1}")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    frame, origin = N, O
    g = sp.Matrix(robot.gravity)
    bodies = []
    for i, link in enumerate(robot.links[:n]):
        if not link.revolute:
            raise ValueError("revolute joints only")
        A = frame.orientnew(f"A{i}", "Axis", [q[i] + link.theta, frame.z])
        Pd = origin.locatenew(f"Pd{i}", link.d * frame.z)
        Pd.v2pt_theory(origin, N, frame)
        P = Pd.locatenew(f"P{i}", link.a * A.x)
        P.v2pt_theory(Pd, N, A)
        B = A.orientnew(f"B{i}", "Axis", [link.alpha, A.x])
        cx, cy, cz = link.com
        C = P.locatenew(f"C{i}", cx * B.x + cy * B.y + cz * B.z)
        C.v2pt_theory(P, N, B)
        xx, yy, zz, xy, yz, xz = link.inertia
        body = me.RigidBody(f"L{i}", C, B, link.mass, (me.inertia(B, xx, yy, zz, xy, yz, xz), C))
        r = C.pos_from(O).to_matrix(N)
        body.potential_energy = -link.mass * (g.T * r)[0, 0]
        bodies.append(body)
        frame, origin = B, P
    lm = me.LagrangesMethod(me.Lagrangian(N, *bodies), q)
    eom = lm.form_lagranges_equations()
    seconds = time.perf_counter() - start
    return seconds, sp.count_ops(lm.mass_matrix), sp.count_ops(eom)


def truncated_table(name: str, n: int, tmp: Path) -> Path:
    import tomllib
    from eomgen.derive.tables.robot import zoo_path
    data = tomllib.loads(zoo_path(name).read_text())
    data["name"] = f"{name}_{n}"
    data["links"] = data["links"][:n]
    path = tmp / f"{name}_{n}.json"
    path.write_text(json.dumps(data))
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max-joints", type=int, default=12)
    ap.add_argument("--plot", default=str(REPO / "bench" / "eomgen.derive.png"))
    ap.add_argument("--no-sympy", action="store_true", help="skip LagrangesMethod")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="eomgen-bench-derive-"))

    print("zoo: `eomgen generate` wall time and peak memory in a fresh process\n")
    print("| robot | numeric inertia | symbolic inertia | peak MB | ops M | ops tau | ops M (sym.) | ops tau (sym.) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    from eomgen import zoo_names
    for name in zoo_names():
        t, mb, man = timed_generate(name, tmp / "zoo")
        ts, _, mans = timed_generate(name, tmp / "zoo-si", "--symbolic-inertia")
        o, os_ = man["operations"], mans["operations"]
        print(f"| {name} | {t:.1f} s | {ts:.1f} s | {mb:.0f} | {o['M']['total']} | "
              f"{o['inverse_dynamics']['total']} | {os_['M']['total']} | "
              f"{os_['inverse_dynamics']['total']} |")

    print("\nchains: joints against time, memory and operations\n")
    print("| joints | time | peak MB | ops M | ops C | ops tau | ops, all functions |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    rows = []
    for n in range(2, args.max_joints + 1):
        table = tmp / f"chain{n}.json"
        table.write_text(json.dumps(chain_table(n)))
        t, mb, man = timed_generate(table, tmp / "chains")
        o = man["operations"]
        total = sum(v["total"] for v in o.values())
        rows.append((n, t, mb, o["M"]["total"], o["coriolis"]["total"],
                     o["inverse_dynamics"]["total"], total))
        print(f"| {n} | {t:.1f} s | {mb:.0f} | {rows[-1][3]} | {rows[-1][4]} | {rows[-1][5]} | {total} |")
    fit = [r for r in rows if r[0] >= 4]
    if len(fit) >= 2:
        ns = [r[0] for r in fit]
        print(f"\ngrowth exponents (n >= 4): time n^{slope(ns, [r[1] for r in fit]):.2f}, "
              f"ops M n^{slope(ns, [r[3] for r in fit]):.2f}, "
              f"ops C n^{slope(ns, [r[4] for r in fit]):.2f}, "
              f"ops tau n^{slope(ns, [r[5] for r in fit]):.2f}, "
              f"all ops n^{slope(ns, [r[6] for r in fit]):.2f}")

    if not args.no_sympy:
        from eomgen import load_robot
        print("\nagainst sympy.physics.mechanics.LagrangesMethod, first joints of the Puma 560\n")
        print("| joints | LagrangesMethod | its ops M / EOM (no CSE) | eomgen generate | "
              "our ops M / tau (after CSE) | time ratio |")
        print("|---:|---:|---:|---:|---:|---:|")
        puma = load_robot("puma560")
        for n in (3, 4):
            ts, ops_m, ops_eom = lagranges_method(puma, n)
            t, _, man = timed_generate(truncated_table("puma560", n, tmp), tmp / "trunc")
            o = man["operations"]
            print(f"| {n} | {ts:.1f} s | {ops_m} / {ops_eom} | {t:.1f} s | "
                  f"{o['M']['total']} / {o['inverse_dynamics']['total']} | {ts / t:.0f}x |")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("\n(no matplotlib: no plot; pip install -e '.[bench]')")
        return
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ns = [r[0] for r in rows]
    ax1.loglog(ns, [r[1] for r in rows], "o-")
    ax1.set_xlabel("joints")
    ax1.set_ylabel("eomgen generate, wall time (s)")
    ax1.set_title("derivation and emission")
    for k, label in ((3, "M"), (4, "C (Coriolis)"), (5, "inverse dynamics"), (6, "all functions")):
        ax2.loglog(ns, [r[k] for r in rows], "o-", label=label)
    ax2.set_xlabel("joints")
    ax2.set_ylabel("operations after CSE")
    ax2.set_title("generated code")
    ax2.legend()
    from matplotlib.ticker import NullFormatter, ScalarFormatter
    ticks = [n for n in ns if n in (2, 3, 4, 6, 8, 10, 12)]
    for ax in (ax1, ax2):
        ax.set_xticks(ticks, [str(n) for n in ticks])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="both", alpha=0.3)
    # a log axis over one decade needs its own ticks: 1, 2, 5 of every decade in range
    times = [r[1] for r in rows]
    lo, hi = min(times), max(times)
    steps = [m * 10.0 ** e for e in range(-2, 4) for m in (1, 2, 5)]
    ax1.set_yticks([t for t in steps if lo / 1.5 <= t <= hi * 1.5],
                   [f"{t:g}" for t in steps if lo / 1.5 <= t <= hi * 1.5])
    ax1.yaxis.set_minor_formatter(NullFormatter())
    ax2.yaxis.set_major_formatter(ScalarFormatter())  # 100, 1000, 10000: plain numbers
    ax2.yaxis.set_minor_formatter(NullFormatter())
    fig.tight_layout()
    fig.savefig(args.plot, dpi=110)
    print(f"\nplot: {args.plot}")


if __name__ == "__main__":
    main()
