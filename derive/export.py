"""The one bridge from derive to codegen: a Model becomes a ModuleSpec.

This is the only module of derive that imports codegen. It fixes the generated API:
argument names and order, function names, output shapes and docstrings.
"""

from __future__ import annotations

import os
import stat
import textwrap
from pathlib import Path

import sympy as sp

from .. import codegen
from ..codegen import (IDENTITY, ZERO, Argument, Call, CompositeSpec, Contract, Factor,
                       FunctionSpec, Let, ModuleSpec, Output, Result, Solve, SolveSpec)
from ..codegen.manifest import MANIFEST, read_manifest

from . import symbols
from .core.pivots import RCOND
from .errors import ReplacedWarning, TableError, TableWarning, warn
from .model import Model, derive_model, singular_everywhere
from .tables.robot import Robot, zoo_names, zoo_path
from .version import __version__

load = codegen.load
backends = codegen.backends
OutputError = codegen.OutputError
check_outdir = codegen.check_outdir
check_file_target = codegen.check_file_target
write_file = codegen.write_file
escape_html = codegen.text.html          # the one escaping point, for the HTML report
BuildError = codegen.BuildError


def map_over_dask(folder, function: str, *arrays, **options):
    """eomgen.codegen.dask.apply: a generated function over Dask arrays (imported on use: Dask
    is an optional dependency)."""
    from ..codegen.dask import apply
    return apply(folder, function, *arrays, **options)


def _arguments(robot: Robot, params: tuple[sp.Symbol, ...] | None = None):
    n = robot.n
    q, qd, qdd = symbols.joint_symbols(n)
    args = {
        "q": Argument("q", q, "joint positions (rad or m)"),
        "qd": Argument("qd", qd, "joint velocities"),
        "qdd": Argument("qdd", qdd, "joint accelerations"),
        "tau": Argument("tau", tuple(sp.Symbol(f"tau{i + 1}", real=True) for i in range(n)),
                        "joint torques or forces"),
    }
    params = robot.param_symbols if params is None else params
    if params:
        args["params"] = Argument("params", params, "parameters, in the order of param_names")
    return args


# How each method computes M and tau, for the docstrings of the generated functions.
HOW = {
    "newton-euler": {"M": "composite rigid bodies", "tau": "computed by recursive Newton-Euler"},
    "lagrange": {"M": "from the link Jacobians",
                 "tau": "computed in the Lagrange form"},
    "noc": {"M": "natural orthogonal complement, T^T MM T",
            "tau": "computed by the natural orthogonal complement"},
}


# The Python type of each constant of the generated API, for the annotations of the
# Python modules that have them (numpy).
CONSTANT_TYPES = {
    "name": "str", "n": "int", "joint_types": "str", "convention": "str",
    "param_names": "tuple[str, ...]",
    "joint_limits": "tuple[tuple[float, float] | None, ...]",
    "configurations": "dict[str, tuple[float, ...]]",
    "parameter_names": "tuple[str, ...]", "inertial_parameters": "tuple[float, ...]",
    "base_parameter_names": "tuple[str, ...]", "base_parameters": "tuple[float, ...]",
}


def _trig_locals(robot: Robot):
    q, _, _ = symbols.joint_symbols(robot.n)
    s, c = symbols.trig_atoms(robot.n)
    out = []
    for i, link in enumerate(robot.links):
        if link.revolute:
            out += [(s[i], sp.sin(q[i])), (c[i], sp.cos(q[i]))]
    return tuple(out)


