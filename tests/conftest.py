"""Shared fixtures: the repository's generated zoo modules and seeded random states.

Tests never write into the checkout: Python's bytecode caches (of eomgen, of the
generated modules, of the tests, in this process and in every subprocess) go to a
temporary folder, pytest keeps no cache (-p no:cacheprovider, pyproject.toml), and the
session fails if the checkout holds a file at its end that it did not hold at its start.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

# before anything of the checkout is imported (this file's own cache is removed at the end)
if not sys.pycache_prefix:
    sys.pycache_prefix = os.environ["PYTHONPYCACHEPREFIX"] = tempfile.mkdtemp(prefix="eomgen-pycache-")
# Hypothesis's example database and constants, not in .hypothesis/ of the working folder
_HYPOTHESIS = os.environ.setdefault("HYPOTHESIS_STORAGE_DIRECTORY",
                                    tempfile.mkdtemp(prefix="eomgen-hypothesis-"))

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from eomgen import codegen  # noqa: E402
from eomgen import load_robot, zoo_names  # noqa: E402

try:
    from hypothesis.configuration import set_hypothesis_home_dir
    set_hypothesis_home_dir(_HYPOTHESIS)       # the plugin was imported before this file
except ImportError:
    pass

REPO = Path(__file__).resolve().parent.parent
GENERATED = REPO / "generated"
ZOO = zoo_names()
# what the checkout may hold that is not the project's: environments and install metadata
_OUTSIDE = {".git", ".venv", "venv", ".tox", ".nox"}


def checkout_files() -> dict[str, tuple[int, int]]:
    """Every file and folder under the checkout, but in .git and virtual environments:
    {path: (size, modification time in ns)} (folders (-1, 0))."""
    out = {}
    for folder, dirs, files in os.walk(REPO):
        dirs[:] = [d for d in dirs if d not in _OUTSIDE
                   and not (Path(folder) / d / "pyvenv.cfg").exists()]
        for d in dirs:
            out[os.path.relpath(os.path.join(folder, d), REPO) + "/"] = (-1, 0)
        for f in files:
            path = os.path.join(folder, f)
            try:
                info = os.lstat(path)
            except OSError:
                continue
            out[os.path.relpath(path, REPO)] = (info.st_size, info.st_mtime_ns)
    return out


def pytest_configure(config):
    if not hasattr(config, "workerinput"):         # the controller, not an xdist worker
        config._eomgen_files = checkout_files()


def pytest_sessionfinish(session, exitstatus):
    config = session.config
    if hasattr(config, "workerinput") or not hasattr(config, "_eomgen_files"):
        return
    # pytest caches this file's rewritten code beside it before it runs: not a test's doing
    for cached in (REPO / "tests" / "__pycache__").glob("conftest.*-pytest-*.pyc"):
        if str(cached.relative_to(REPO)) not in config._eomgen_files:
            cached.unlink()
    pycache = REPO / "tests" / "__pycache__"
    if pycache.is_dir() and not any(pycache.iterdir()):
        pycache.rmdir()
    before, after = config._eomgen_files, checkout_files()
    written = sorted(p for p, v in after.items() if before.get(p) != v
                     and not p.startswith(os.path.join("tests", "__pycache__", "conftest."))
                     and p != os.path.join("tests", "__pycache__") + "/")
    if written:
        print(f"\nthe tests wrote into the checkout: {', '.join(written[:20])}", file=sys.stderr)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture(scope="session", autouse=True)
def _build_cache(tmp_path_factory):
    """C builds of the test run (also by `eomgen` subprocesses) go to a temporary cache,
    not the user's ~/.cache/eomgen."""
    import os
    old = os.environ.get("EOMGEN_CACHE")
    os.environ["EOMGEN_CACHE"] = str(tmp_path_factory.mktemp("eomgen-build-cache"))
    yield
    if old is None:
        os.environ.pop("EOMGEN_CACHE", None)
    else:
        os.environ["EOMGEN_CACHE"] = old


