"""The `eomgen` command line: generate, check and list robot models.

Exit status: 0 success, 1 a check failed, 2 bad input (table, option or output folder),
3 an internal error (rerun with --debug for the traceback).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
import traceback

from .version import __version__
from .errors import MAX_MESSAGE, TableError, one_line
from .present.steps import DERIVATIVE_TERMS, TERMS
from .tables.load import load_robot
from .tables.robot import MAX_MAGNITUDE, MIN_MAGNITUDE, NUMBER_PATTERN, zoo_names
from .tables.samples import MAX_CHUNK_BYTES, NPZ_CHUNKS

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class UsageError(Exception):
    """A bad option value: reported like a table error, exit status 2."""


class _Lines:
    """A stream for a progress bar that redraws itself with carriage returns: each drawing
    becomes one line (for a log file or a pipe)."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text: str) -> int:
        text = text.replace("\r", "").strip("\n")
        if text:
            self.stream.write(text + "\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()


class _Progress:
    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.start = time.perf_counter()

    def __call__(self, message: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.start:6.1f} s] {message}", file=sys.stderr)


def _source_options(p: argparse.ArgumentParser) -> None:
    """The options of a URDF source (eomgen.derive.tables.urdf.load_urdf)."""
    p.add_argument("--base", metavar="LINK", help="URDF: the chain's first link (default: the root)")
    p.add_argument("--tip", metavar="LINK", help="URDF: the chain's last link (default: the only leaf)")
    p.add_argument("--lock", action="append", default=[], metavar="JOINT=VALUE",
                   help="URDF: lock a joint off the chain at VALUE (default 0; repeatable)")


def _load(args):
    """The Robot of args.source: a table, a zoo name or, with --base/--tip/--lock, a URDF."""
    if not str(args.source).lower().endswith(".urdf"):
        if args.base or args.tip or args.lock:
            raise UsageError("--base, --tip and --lock apply to URDF sources (.urdf) only")
        return load_robot(args.source)
    from .tables.urdf import load_urdf
    lock = {}
    for pair in args.lock:
        joint, eq, value = pair.partition("=")
        try:
            lock[joint] = number(value)
        except ValueError:
            raise UsageError(f"--lock: expected JOINT=VALUE, got {pair!r}") from None
        if not eq or not joint:
            raise UsageError(f"--lock: expected JOINT=VALUE, got {pair!r}")
        _finite("--lock", [lock[joint]], MAX_JOINT_VALUE)
    return load_urdf(args.source, base=args.base, tip=args.tip, lock=lock)


# `eomgen analyze`'s problems: option, metavar, help
ANALYZE_PROBLEMS = (
    ("--qd", "QD", "joint rates: print the twist t = J qd"),
    ("--twist", "T", "a twist (6 values, 3 for a planar arm): print the joint rates"),
    ("--qdd", "QDD", "joint accelerations (with --qd): print the twist rate J qdd + Jdot qd"),
    ("--twist-rate", "TD", "a twist rate (with --qd): print the joint accelerations"),
    ("--tau", "TAU", "joint torques/forces (N m, N): print the wrench they hold statically"),
    ("--wrench", "W", "a wrench [n; f] (6 values, 3 for a planar arm): print the joint torques"),
)


def _derivation_options(p: argparse.ArgumentParser) -> None:
    """The options of what is derived, shared by generate, check and show."""
    p.add_argument("--symbolic-inertia", action="store_true",
                   help="make every link's 10 inertial parameters (m, m*c, inertia about the "
                        "frame origin) symbols, appended to the generated functions' params")
    p.add_argument("--method", default="newton-euler", choices=["newton-euler", "lagrange", "noc"],
                   help="formulation of M, nonlinear_effects and inverse_dynamics (default "
                        "newton-euler: the fewest operations); all agree")
    p.add_argument("--regressor", action="store_true",
                   help="also generate regressor and base_regressor, the torques' linear map of the "
                        "inertial parameters (identification)")
    p.add_argument("--base-parameters", action="store_true",
                   help="also generate inverse_dynamics_base, the torques as a function of the "
                        "base parameters (implies --regressor)")
    p.add_argument("--derivatives", action="store_true",
                   help="also generate inverse_dynamics_derivatives, dynamics_derivatives, "
                        "forward_dynamics_derivatives, Minv, gravity_derivatives and linearize "
                        "(linearisation, optimal control, MPC)")