def module_spec(model: Model) -> ModuleSpec:
    """The generated API of a robot (docs/generated.md)."""
    robot = model.robot
    n = robot.n
    args = _arguments(robot, model.param_symbols)
    extra = ("params",) if model.param_symbols else ()
    trig = _trig_locals(robot)
    how = HOW[model.method]
    program = tuple(model.program.items())

    def fn(name, arg_names, value, shape, doc, outputs=None):
        return FunctionSpec(name, doc, tuple(args[a] for a in arg_names + extra),
                            outputs or Output.from_matrix(value, shape),
                            trig if "q" in arg_names else (), program)

    placed = any(v != 0 for part in robot.base + robot.tool for v in part)
    where, axes = (("the tool frame in the world (the table's base and tool)", "world axes")
                   if placed else ("the last frame {n} in the base frame {0}", "base-frame axes"))
    point = "the tool frame's origin" if placed else "the origin of frame {n}"
    functions: tuple[FunctionSpec | SolveSpec | CompositeSpec, ...] = (
        fn("fk", ("q",), model.forms.fk, (4, 4), f"Pose of {where}: 4x4 homogeneous transform."),
        fn("jacobian", ("q",), model.forms.jacobian, (6, n),
           f"Geometric Jacobian of {point}, 6 x n, rows [omega; v] (angular first), {axes}. "
           "The Robotics Toolbox's jacob0 and Pinocchio order the rows [v; omega]: take "
           "rows 3, 4, 5 then 0, 1, 2 (numpy: J[..., [3, 4, 5, 0, 1, 2], :])."),
        fn("jacobian_dot", ("q", "qd"), model.forms.jacobian_dot, (6, n),
           f"Time derivative of `jacobian`, 6 x n, rows [omega; v], {axes}."),
        fn("M", ("q",), model.forms.eom_M, (n, n),
           f"Generalized inertia matrix M(q), n x n, motor inertia included ({how['M']})."),
        fn("Mdot", ("q", "qd"), model.forms.Mdot, (n, n), "Time derivative of M, n x n."),
        fn("dTdq", ("q", "qd"), model.forms.dTdq, (n,),
           "Partial derivative of the kinetic energy by q, (n,)."),
        fn("gravity", ("q",), model.forms.dVdq, (n,),
           "Gravity torque dV/dq, (n,): the torque that holds the arm still."),
        fn("coriolis", ("q", "qd"), model.forms.C, (n, n),
           "Coriolis matrix C(q, qd), n x n, Christoffel form: Mdot - 2C is skew-symmetric "
           "and C qd = Mdot qd - dT/dq."),
        fn("friction", ("qd",), model.forms.friction, (n,),
           "Joint friction torque, (n,): G^2 B qd + |G| Tc(sign qd); zero at qd = 0. The "
           "torque the drives add to overcome friction (the Robotics Toolbox's friction() "
           "returns its negative)."),
        fn("kinetic_energy", ("q", "qd"), model.forms.T, (), "Kinetic energy T, scalar (J)."),
        fn("potential_energy", ("q",), model.forms.V, (),
           "Potential energy V, scalar (J), zero with every centre of mass at the base origin."),
        fn("nonlinear_effects", ("q", "qd"), model.forms.eom_nonlinear, (n,),
           "Torque at zero acceleration, (n,): Mdot qd - dT/dq + dV/dq + friction "
           f"({how['tau']})."),
        fn("dynamics", ("q", "qd"), None, None,
           "M(q), n x n, and nonlinear_effects(q, qd), (n,), in one call that evaluates their "
           "common terms once, like Pinocchio's computeAllTerms "
           f"(M: {how['M']}; the nonlinear effects {how['tau']}).",
           outputs=(Output.from_matrix(model.forms.eom_M, (n, n), name="M"),
                    Output.from_matrix(model.forms.eom_nonlinear, (n,), name="h"))),
        fn("inverse_dynamics", ("q", "qd", "qdd"), model.forms.eom_tau, (n,),
           "Joint torques tau = M qdd + Mdot qd - dT/dq + dV/dq + friction, (n,) "
           f"({how['tau']})."),
        SolveSpec("forward_dynamics",
                  "Joint accelerations qdd = M^-1 (tau - nonlinear_effects), (n,), by a linear "
                  "solve of M (LDL^T), M and the nonlinear effects from one call of dynamics.",
                  tuple(args[a] for a in ("q", "qd", "tau") + extra),
                  Call("M", ("q",) + extra),
                  ((1, "tau"), (-1, Call("nonlinear_effects", ("q", "qd") + extra))),
                  (n,), together=Call("dynamics", ("q", "qd") + extra)),
    )
    if model.derivatives:
        functions += _derivative_functions(model, fn, args, extra)
    reg = model.regressor
    if reg is not None:
        p, b = len(reg.names), len(reg.base_index)
        functions += (
            fn("regressor", ("q", "qd", "qdd"), reg.Y, (n, p),
               f"Inertial-parameter regressor Y, n x {p}: inverse_dynamics = Y "
               "inertial_parameters; columns in the order of parameter_names."),
            fn("base_regressor", ("q", "qd", "qdd"), reg.Yb, (n, b),
               f"Base regressor Y_b, n x {b} (independent columns of Y): inverse_dynamics = "
               "Y_b base_parameters; columns in the order of base_parameter_names."),
        )
        if reg.tau_base is not None:
            base = Argument("base_params", reg.base_symbols,
                            "base parameters, in the order of base_parameter_names")
            functions += (FunctionSpec(
                "inverse_dynamics_base",
                f"Joint torques tau(q, qd, qdd, base_params), (n,), as a function of the b = {b} "
                "base parameters (the table's are base_parameters; identified ones from "
                "identify): Y_b base_params, by Newton-Euler on the regrouped parameters with "
                "the dependent ones zero (Khalil and Kleinfinger's customized Newton-Euler), "
                "motors and friction included.",
                tuple(args[a] for a in ("q", "qd", "qdd")) + (base,) + tuple(args[a] for a in extra),
                (Output.from_matrix(reg.tau_base, (n,)),), trig, program),)
    header = (
        f"Equations of motion of {robot.name}: {robot.joints} ({robot.joint_types}), "
        f"{robot.convention} DH.",
        "",
        f"Generated by eomgen {__version__} (SymPy {sp.__version__}) from "
        f"{codegen.text.clean(robot.file)}",
        f"(sha256 {robot.digest}).",
        "Do not edit: regenerate with `eomgen generate` from that table.",
        "",
        "Conventions: Jacobians and twists [omega; v] (angular first), world axes (the",
        "Robotics Toolbox and Pinocchio: [v; omega], rows 3-5 then 0-2); SI units, angles in",
        "radians; friction is the torque the drives add (tau includes it; the toolbox's",
        "friction() is its negative).",
    )
    paragraphs = []
    if model.param_symbols:
        paragraphs.append(textwrap.wrap("`params` holds, in this order: "
                                        + ", ".join(model.param_names) + ".", 88))
    if len(model.param_symbols) > len(robot.params):
        paragraphs[-1] += textwrap.wrap(
            "Symbolic inertia: per link i, in frame-{i} axes, m_i, the first moment "
            "(mx, my, mz)_i = m_i c_i and the inertia tensor about the frame origin o_i "
            "(Ixx, Ixy, Ixz, Iyy, Iyz, Izz)_i = I_c - m_i [c_i x]^2 (parallel-axis theorem); "
            "see eomgen.derive.core.inertia.", 88)
    if robot.source:                    # a stranger's text: eomgen.codegen.text cleans and caps it
        paragraphs.append(codegen.text.paragraph("Data: " + robot.source, 88))
    constants: tuple[tuple[str, object], ...] = (
        ("name", robot.name), ("n", n), ("joint_types", robot.joint_types),
        ("convention", robot.convention), ("param_names", model.param_names),
        ("joint_limits", tuple(link.limits for link in robot.links)),
        ("configurations", dict(robot.configurations)))
    if reg is not None:
        constants += (("parameter_names", reg.names), ("inertial_parameters", reg.values),
                      ("base_parameter_names", reg.base_names),
                      ("base_parameters", reg.base_values))
        paragraphs.append(textwrap.wrap(
            "Regressor: per link i, m_i, (mx, my, mz)_i = m_i c_i and the inertia tensor "
            "(Ixx, Ixy, Ixz, Iyy, Iyz, Izz)_i about the origin of frame {i} in its axes "
            "(I_c - m_i [c_i x]^2), then motor inertia Jm_i and friction B_i, Tcp_i, Tcn_i "
            "where the table has them; base parameters by QR of Y at random states.", 88))
    doc = [line for k, p in enumerate(paragraphs) for line in ([""] if k else []) + p]
    types = tuple((k, CONSTANT_TYPES[k]) for k, _ in constants)
    return ModuleSpec(robot.name, header, constants, functions, tuple(doc), types)