@pytest.fixture(scope="session")
def zoo_module():
    """name -> the generated numpy module in the repository's generated/ folder.

    The golden test (test_golden.py) proves these are what the derivation produces."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = codegen.load(GENERATED / name, backend="numpy")
        return cache[name]
    return get


def states(robot, count=10, seed=0):
    """Seeded (q, qd, qdd) arrays (count, n); q within the joint limits."""
    rng = np.random.default_rng(seed)
    lo = [l.limits[0] if l.limits else -np.pi for l in robot.links]
    hi = [l.limits[1] if l.limits else np.pi for l in robot.links]
    q = rng.uniform(lo, hi, size=(count, robot.n))
    qd = rng.uniform(-2, 2, size=(count, robot.n))
    qdd = rng.uniform(-2, 2, size=(count, robot.n))
    return q, qd, qdd


def rel(a, b):
    """Largest absolute difference over the largest magnitude of b (absolute if b ~ 0)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.abs(b).max()
    d = np.abs(a - b).max()
    return d / scale if scale > 1e-12 else d


@pytest.fixture(params=ZOO)
def zoo_name(request):
    return request.param


@pytest.fixture
def robot(zoo_name):
    return load_robot(zoo_name)


@pytest.fixture(scope="session")
def fresh_module(tmp_path_factory):
    """(zoo name or table path, backend, symbolic inertia) -> the module of a fresh generation with
    derivatives and every backend (numpy, C, JAX, CasADi): not the committed generated/."""
    folders, modules = {}, {}

    def get(name, backend, symbolic=False):
        key = (name, symbolic)
        if key not in folders:
            from eomgen import derive_model, generate
            robot = load_robot(name)
            model = derive_model(robot, derivatives=True, symbolic_inertia=symbolic)
            folders[key], _ = generate(robot, tmp_path_factory.mktemp(f"fresh-{robot.name}"), model=model,
                                       backend="numpy,c,jax,casadi")
        if key + (backend,) not in modules:
            modules[key + (backend,)] = codegen.load(folders[key], backend=backend)
        return modules[key + (backend,)]
    get.folder = folders
    return get


# Robots for the backends' value tests, (table, symbolic inertia): the zoo's small arms;
# friction2r (offsets, motors, viscous and Coulomb friction: Piecewise); symbolic_pi
# (symbols and pi in the geometry: every printer's constants); one_prismatic (1 x 1
# results, integer constants); symbolic inertia (params as an input); the Puma 560 (slow).
DATA = REPO / "tests" / "data"
CASES = [("planar3r", False), ("stanford", False), ("planar3r", True),
         (str(DATA / "friction2r.toml"), False), (str(DATA / "symbolic_pi.toml"), False),
         (str(DATA / "one_prismatic.toml"), False),
         pytest.param("puma560", False, marks=pytest.mark.slow)]


def call_arguments(robot, gen, f, seed, count=6):
    """Seeded batch arguments (count, size) of the generated function f, by name: q within
    the limits, the rest random; `params` the table's own inertial parameters where the
    module has symbolic inertia, and seeded values in [0.5, 1.5] for the table's symbols."""
    import inspect
    from eomgen.derive.core import inertia
    q, qd, qdd = states(robot, count=count, seed=seed)
    rng = np.random.default_rng(seed + 1)
    tau = rng.uniform(-5, 5, size=q.shape)
    by_name = {"q": q, "qd": qd, "qdd": qdd, "tau": tau}
    names = [p.name for p in inspect.signature(f).parameters.values()
             if p.kind is p.POSITIONAL_OR_KEYWORD]          # not threads=, a keyword
    if "params" in names:
        table = dict(zip(robot.params, rng.uniform(0.5, 1.5, size=len(robot.params))))
        known = {**table, **(inertia.values(robot, table) if len(gen.param_names) > len(table)
                             else {})}
        by_name["params"] = np.array([known[p] for p in gen.param_names])
    return [by_name[a] for a in names]


def as_tuple(x):
    """A function's result as a tuple (one array, or the tuple of several)."""
    return x if isinstance(x, tuple) else (x,)