def _shown(message: object) -> str:
    """A message on one line for the terminal (eomgen.derive.errors.one_line), with room for a
    TableError's, which is capped already."""
    return one_line(message, 2 * MAX_MESSAGE)


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors on one line, as every other error of eomgen's: they quote
    what was typed and point to the command's --help (instead of argparse's usage line)."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {_shown(message)} "
                                  f"(see {self.prog} --help)\n")


_NUMBER = re.compile(rf"{NUMBER_PATTERN}|[-+]?(?:inf|nan)", re.ASCII | re.IGNORECASE)


def number(text: str) -> float:
    """A number typed on the command line, as a URDF's (NUMBER_PATTERN); inf and nan
    are read too, for _finite to name them."""
    if not _NUMBER.fullmatch(text.strip()):
        raise ValueError(f"not a number: {text!r}")
    return float(text)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="eomgen",
        description="Symbolic equations of motion of robot manipulators, from a "
                    "Denavit-Hartenberg table (.toml/.json), a URDF file (.urdf) or a bundled "
                    "robot by name, emitted as verified numpy, C, JAX and CasADi code. "
                    "Bundled robots: " + ", ".join(zoo_names()) + ".")
    p.add_argument("--version", action="version", version=f"eomgen {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    # values such as -2e-3 are numbers, not options (argparse's default misses exponents)
    negative = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    g = sub.add_parser("generate", help="derive a robot's model and write its generated module",
                       description="Derive the equations of motion of SOURCE (a .toml/.json "
                                   "table, a .urdf file or a zoo name) and write OUTDIR/<name>/.")
    g.add_argument("source", metavar="SOURCE", help="table file, URDF file or zoo robot name")
    g.add_argument("-o", "--outdir", default="generated", help="output folder (default: ./generated)")
    g.add_argument("--backend", action="append", metavar="NAME[,NAME...]",
                   help="what to emit besides the numpy module (always written): c (the C99 "
                        "header and source), jax, casadi, or all (numpy and C, the default); "
                        "comma-separated or repeated, e.g. --backend c,jax,casadi")
    g.add_argument("--force", action="store_true",
                   help="replace an output folder that eomgen did not generate")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    g.add_argument("-v", "--verbose", action="store_true",
                   help="more progress: every derivation stage and each function's operations")
    _derivation_options(g)
    _source_options(g)

    c = sub.add_parser("check", help="compare generated code with independent references",
                       description="Derive SOURCE, generate it into a temporary folder and "
                                   "compare every function at seeded random states with the "
                                   "symbolic expressions, a plain numpy RNEA/CRBA, finite "
                                   "differences and Pinocchio (when installed).")
    c.add_argument("source", metavar="SOURCE", help="table file, URDF file or zoo robot name")
    c.add_argument("--states", type=int, default=10, help="random states (default 10)")
    c.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    c.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="value of a table symbol (default: seeded random values in [0.5, 1.5])")
    c.add_argument("--no-pinocchio", action="store_true", help="skip Pinocchio even if installed")
    c.add_argument("--backend", action="append", metavar="NAME[,NAME...]",
                   help="which generated backends to check: numpy, c, jax, casadi, or all "
                        "(default: numpy, and C when a compiler is available); "
                        "comma-separated or repeated")
    c.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    _derivation_options(c)
    _source_options(c)

    s = sub.add_parser("show", help="print a robot's symbolic terms or operation counts",
                       description="Derive SOURCE and print, per generated function, its "
                                   "operation count after common-subexpression elimination "
                                   "(adds, muls, divisions, function calls; the default), or "
                                   "for robots of up to 3 joints a symbolic term in sin/cos "
                                   "of the joint angles, or the lecture's steps.")
    s.add_argument("source", metavar="SOURCE", help="table file, URDF file or zoo robot name")
    s.add_argument("--ops", action="store_true", help="operation counts (the default)")
    s.add_argument("--term", choices=list(TERMS),
                   help="print this term as a formula (C: the Christoffel C, or with --method "
                        "noc the NOC's; Delta: the dissipation function; dtau_dq, dtau_dqd, "
                        "dg_dq: the derivatives, derived for it)")
    s.add_argument("--steps", action="store_true",
                   help="print the lecture's Euler-Lagrange steps in order (velocities, T, M, "
                        "V, L = T - V, p = M qd, Mdot, d/dt(dT/dqd), dT/dq, dV/dq, Delta, "
                        "dDelta/dqd, Pi, the equations of motion); with --method noc the "
                        "natural orthogonal complement's (T, Tdot, the dyads MM and WW, M, C)")
    s.add_argument("--latex", action="store_true", help="print --term or --steps as LaTeX")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    _derivation_options(s)
    _source_options(s)

    a = sub.add_parser("analyze", help="rate, acceleration, static and singularity analysis at a pose",
                       description="Print the geometric Jacobian of SOURCE at joint values Q "
                                   "(origin of frame n, rows [omega; v], base axes; for a "
                                   "planar arm the lecture's 3 x n form in its plane), its "
                                   "rank, singular values, condition number and "
                                   "manipulability, for decoupled arms the wrist centre, the "
                                   "blocks J11, J12, J21 and the singularities named; then "
                                   "solve the problems asked for. Twists are [omega; v] of the "
                                   "origin of frame n (planar: omega, v_x, v_y), wrenches [n; "
                                   "f] the end effector exerts, n about that origin (planar: "
                                   "n, f_x, f_y).")
    a.add_argument("source", metavar="SOURCE", help="table file, URDF file or zoo robot name")
    a.add_argument("--q", nargs="+", required=True, metavar="Q",
                   help="joint values (rad or m), one per joint, or the name of one of the "
                        "table's configurations (e.g. qn for the Puma 560)")
    a.add_argument("--deg", action="store_true",
                   help="revolute joint values, joint rates and angular velocities in degrees "
                        "(deg, deg/s, deg/s^2), in and out")
    for option, metavar, text in ANALYZE_PROBLEMS:
        a.add_argument(option, nargs="+", type=number, metavar=metavar, help=text)
    a.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="value of a table symbol (default: seeded random values in [0.5, 1.5])")
    _source_options(a)

    pl = sub.add_parser("plot", help="draw every inverse-kinematics solution of a planar 3R arm",
                        description="Solve the inverse kinematics of the planar 3R arm SOURCE at "
                                    "the pose X Y PHI and draw every solution into a PNG (needs "
                                    "matplotlib: pip install matplotlib).")
    pl.add_argument("source", metavar="SOURCE", help="table file or zoo robot name (planar 3R)")
    pl.add_argument("--pose", type=number, nargs=3, required=True, metavar=("X", "Y", "PHI"),
                    help="end-effector position (m) and orientation (rad)")
    pl.add_argument("-o", "--output", default=None, help="PNG file (default: <name>-ik.png)")

    r = sub.add_parser("report", help="write a self-contained HTML page about a robot's model",
                       description="Derive SOURCE and write one HTML page: the DH table, "
                                   "drawings of the arm, the symbolic M, g and C (up to 3 "
                                   "joints, as MathML), operation counts, the check table and "
                                   "timings. Needs matplotlib (pip install matplotlib).")
    r.add_argument("source", metavar="SOURCE", help="table file, URDF file or zoo robot name")
    r.add_argument("-o", "--output", default=None, help="HTML file (default: <name>-report.html)")
    r.add_argument("--states", type=int, default=5, help="random states for the check (default 5)")
    r.add_argument("--no-pinocchio", action="store_true", help="skip Pinocchio even if installed")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    _source_options(r)

    i = sub.add_parser("identify", help="base parameters from logged samples, on Dask",
                       description="Identify the base parameters of --robot from the samples "
                                   "in DATA by least squares on the base regressor, chunk by "
                                   "chunk on Dask (a tall-skinny QR: the regressor is never "
                                   "held on one machine). DATA: a folder of q.npy, qd.npy, "
                                   "qdd.npy, tau.npy (N x n each), a .zarr store with arrays "
                                   "of those names, a .npz file, or Parquet with columns "
                                   "q1..qn, qd1..qdn, qdd1..qddn, tau1..taun. Needs "
                                   "Dask, distributed and SciPy (pip install 'dask[array]' distributed scipy; "
                                   "zarr for .zarr stores, pyarrow for Parquet).")
    i.add_argument("data", metavar="DATA", help="the samples (see above)")
    i.add_argument("--robot", required=True, metavar="SOURCE",
                   help="a folder generated with --regressor, or a table, URDF file or zoo "
                        "name (derived with --regressor into a temporary folder)")
    i.add_argument("--scheduler", default="threads", metavar="threads|local|ADDRESS",
                   help="threads (default: this process), local (a LocalCluster of worker "
                        "processes on this machine) or a scheduler's address, e.g. "
                        "tcp://10.0.0.5:8786 (--robot must then be a folder the workers see "
                        "at the same path). A scheduler is trusted as a folder given to "
                        "eomgen.load is: Dask's protocol unpickles what it sends, so connect "
                        "only to your own, and beyond this machine with tls:// and a security "
                        "context (Dask's distributed.security)")
    i.add_argument("--workers", type=int, default=None,
                   help="worker processes of --scheduler local (default: the cores)")
    i.add_argument("--chunk", type=int, default=None,
                   help="samples per chunk (default: the store's, or 100000)")
    i.add_argument("--weighted", action="store_true",
                   help="weighted least squares: each joint's rows divided by its residual "
                        "RMS of a first, unweighted solve")
    i.add_argument("--differentiate", type=number, metavar="RATE",
                   help="the log has q and tau only, sampled at RATE Hz: qd and qdd are "
                        "Savitzky-Golay derivatives of q (zero phase; see --window)")
    i.add_argument("--window", type=int, default=21,
                   help="with --differentiate: the filter's window in samples, odd (default "
                        "21), fitting a cubic")
    i.add_argument("--max-chunk-mb", type=int, default=MAX_CHUNK_BYTES >> 20, metavar="MB",
                   help="the memory one chunk of one array may take, as float64 (default "
                        f"{MAX_CHUNK_BYTES >> 20}); a file that declares larger chunks is "
                        f"refused before it is read, and a .npz (read whole) may hold "
                        f"{NPZ_CHUNKS} times this")
    i.add_argument("-o", "--output", metavar="FILE", help="also write the result as JSON")
    i.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    _source_options(i)

    sub.add_parser("list", help="list the bundled robots (the zoo): joints, convention, source")
    for command in sub.choices.values():
        command._negative_number_matcher = negative
    return p


