"""`eomgen report`: one self-contained HTML page describing a robot's model.

The page holds the DH table, drawings of the arm at its zero and at a seeded random
configuration (matplotlib, embedded PNG), for robots of up to 3 joints the symbolic M,
gravity and C as MathML (rendered by the browser; no script, no network), the operation
count of every generated function, the `check` table against the independent references
(Pinocchio when installed), and per-call timings of the generated functions. Nothing is
loaded from elsewhere: images are data: URIs and the style is inline.
"""

from __future__ import annotations

import base64
import io
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from ..version import __version__
from ..analysis.frames import Kinematics
from ..analysis.plane import plane
from ..export import check_file_target, escape_html, write_file
from ..model import Model

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto; padding: 0 1rem;
       color: #222; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2rem; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.5rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; text-align: right; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
.ok { color: #176f2c; } .bad { color: #b00020; font-weight: bold; }
figure { display: inline-block; margin: 0.5rem; max-width: 100%; }
figure img { max-width: 100%; height: auto; } figcaption { font-size: 0.85rem; color: #555; }
math { font-size: 1.05rem; } .math { margin: 0.4rem 0; }
"""


def _table(header: list[str], rows: list[list[str]], left: int = 1) -> str:
    def cell(tag, k, text):
        cls = ' class="l"' if k < left else ""
        return f"<{tag}{cls}>{text}</{tag}>"
    head = "".join(cell("th", k, escape_html(h)) for k, h in enumerate(header))
    body = "".join("<tr>" + "".join(cell("td", k, c) for k, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _figure(kin: Kinematics, q: np.ndarray, title: str, plane=None) -> str:
    """A drawing of the arm at q as an embedded PNG: in its plane (u, w axes of the base)
    for a planar arm (eomgen.derive.analysis.plane), in 3-D otherwise."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    frames = kin.frames(q)
    pts = np.array([F[:3, 3] for F in frames])
    reach = max(float(np.abs(pts).max()), 0.1) * 1.1
    if plane is not None:
        u, w = plane.u, plane.w
        fig, ax = plt.subplots(figsize=(5, 5))
        ax.plot(pts[:, u], pts[:, w], "o-", lw=3, color="#3366aa", label="links, joint axes")
        ax.plot(pts[-1:, u], pts[-1:, w], "s", color="#cc5500", label="end effector")
        ax.set_aspect("equal")
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_xlabel(f"{'xyz'[u]}0 (m)")
        ax.set_ylabel(f"{'xyz'[w]}0 (m)")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left", fontsize=8)
        caption = f"{title}; in {plane.name}"
    else:
        fig = plt.figure(figsize=(5.5, 5))
        # an Axes3D, which matplotlib's types do not say (add_subplot gives Axes, and
        # mpl_toolkits has no types)
        ax3: Any = fig.add_subplot(projection="3d")
        ax3.plot(pts[:, 0], pts[:, 1], pts[:, 2], "o-", lw=3, color="#3366aa")
        for F in frames:                                  # each frame's z axis, short
            o, z = F[:3, 3], F[:3, 2] * 0.15 * reach
            ax3.plot([o[0], o[0] + z[0]], [o[1], o[1] + z[1]], [o[2], o[2] + z[2]], color="#cc5500")
        ax3.set_xlim(-reach, reach)
        ax3.set_ylim(-reach, reach)
        ax3.set_zlim(-reach, reach)
        ax3.set_xlabel("x0 (m)")
        ax3.set_ylabel("y0 (m)")
        ax3.set_zlabel("z0 (m)", labelpad=6)
        ax3.locator_params(nbins=5)
        ax = ax3
        caption = f"{title}; orange: the z axes of the frames"
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight", pad_inches=0.15)
    plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode()
    return (f'<figure><img alt="{escape_html(title)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{escape_html(caption)}</figcaption></figure>")


# A line of a formula holds terms up to about this many characters of their plain text,
# so that the page's formulas wrap into lines instead of scrolling sideways.
LINE_CHARS = 60


def _lines(value) -> list:
    """The terms of `value` grouped into lines of at most LINE_CHARS characters each
    (a term longer than that is a line of its own)."""
    terms = sp.Add.make_args(value) if isinstance(value, sp.Add) else (value,)
    lines: list[list[sp.Basic]] = []
    line: list[sp.Basic] = []
    width = 0
    for t in terms:
        w = len(sp.sstr(t))
        if line and width + w > LINE_CHARS:
            lines.append(line)
            line, width = [], 0
        line.append(t)
        width += w
    return lines + [line]


def _mathml(label: str, value) -> str:
    """`label = value` as display MathML, its sum broken into lines of LINE_CHARS."""
    rows = []
    for k, line in enumerate(_lines(value)):
        sign = "<mo>+</mo>" if k else ""
        if k and line[0].could_extract_minus_sign():    # "− a + b", not "+ −a + b"
            line, sign = [-line[0]] + line[1:], "<mo>−</mo>"
        body = sp.mathml(sp.Add(*line, evaluate=False), printer="presentation")
        head = f"<mi>{escape_html(label)}</mi><mo>=</mo>" if k == 0 else ""
        rows.append(f"<mtr><mtd>{head}</mtd><mtd>{sign}{body}</mtd></mtr>")
    return (f'<div class="math"><math display="block"><mtable columnalign="right left">'
            f"{''.join(rows)}</mtable></math></div>")


def _entries(name: str, matrix: sp.Matrix, symmetric: bool = False) -> str:
    """Each entry of `matrix` as its own formula name_jk = ... (zeros and, if symmetric,
    the lower triangle left out), so that no matrix is wider than the page."""
    out = []
    for j in range(matrix.rows):
        for k in range(matrix.cols):
            if (symmetric and k < j) or matrix[j, k] == 0:
                continue
            label = f"{name}{_sub(j + 1)}{_sub(k + 1) if matrix.cols > 1 else ''}"
            out.append(_mathml(label, matrix[j, k]))
    return "\n".join(out) or f"<p>{escape_html(name)} = 0</p>"


def _sub(k: int) -> str:
    return "".join("₀₁₂₃₄₅₆₇₈₉"[int(d)] for d in str(k))


def _timing(f, *args, number: int = 200) -> float:
    f(*args)
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(number):
            f(*args)
        best = min(best, (time.perf_counter() - start) / number)
    return best


def render(model: Model, *, states: int = 5, seed: int = 0, use_pinocchio: bool = True,
           progress=None) -> str:
    """The report page of `model` (numeric table), as HTML text; `progress` is called
    with a short message as each slow part (drawings, formulas, check, timing) starts."""
    progress = progress or (lambda message: None)
    from ..verify.check import compare, pinocchio_available
    from ..export import BuildError, generate, load, model_ops
    from .steps import MAX_JOINTS, plain, readable
    robot = model.robot
    if robot.params:
        raise ValueError(f"{robot.file}: the report needs a numeric table; it has symbols")
    kin = Kinematics(robot)
    parts = [f"<h1>{escape_html(robot.name)}: equations of motion</h1>",
             f"<p>{robot.joints} ({robot.joint_types}), {robot.convention} DH, from "
             f"<code>{escape_html(robot.file)}</code> (sha256 <code>{robot.digest[:16]}…</code>), "
             f"eomgen {__version__}, SymPy {sp.__version__}.</p>"]
    if robot.source:
        parts.append(f"<p>Data: {escape_html(robot.source)}</p>")
    rows = []
    for i, link in enumerate(robot.links, start=1):
        rows.append([str(i), "revolute" if link.revolute else "prismatic"]
                    + [escape_html(plain(v)) for v in (link.a, link.alpha, link.d, link.theta,
                                                       link.mass)]
                    + [escape_html(", ".join(plain(v) for v in link.com)),
                       escape_html(", ".join(plain(v) for v in link.inertia))])
    parts += ["<h2>DH table</h2>",
              _table(["link", "joint", "a (m)", "α (rad)", "d (m)", "θ (rad)", "mass (kg)",
                      "com (m)", "inertia Ixx Iyy Izz Ixy Iyz Ixz"], rows, left=2)]
    rng = np.random.default_rng(seed)
    q_random = rng.uniform(-1, 1, robot.n)
    flat = plane(kin, np.zeros(robot.n))
    progress("drawing the arm")
    parts += ["<h2>The arm</h2>", _figure(kin, np.zeros(robot.n), "q = 0", flat),
              _figure(kin, q_random, "q = " + ", ".join(f"{x:.2f}" for x in q_random) + " rad",
                      flat)]
    if robot.n <= MAX_JOINTS:
        progress("simplifying the symbolic terms")
        parts += ["<h2>Symbolic terms</h2>",
                  "<p>In sin and cos of the joint angles q (rad), SI units, entry by entry "
                  "(M is symmetric: its upper triangle).</p>",
                  _entries("M", readable(model, model.forms.M), symmetric=True),
                  _entries("g", readable(model, model.forms.dVdq)),
                  _entries("C", readable(model, model.forms.C))]
    counts, _ = model_ops(model)
    parts += ["<h2>Operations per generated function</h2>",
              "<p>After common-subexpression elimination.</p>",
              _table(["function", "adds", "muls", "divs", "functions", "total"],
                     [[name, str(o.adds), str(o.muls), str(o.divs), str(o.functions),
                       str(o.total)] for name, o in counts.items()])]
    with tempfile.TemporaryDirectory(prefix="eomgen-report-") as tmp:
        folder, _ = generate(robot, tmp, model=model, backend="all")
        gen = load(folder, backend="numpy")
        progress("checking against the independent references")
        check = compare(model, gen, states=states, seed=seed, use_pinocchio=use_pinocchio)
        if not use_pinocchio:
            used = " Pinocchio not used (--no-pinocchio)."
        elif not pinocchio_available():
            used = " Pinocchio not used: it is not installed (pip install pin)."
        else:
            used = ""
        parts += ["<h2>Check against independent references</h2>",
                  f"<p>{states} seeded random states; relative errors.{used}</p>",
                  _table(["quantity", "reference", "max error", "tolerance", "result"],
                         [[r.quantity, r.reference, f"{r.error:.1e}", f"{r.tolerance:.0e}",
                           f'<span class="{"ok" if r.ok else "bad"}">{"ok" if r.ok else "FAILED"}</span>']
                          for r in check], left=2)]
        backends = {"numpy": gen}
        try:
            backends["C"] = load(folder, backend="c")
        except BuildError as exc:          # no compiler: the report says so
            parts.append(f"<p>C backend not timed: {escape_html(str(exc))}</p>")
        x, v, a = rng.uniform(-1, 1, (3, robot.n))
        rows = []
        progress("timing the generated functions")
        for fn, args in (("M", (x,)), ("inverse_dynamics", (x, v, a)),
                         ("forward_dynamics", (x, v, a))):
            rows.append([fn] + [f"{_timing(getattr(m, fn), *args) * 1e6:.2f}" for m in backends.values()])
        parts += ["<h2>Timing</h2>",
                  "<p>Microseconds per call from Python on this machine (best of 5), one state.</p>",
                  _table(["function"] + [f"{k} backend (µs)" for k in backends], rows)]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>eomgen report: {escape_html(robot.name)}</title><style>{STYLE}</style></head>"
            "<body>" + "\n".join(parts) + "</body></html>\n")


def write(model: Model, output: str | Path, **kw) -> Path:
    """Render and write the page atomically (all or nothing); returns its path.

    A bad `output` (a folder, a missing folder, a dangling link) raises OutputError
    before the page is rendered."""
    check_file_target(output)
    return write_file(output, render(model, **kw).encode("utf-8"))