# What the derivatives do with Coulomb friction, for their docstrings.
COULOMB = ("Coulomb friction is constant in qd away from qd = 0 and contributes 0 (also at "
           "qd = 0, where it jumps).")


def _derivative_functions(model: Model, fn, args, extra) -> tuple:
    """The partial derivatives of the dynamics (eomgen.derive.dynamics.derivatives): the
    symbolic ones as one multi-output function, the forward dynamics' by solving with the
    factored M (d qdd/d x = -M^-1 d tau/d x at qdd = forward_dynamics)."""
    n = model.robot.n
    q, qd, tau = (args[a] for a in ("q", "qd", "tau"))
    p = tuple(args[a] for a in extra)
    pn = extra
    derivs = fn("inverse_dynamics_derivatives", ("q", "qd", "qdd"), None, None,
                "Partial derivatives of inverse_dynamics: dtau_dq = d tau/d q and dtau_dqd = "
                "d tau/d qd, each n x n (row i: tau_i, column k: q_k or qd_k); "
                "d tau/d qdd is M(q). Motor inertia and viscous friction included. " + COULOMB,
                outputs=(Output.from_matrix(model.forms.dtau_dq, (n, n), name="dtau_dq"),
                         Output.from_matrix(model.forms.dtau_dqd, (n, n), name="dtau_dqd")))
    dM = sp.Matrix([[model.forms.dM_dq[k][i, j] for k in range(n)] for i in range(n) for j in range(n)])
    dynamics = fn("dynamics_derivatives", ("q", "qd"), None, None,
                  "M(q), n x n, nonlinear_effects h(q, qd), (n,), and their partial "
                  "derivatives in one call that evaluates their common terms once: dh_dq = "
                  "d h/d q and dh_dqd = d h/d qd (= d tau/d qd), each n x n (row i: h_i, column "
                  "k: q_k or qd_k), and dM_dq, n x n x n, dM_dq[i, j, k] = d M_ij/d q_k (the "
                  "layout of jax.jacfwd). d tau/d q = dh_dq + dM_dq . qdd, summed over j; "
                  "forward_dynamics_derivatives uses them so. " + COULOMB,
                  outputs=(Output.from_matrix(model.forms.eom_M, (n, n), name="M"),
                           Output.from_matrix(model.forms.eom_nonlinear, (n,), name="h"),
                           Output.from_matrix(model.forms.dh_dq, (n, n), name="dh_dq"),
                           Output.from_matrix(model.forms.dtau_dqd, (n, n), name="dh_dqd"),
                           Output((n, n, n), tuple(dM), name="dM_dq")))   # row-major
    gravity = fn("gravity_derivatives", ("q",), model.forms.dg_dq, (n, n),
                 "Partial derivative of gravity by q, n x n (row i: g_i, column k: q_k); "
                 "symmetric, the Hessian of the potential energy.")
    minv = CompositeSpec(
        "Minv", "Inverse of the generalized inertia matrix, M(q)^-1, n x n, by factoring M "
        "(LDL^T) and solving for the identity.",
        (q,) + p, (Let(("Mq",), Call("M", ("q",) + pn)), Factor("Mq"),
                   Solve("Mi", "Mq", ((1, IDENTITY),))),
        (Result("Minv", (n, n), (("Mi",),)),))
    # one state: d tau/d q at the solved qdd without a second program, dh_dq + dM_dq .
    # qdd (eomgen.derive.dynamics.derivatives); a batch in C: dynamics and, at the solved qdd,
    # inverse_dynamics_derivatives, whose lane loops are faster than that of
    # dynamics_derivatives with its n^3 results (Panda, ns per state: 563 against 790)
    batch = (Let(("Mq", "h"), Call("dynamics", ("q", "qd") + pn)),
             Factor("Mq"),
             Solve("qdd", "Mq", ((1, "tau"), (-1, "h"))),
             Let(("dtau_dq", "dtau_dqd"),
                 Call("inverse_dynamics_derivatives", ("q", "qd", "qdd") + pn)),
             Solve("ddq_dq", "Mq", ((-1, "dtau_dq"),)),
             Solve("ddq_dqd", "Mq", ((-1, "dtau_dqd"),)),
             Solve("Mi", "Mq", ((1, IDENTITY),)))
    steps = (Let(("Mq", "h", "dh_dq", "dh_dqd", "dM_dq"),
                 Call("dynamics_derivatives", ("q", "qd") + pn)),
             Factor("Mq"),
             Solve("qdd", "Mq", ((1, "tau"), (-1, "h"))),
             Contract("dM_qdd", "dM_dq", "qdd"),
             Solve("ddq_dq", "Mq", ((-1, "dh_dq"), (-1, "dM_qdd"))),
             Solve("ddq_dqd", "Mq", ((-1, "dh_dqd"),)),
             Solve("Mi", "Mq", ((1, IDENTITY),)))
    fdd = CompositeSpec(
        "forward_dynamics_derivatives",
        "Partial derivatives of forward_dynamics at qdd = forward_dynamics(q, qd, tau): "
        "dqdd_dq = -M^-1 dtau_dq, dqdd_dqd = -M^-1 dtau_dqd (inverse_dynamics_derivatives at "
        "that qdd) and dqdd_dtau = M^-1 (Minv), each n x n, with one factorisation of M; "
        "dtau_dq = dh_dq + dM_dq . qdd and dtau_dqd = dh_dqd from dynamics_derivatives. "
        + COULOMB,
        (q, qd, tau) + p, steps,
        (Result("dqdd_dq", (n, n), (("ddq_dq",),)), Result("dqdd_dqd", (n, n), (("ddq_dqd",),)),
         Result("Minv", (n, n), (("Mi",),))), batch_steps=batch)
    linearize = CompositeSpec(
        "linearize",
        "The dynamics linearised about (q, qd, tau) for the state x = [q; qd]: "
        "d(delta x)/dt = A delta x + B delta tau with A = [[0, I], [dqdd_dq, dqdd_dqd]] "
        "(2n x 2n) and B = [[0], [M^-1]] (2n x n), from forward_dynamics_derivatives.",
        (q, qd, tau) + p,
        (Let(("ddq_dq", "ddq_dqd", "Mi"),
              Call("forward_dynamics_derivatives", ("q", "qd", "tau") + pn)),),
        (Result("A", (2 * n, 2 * n), ((ZERO, IDENTITY), ("ddq_dq", "ddq_dqd"))),
         Result("B", (2 * n, n), ((ZERO,), ("Mi",)))))
    return (derivs, dynamics, gravity, minv, fdd, linearize)