MAX_STATES = 10_000


def _check_states(states: int) -> None:
    if not 1 <= states <= MAX_STATES:
        raise UsageError(f"--states: expected a number from 1 to {MAX_STATES}, got {states}")


def _configuration(robot, words: list[str]) -> list[float]:
    """--q: n finite numbers, or one name of the table's [configurations]."""
    named = dict(robot.configurations)
    if len(words) == 1 and words[0] in named:
        return list(named[words[0]])
    try:
        values = [number(w) for w in words]
    except ValueError:
        bad = next(w for w in words if not _is_number(w))
        known = ", ".join(named) or "none in this table"
        raise UsageError(f"--q: expected {robot.n} numbers or a configuration name "
                         f"({known}), got {bad[:40]!r}") from None
    if len(values) != robot.n:
        raise UsageError(f"--q: expected {robot.n} joint values for {robot.name}, got {len(values)}")
    _finite("--q", values, MAX_JOINT_VALUE)
    return values


def _is_number(word: str) -> bool:
    try:
        number(word)
    except ValueError:
        return False
    return True


MAX_JOINT_VALUE = 1e6     # rad or m: a joint value beyond it is a typo, and overflows


def _finite(option: str, values, limit: float | None = None) -> None:
    import math
    for v in values:
        if not math.isfinite(v):
            raise UsageError(f"{option}: expected finite numbers, got {v}")
        if limit is not None and abs(v) > limit:
            raise UsageError(f"{option}: expected numbers of magnitude at most {limit:g}, "
                             f"got {v:g}")


def _params(robot, pairs: list[str], seed: int) -> dict[str, float]:
    import numpy as np
    values = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep:
            raise UsageError(f"--param {pair!r}: expected NAME=VALUE")
        if name not in robot.params:
            raise UsageError(f"--param {name!r}: the table has no symbol of that name "
                             f"(symbols: {', '.join(robot.params) or 'none'})")
        try:
            values[name] = number(value)
        except ValueError:
            raise UsageError(f"--param {name}: expected a number, got {value!r}") from None
        v = values[name]
        if not (v == 0 or MIN_MAGNITUDE <= abs(v) <= MAX_MAGNITUDE):
            raise UsageError(f"--param {name}: expected 0 or a number of magnitude from "
                             f"{MIN_MAGNITUDE:g} to {MAX_MAGNITUDE:g} (as in a table), got {value}")
    rng = np.random.default_rng(seed)
    for name in robot.params:
        values.setdefault(name, float(rng.uniform(0.5, 1.5)))
    return values


def _model(args, robot, progress=None):
    """The derivation the options ask for."""
    from .model import derive_model
    if args.symbolic_inertia and args.method != "newton-euler":
        raise UsageError(f"--symbolic-inertia needs --method newton-euler, not {args.method}")
    stage = (lambda name: progress(f"derived {name}")) if progress else None
    derivatives = args.derivatives or getattr(args, "term", None) in DERIVATIVE_TERMS
    return derive_model(robot, symbolic_inertia=args.symbolic_inertia, method=args.method,
                        progress=stage, regressor=args.regressor, derivatives=derivatives,
                        base_parameters=args.base_parameters)