def lower_model(model: Model) -> dict:
    """{function name: LoweredFunction} of the generated API, without writing anything."""
    return codegen.lower_module(module_spec(model))


def model_ops(model: Model) -> tuple[dict, tuple[str, ...]]:
    """({function name: OpCount} of every generated function, in module order, as the
    manifest records them; the names of those that solve with M, whose counts include
    the functions they call)."""
    spec = module_spec(model)
    solved = tuple(f.name for f in spec.functions if not isinstance(f, FunctionSpec))
    return codegen.module_ops(spec, codegen.lower_module(spec)), solved


def manifest_meta(model: Model) -> dict:
    """What the manifest records of the model: tool versions, table, joints, options."""
    robot = model.robot
    return {"eomgen": __version__, "sympy": sp.__version__, "table": robot.file,
            "table_sha256": robot.digest, "joints": robot.n,
            "joint_types": robot.joint_types, "convention": robot.convention,
            "param_names": list(model.param_names),
            "symbolic_inertia": len(model.param_symbols) > len(robot.params),
            "method": model.method, "regressor": model.regressor is not None,
            "base_parameters": model.regressor is not None and model.regressor.tau_base is not None,
            "derivatives": model.derivatives}


def compile_model(model: Model, backend: str = "auto", *, outdir=None, cache=None):
    """The generated functions of `model` as a module, in one call (no folder to manage):
    emitted into `outdir`/<name> when given (kept), else into a temporary folder that is
    removed once the module is loaded, then loaded with `backend` ("auto", "c", "numpy",
    "jax" or "casadi", as eomgen.codegen.load; C builds go to the build cache). From a temporary folder
    the numpy module's source is gone once loaded (tracebacks show no lines): give
    `outdir` to keep it."""
    import tempfile
    if backend not in codegen.LOAD_BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: expected one of "
                         f"{', '.join(codegen.LOAD_BACKENDS)}")
    kind = {"numpy": "numpy", "jax": "jax", "casadi": "casadi"}.get(backend, "all")
    if outdir is not None:
        folder, _ = generate(model.robot, outdir, model=model, backend=kind)
        return codegen.load(folder, backend=backend, cache=cache)
    with tempfile.TemporaryDirectory(prefix="eomgen-compile-") as tmp:
        folder, _ = generate(model.robot, tmp, model=model, backend=kind)
        return codegen.load(folder, backend=backend, cache=cache)