def _backends(named: list[str] | None) -> tuple[str, ...]:
    """The backends that --backend NAME[,NAME...] (repeatable) names; UsageError for an
    unknown one."""
    from .export import backends
    try:
        return backends(",".join(named or ["all"]))
    except ValueError as exc:
        raise UsageError(f"--backend: {exc}") from None


def _generate(args) -> int:
    from .export import check_outdir, generate
    check_outdir(args.outdir)            # before the derivation: fail fast
    backend = _backends(args.backend)
    progress = _Progress(args.quiet)
    robot = _load(args)
    progress(f"read {robot.file}: {robot.name}, {robot.joints} ({robot.joint_types}), "
             f"{robot.convention} DH")
    model = _model(args, robot, progress if args.verbose else None)
    progress(f"derived the equations of motion ({len(model.program.definitions)} intermediates)")
    folder, lowered = generate(robot, args.outdir, force=args.force, model=model,
                               backend=backend)
    if args.verbose:
        for name, f in lowered.items():
            progress(f"  {name}: {f.ops}")
    total = sum(f.ops.total for f in lowered.values())
    progress(f"wrote {folder} ({total} operations in {len(lowered)} functions)")
    import importlib.util
    for name in ("jax", "casadi"):         # written, but not loadable here until installed
        if name in backend and importlib.util.find_spec(name) is None:
            print(f"eomgen: note: {folder.name}_{name}.py is written, but {name} is not "
                  f"installed here: pip install {name} to load it", file=sys.stderr)
    print(folder)
    return EXIT_OK


def _connect(Client, address: str, seconds: float = 10.0):
    """A distributed.Client of the scheduler at `address`, or UsageError (one line) if
    it is not one within `seconds`: Client's own timeout covers the TCP connection, not
    a listener that accepts and never answers, so the attempt runs in a daemon thread."""
    import threading
    box: dict = {}

    def attempt():
        try:
            box["client"] = Client(address, timeout=f"{seconds:g}s")
        except BaseException as exc:  # noqa: BLE001 -- reported below, in one line
            box["error"] = exc

    thread = threading.Thread(target=attempt, daemon=True)
    thread.start()
    thread.join(seconds + 5)
    if "client" in box:
        return box["client"]
    why = box.get("error")
    detail = f"{type(why).__name__}: {why}" if why is not None else f"no answer in {seconds:g} s"
    raise UsageError(f"--scheduler {address}: not a Dask scheduler ({detail})"[:300])


def _identify(args) -> int:
    import contextlib
    import os
    import shutil
    from pathlib import Path
    try:
        import dask.array  # noqa: F401
    except ImportError:
        raise UsageError("eomgen identify needs Dask: pip install 'dask[array]' distributed "
                         "scipy") from None
    from .identify import identify
    from .export import check_file_target, generate, load, write_file
    from .model import derive_model
    from .tables.samples import SamplesError, read_samples
    for name, least, most in (("workers", 1, 1024), ("chunk", 1000, 10**9),
                              ("max_chunk_mb", 1, 1 << 20)):
        value = getattr(args, name)
        if value is not None and not least <= value <= most:
            raise UsageError(f"--{name.replace('_', '-')}: expected a number from {least} to "
                             f"{most}, got {value}")
    if args.workers is not None and args.scheduler != "local":
        raise UsageError("--workers applies to --scheduler local only")
    if args.output:
        check_file_target(args.output)          # before the work: fail fast
    progress = _Progress(args.quiet)
    temp = None
    try:
        # a bare zoo name is the zoo's robot whatever the working folder holds; a folder
        # is one only when it is not a zoo name (./puma560 is the folder)
        if args.robot not in zoo_names() and Path(args.robot).is_dir():
            folder = Path(args.robot)
            try:
                module = load(folder, backend="numpy")
            except (OSError, ValueError, SyntaxError, ImportError) as exc:
                raise UsageError(f"--robot {args.robot}: not a folder generated by eomgen "
                                 f"({type(exc).__name__}: {exc})") from None
        else:
            args.source = args.robot
            robot = _load(args)
            progress(f"deriving {robot.name} with its regressor")
            temp = tempfile.mkdtemp(prefix="eomgen-identify-")
            folder, _ = generate(robot, temp, model=derive_model(robot, regressor=True))
            module = load(folder, backend="numpy")
        if not hasattr(module, "base_regressor"):
            raise UsageError(f"--robot {args.robot}: generated without --regressor")
        try:
            samples = read_samples(args.data, module.n, args.chunk, rate=args.differentiate,
                                   window=args.window, max_chunk_bytes=args.max_chunk_mb << 20)
        except SamplesError as exc:
            raise UsageError(str(exc)) from None
        with contextlib.ExitStack() as stack:
            import warnings                # a .npz is in memory: its graph carries the data
            stack.enter_context(warnings.catch_warnings())
            warnings.filterwarnings("ignore", message="Sending large graph")
            if args.scheduler == "threads":
                if not args.quiet:
                    from dask.diagnostics import ProgressBar
                    # a terminal redraws one bar; a log gets a line every 5 s, not carriage
                    # returns that run together into one line
                    tty = sys.stderr.isatty()
                    stack.enter_context(ProgressBar(out=sys.stderr if tty else _Lines(sys.stderr),
                                                    dt=0.1 if tty else 5.0))
            else:
                import logging                # a task failing on a worker: one line, ours
                logging.getLogger("distributed").setLevel(logging.CRITICAL)
                try:
                    from distributed import Client, LocalCluster
                except ImportError:
                    raise UsageError("--scheduler: needs dask.distributed: "
                                     "pip install distributed") from None
                if args.scheduler == "local":
                    cluster = stack.enter_context(LocalCluster(
                        n_workers=args.workers or os.cpu_count() or 1, threads_per_worker=1,
                        dashboard_address=None))
                    client = stack.enter_context(Client(cluster))
                else:
                    client = stack.enter_context(_connect(Client, args.scheduler))
                if not client.scheduler_info()["workers"]:
                    try:
                        client.wait_for_workers(1, timeout=30)
                    except Exception:  # noqa: BLE001 -- distributed's TimeoutError varies
                        raise UsageError(f"--scheduler {args.scheduler}: no workers joined "
                                         "within 30 s") from None
                progress(f"scheduler {client.scheduler.address}: "
                         f"{len(client.scheduler_info()['workers'])} workers")
            try:
                result = identify(folder, *samples, weights="auto" if args.weighted else None,
                                  progress=progress)
            except ValueError as exc:
                raise UsageError(f"{args.data}: {exc}") from None
    finally:
        if temp:
            shutil.rmtree(temp, ignore_errors=True)
    width = max(len(x) for x in result.names)
    print(f"{result.samples} samples, condition number {result.cond:.4g}"
          + (", weighted" if result.weights else ""))
    print(f"{'base parameter':<{width}}  {'value':>14}  {'std':>10}")
    for name, value, std in zip(result.names, result.values, result.std):
        print(f"{name:<{width}}  {value:>14.8g}  {std:>10.3g}")
    print("residual RMS per joint: " + ", ".join(f"{r:.4g}" for r in result.rms))
    if args.output:
        write_file(args.output, (result.to_json() + "\n").encode())
        progress(f"wrote {args.output}")
    return EXIT_OK


def _check(args) -> int:
    from .verify.check import compare, format_table, pinocchio_available
    from .verify.backends import numeric
    from .export import BuildError, generate, load
    _check_states(args.states)
    _backends(args.backend)
    if args.seed < 0:
        raise UsageError(f"--seed: expected a number >= 0, got {args.seed}")
    progress = _Progress(args.quiet)
    robot = _load(args)
    params = _params(robot, args.param, args.seed)
    model = _model(args, robot)
    if args.symbolic_inertia:
        from .core.inertia import values
        params.update(values(robot, params))   # the table's own inertial parameters
    progress(f"derived {robot.name}")
    tables = []
    with tempfile.TemporaryDirectory(prefix="eomgen-check-") as tmp:
        named = args.backend or ["all"]
        words = {w.strip() for a in named for w in a.split(",")}
        # the backends named (numpy only if named: it is generated anyway)
        backends = [b for b in _backends(named) if b != "numpy" or words & {"numpy", "all"}]
        folder, _ = generate(robot, tmp, model=model, backend=backends)
        progress("generated into a temporary folder")
        for backend in backends:
            try:
                gen = load(folder, backend=backend)
            except BuildError as exc:
                if named != ["all"]:
                    raise UsageError(str(exc)) from None
                print(f"eomgen: C backend not checked: {_shown(exc)}",
                      file=sys.stderr)
                continue
            except ModuleNotFoundError as exc:
                raise UsageError(f"--backend {backend}: {exc}") from None
            gen = numeric(gen)
            progress(f"loaded the {backend} backend")
            rows = compare(model, gen, states=args.states, seed=args.seed,
                           params=params or None, use_pinocchio=not args.no_pinocchio)
            tables.append((f"{robot.name} ({backend})", rows))
    progress("compared")
    if not args.no_pinocchio and not pinocchio_available():
        print("eomgen: Pinocchio not used: it is not installed (pip install pin); the other "
              "references were checked", file=sys.stderr)
    if params:
        print("params: " + ", ".join(f"{k}={v:.6g}" for k, v in params.items()))
    print("\n\n".join(format_table(name, rows) for name, rows in tables))
    return EXIT_OK if all(r.ok for _, rows in tables for r in rows) else EXIT_CHECK_FAILED