def _manifest_of(folder: Path) -> dict | None:
    """The manifest of eomgen's in `folder`, or None (none, not eomgen's, not a regular
    file of at most 1 MiB: a FIFO is not waited on)."""
    path = folder / MANIFEST
    try:
        info = path.lstat()
        if not stat.S_ISREG(info.st_mode) or info.st_size > 1 << 20:
            return None
        with open(path, "rb") as f:
            return read_manifest(f.read(1 << 20).decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return None


def _generated_from(folder: Path) -> str | None:
    """The table (file name) that the module in `folder` was generated from, or None when
    the folder holds no manifest of eomgen's (codegen.write decides what may be replaced)."""
    table = (_manifest_of(folder) or {}).get("table")
    return table if isinstance(table, str) else None


def _bundled(robot: Robot) -> bool:
    """Whether `robot` is a zoo robot as bundled (its name is the zoo's, not a module's)."""
    import hashlib
    return (robot.name in zoo_names()
            and hashlib.sha256(zoo_path(robot.name).read_bytes()).hexdigest() == robot.digest)


def importable(name: str) -> bool:
    """Whether `import name` finds a module or package here (the standard library's, an
    installed one, one on the path), other than a folder eomgen generated itself: a
    package written under that name would shadow it for scripts run beside it (a folder
    `packaging/` breaks `import dask.array`)."""
    import importlib.util
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return False
    if spec is None:
        return False
    return not any(_manifest_of(Path(loc)) is not None
                   for loc in spec.submodule_search_locations or ())


def generate(robot: Robot, outdir: str | os.PathLike = "generated", *, force: bool = False,
             model: Model | None = None, backend="all"):
    """Derive (unless `model` is given), emit and write robot's module to outdir/<name>:
    numpy always, and the backends `backend` names (eomgen.codegen.backends: "all" is numpy and
    C; "c", "jax", "casadi", comma-separated or a sequence).

    Returns (folder, {function name: LoweredFunction}).
    """
    model = model or derive_model(robot)
    if singular_everywhere(model):
        warn(f"{robot.file}: M is singular at every sampled state (a pivot below "
             f"{RCOND:g} of its diagonal; e.g. a last link without mass, inertia "
             "or motor inertia): forward_dynamics will raise LinAlgError",
             TableWarning)
    if not _bundled(robot) and importable(robot.name):
        raise TableError(f"{robot.name!r} is the name of a Python module this interpreter can "
                         "import (the generated package would shadow it for scripts run beside "
                         "it); choose another robot name", file=robot.file, field="name")
    previous = _generated_from(Path(outdir) / robot.name)
    written = codegen.generate(module_spec(model), outdir, meta=manifest_meta(model),
                               force=force, backend=backend)
    if previous is not None and previous != robot.file:
        warn(f"{Path(outdir) / robot.name}: replaced the module generated from {previous} "
             f"with one from {robot.file}", ReplacedWarning)
    return written