def _show(args) -> int:
    from .export import model_ops
    from .present.steps import TooLarge, check_size, render, steps, term, term_title
    progress = _Progress(args.quiet)
    robot = _load(args)
    if args.steps or args.term:
        try:
            check_size(robot)            # before deriving: fail fast
        except TooLarge as exc:
            raise UsageError(str(exc)) from None
    model = _model(args, robot)
    progress(f"derived {robot.name}")
    try:
        if args.steps:
            for title, value in steps(model):
                print(f"{title}:\n{render(value, args.latex)}\n")
            return EXIT_OK
        if args.term:
            print(f"{term_title(model, args.term)}:\n{render(term(model, args.term), args.latex)}")
            return EXIT_OK
    except TooLarge as exc:
        raise UsageError(str(exc)) from None
    counts, solved = model_ops(model)
    progress("lowered")
    kind = "symbolic" if args.symbolic_inertia else "numeric"
    width = max(len(name) for name in counts)
    print(f"{robot.name}: operations after CSE ({kind} inertial parameters, method {model.method})")
    print(f"{'function':<{width}} {'adds':>7} {'muls':>7} {'divs':>5} {'funcs':>6} {'total':>7}")
    for name, o in counts.items():
        print(f"{name:<{width}} {o.adds:>7} {o.muls:>7} {o.divs:>5} {o.functions:>6} {o.total:>7}")
    print(f"\n{', '.join(solved)}: the functions they call, then the LDL^T factorisation of M "
          "and the substitutions" + (" (forward_dynamics_derivatives and linearize: and dM/dq . "
                                     "qdd, n^3 multiply-adds)." if model.derivatives else "."))
    return EXIT_OK


def _analyze(args) -> int:
    import numpy as np

    from .present.analyze import ProblemError, Problems
    robot = _load(args)
    for option in ("qd", "twist", "qdd", "twist_rate", "tau", "wrench"):
        name = f"--{option.replace('_', '-')}"
        values = getattr(args, option) or []
        _finite(name, values, MAX_MAGNITUDE)
    if (args.qdd or args.twist_rate) and not args.qd:
        raise UsageError("--qdd and --twist-rate need the joint rates --qd (Jdot depends on them)")
    q = _configuration(robot, args.q)
    if args.deg and len(args.q) == 1 and args.q[0] in dict(robot.configurations):
        raise UsageError("--deg: a named configuration is in radians; give the angles instead")
    params = _params(robot, args.param, 0)
    if params:
        print("params: " + ", ".join(f"{k}={v:.6g}" for k, v in params.items())
              + ("" if args.param else " (seeded random; set them with --param NAME=VALUE)"))
    try:
        p = Problems(robot, params, q, deg=args.deg)
    except ProblemError as exc:
        raise UsageError(str(exc)) from None
    try:
        lines = p.jacobian_lines()
        if p.plane is None or p.arm is not None:
            lines += p.decoupled_lines()
        if args.qd:
            lines.append(p.rates(args.qd))
        if args.twist:
            lines.append(p.joint_rates(args.twist))
        if args.qdd:
            lines.append(p.twist_rate(args.qd, args.qdd))
        if args.twist_rate:
            lines.append(p.joint_accelerations(args.qd, args.twist_rate))
        if args.tau:
            lines.append(p.wrench(args.tau))
        if args.wrench:
            lines.append(p.torques(args.wrench))
    except ProblemError as exc:
        raise UsageError(str(exc)) from None
    except np.linalg.LinAlgError as exc:     # an inverse problem at a singularity
        raise UsageError(str(exc)) from None
    print("\n".join(lines))
    return EXIT_OK


def _plot(args) -> int:
    import math

    from .analysis.planar import Planar3R
    from .export import check_file_target, write_file
    robot = load_robot(args.source)
    try:
        arm = Planar3R.from_robot(robot)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    _finite("--pose", args.pose)
    x, y, phi = args.pose
    solutions = arm.ik(x, y, phi)
    if not solutions:
        raise UsageError(f"--pose {x:g} {y:g} {phi:g}: out of reach of {robot.name} (no solution)")
    out = args.output or f"{robot.name}-ik.png"
    check_file_target(out)               # before the drawing: fail fast
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UsageError("eomgen plot needs matplotlib: pip install matplotlib") from None
    fig, ax = plt.subplots(figsize=(6, 6))
    reach = sum(arm.a)
    for k, theta in enumerate(solutions):
        pts = arm.points(theta)
        label = ", ".join(f"{math.degrees(t):.1f}°" for t in theta)
        ax.plot(pts[:, 0], pts[:, 1], "o-", lw=3, label=f"solution {k + 1}: θ = ({label})")
    ax.plot([x], [y], "k*", ms=12, label=f"target, φ = {math.degrees(phi):.1f}° (arrow)")
    ax.arrow(x, y, 0.15 * reach * math.cos(phi), 0.15 * reach * math.sin(phi), width=0.004 * reach,
             color="k")
    ax.add_patch(plt.Circle((0, 0), reach, fill=False, ls=":", color="grey",
                            label=f"reach a1 + a2 + a3 = {reach:g} m"))
    ax.set_aspect("equal")
    ax.set_xlim(-1.1 * reach, 1.1 * reach)
    ax.set_ylim(-1.1 * reach, 1.1 * reach)
    ax.set_xlabel("x0 (m)")
    ax.set_ylabel("y0 (m)")
    ax.set_title(f"{robot.name}: inverse kinematics of x = {x:g} m, y = {y:g} m, "
                 f"φ = {math.degrees(phi):.1f}°", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    import io
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    write_file(out, buf.getvalue())      # all or nothing: never a half-written PNG
    print(out)
    return EXIT_OK


def _report(args) -> int:
    from .export import check_file_target
    from .model import derive_model
    from .present.report import write
    import importlib.util
    if importlib.util.find_spec("matplotlib") is None:
        raise UsageError("eomgen report needs matplotlib: pip install matplotlib")
    _check_states(args.states)
    progress = _Progress(args.quiet)
    robot = _load(args)
    if robot.params:
        raise UsageError(f"{robot.file}: the report needs a numeric table; it has symbols "
                         f"({', '.join(robot.params)})")
    out = args.output or f"{robot.name}-report.html"
    check_file_target(out)               # before the derivation: fail fast
    model = derive_model(robot, progress=lambda stage: progress(f"derived {stage}"))
    out = write(model, out, states=args.states, use_pinocchio=not args.no_pinocchio,
                progress=progress)
    progress("wrote the report")
    print(out)
    return EXIT_OK


def _list(args) -> int:
    import textwrap
    for name in zoo_names():
        robot = load_robot(name)
        print(f"{name:<10} {robot.joints:<9} {robot.joint_types:<8} {robot.convention}")
        source = " ".join(robot.source.split())       # where the numbers come from, in full
        print(textwrap.fill(source, 96, initial_indent="    ", subsequent_indent="    "))
    return EXIT_OK


def _os_error(exc: OSError) -> str:
    """"path: No space left on device": the path and what the system said, one line."""
    where = exc.filename if exc.filename is not None else None
    what = exc.strerror or str(exc)
    return f"{where}: {what}" if where is not None else what


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"eomgen: warning: {_shown(message)}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """The eomgen command line; returns the exit status (0, 1, 2 or 3)."""
    args = _parser().parse_args(argv)
    if getattr(args, "quiet", False):       # -q: no progress, nor the build's line
        import os
        os.environ["EOMGEN_QUIET"] = "1"
    if not args.debug:
        import warnings
        warnings.showwarning = _one_line_warning
    from .export import OutputError
    try:
        return {"generate": _generate, "check": _check, "show": _show, "analyze": _analyze,
                "plot": _plot, "report": _report, "list": _list,
                "identify": _identify}[args.command](args)
    except (TableError, UsageError, OutputError) as exc:
        if args.debug:
            traceback.print_exc()
        print(f"eomgen: error: {_shown(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("eomgen: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:          # output piped into `head` and the like
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:           # the environment: paths, permissions, a full disk
        if args.debug:
            traceback.print_exc()
        print(f"eomgen: error: {_shown(_os_error(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 -- one line for users, traceback with --debug
        if args.debug:
            traceback.print_exc()
        print(f"eomgen: internal error: {type(exc).__name__}: {_shown(exc)} "
              "(rerun with --debug)",
              file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
